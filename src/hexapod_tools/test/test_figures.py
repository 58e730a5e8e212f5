"""Figures are written as non-empty PNGs; the comparison markdown has a row per run."""
from __future__ import annotations

from hexapod_tools.figures import FIGURE_NAMES, write_comparison_markdown, write_figures
from hexapod_tools.results import compute_metrics

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def test_write_figures(tmp_path, record_factory):
    rec = record_factory(n=500, onset=0.4, seed=1)
    paths = write_figures(rec, tmp_path / 'figs')
    assert [p.name for p in paths] == list(FIGURE_NAMES)
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == PNG_MAGIC, p
        assert len(data) > 5000, p   # an axes-only/blank PNG would be far smaller


def test_comparison_markdown(tmp_path, record_factory):
    ra = record_factory(n=400, controller='ncfs', onset=0.3, seed=2)
    rb = record_factory(n=400, controller='ncfo', onset=None, seed=3)
    ma, mb = compute_metrics(ra, 1.0), compute_metrics(rb, 1.0)
    fa = write_figures(ra, tmp_path / 'ncfs')
    fb = write_figures(rb, tmp_path / 'ncfo')
    path = write_comparison_markdown([ma, mb], [fa, fb], tmp_path / 'report.md')
    text = path.read_text()
    rows = [ln for ln in text.splitlines() if ln.startswith('| ncf')]
    assert len(rows) == 6            # two runs in each of three tables
    header = next(ln for ln in text.splitlines() if ln.startswith('| controller | scenario | x'))
    assert header.count('|') == 2 + 12 + 1
    ncfs_max = rows[0].split('|')[3:5]
    assert float(ncfs_max[0]) == float(f"{ma['pose_error']['x_m']['before']['max_abs'] * 1e3:.4g}")
    assert rows[1].split('|')[4].strip() == '-'          # ncfo: no "after" without disturbance
    assert '](ncfs/position_errors.png)' in text


def test_comparison_figure_overlays_the_controllers_of_one_run(tmp_path, record_factory, monkeypatch):
    import pytest

    from hexapod_tools import figures

    recs = [record_factory(n=400, controller=c, onset=0.3, seed=s) for s, c in enumerate(('ncfs', 'ncfo', 'pid'))]
    drawn = []
    real = figures.Figure.savefig

    def spy(fig, path, **kw):
        drawn.append([[line.get_label() for line in ax.get_lines() if not line.get_label().startswith('_')]
                      for ax in fig.axes])
        return real(fig, path, **kw)
    monkeypatch.setattr(figures.Figure, 'savefig', spy)
    path = figures.write_comparison_figure(recs, tmp_path / 'comparison.png')
    assert path.read_bytes()[:8] == PNG_MAGIC and len(path.read_bytes()) > 20000
    assert drawn == [[['ncfs', 'ncfo', 'pid']] * 6]            # one figure: six axes, each with the three runs
    with pytest.raises(ValueError, match='different runs'):
        figures.write_comparison_figure([recs[0], record_factory(n=300, controller='pid')], tmp_path / 'x.png')
