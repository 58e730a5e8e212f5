"""hexapod_tools.claims: the claims table computed from runs' metrics, its figures, and
the README's block held to the committed runs."""
from __future__ import annotations

import copy
import json
import pathlib

import pytest

from hexapod_tools import claims
from hexapod_tools.claims import FAILS, HOLDS, IN_PART, NOT_JUDGED, NOT_RUN, evaluate

_REPO = pathlib.Path(__file__).resolve().parents[3]
_AXES = ('x_m', 'y_m', 'z_m', 'roll_deg', 'pitch_deg', 'yaw_deg')


def fake_metrics(scenario, controller, before_mm, after_mm=None, fraction=0.0):
    """A metrics dict as compute_metrics writes it: every axis has the max |error|
    ``before_mm`` before the onset and ``after_mm`` after it (None: no disturbance),
    in mm on x, y, z and, as the same number, deg on the angles; ``fraction`` on a bound
    for every leg and parameter."""
    pose = {}
    for key in _AXES:
        scale = 1e-3 if key.endswith('_m') else 1.0
        b = {'max_abs': before_mm * scale, 'rms': 0.5 * before_mm * scale}
        a = None if after_mm is None else {'max_abs': after_mm * scale, 'rms': 0.5 * after_mm * scale}
        top = max(before_mm, after_mm or 0.0) * scale
        pose[key] = {'max_abs': top, 'rms': 0.5 * top, 'before': b, 'after': a}
    return {'scenario': scenario, 'controller': controller, 'duration_s': 100.0, 'control_period_s': 0.002,
            'pose_error': pose, 'leg_error_max_m': 1e-3,
            'theta_fraction_on_bound': [[fraction] * 4 for _ in range(6)]}


def paper_like():
    """Runs as the paper describes them: NCFS best, NCFO as NCFS before the onset and 5x
    worse after, the PID worst; on the rig NCFS 1.2 mm, PID 5 mm."""
    nom = 'paper_sim_nominal'
    return [
        fake_metrics(nom, 'ncfs', 0.05, 0.2), fake_metrics(nom, 'ncfo', 0.055, 1.0),
        fake_metrics(nom, 'pid', 0.1, 2.0),
        fake_metrics('paper_sim', 'ncfs', 0.05, 0.22, fraction=0.3),
        fake_metrics('paper_circle', 'ncfs', 1.2), fake_metrics('paper_circle', 'ncfo', 1.3),
        fake_metrics('paper_circle', 'pid', 5.0),
        fake_metrics('paper_rot', 'ncfs', 0.02), fake_metrics('paper_rot', 'pid', 0.05),
        fake_metrics('guo_rot', 'ncfs', 0.02),
    ]


def verdicts(runs):
    return {r.claim.id: r.verdict for r in evaluate(runs)}


def _set(runs, scenario, controller, key, side, value_mm):
    m = next(m for m in runs if m['scenario'] == scenario and m['controller'] == controller)
    scale = 1e-3 if key.endswith('_m') else 1.0
    entry = m['pose_error'][key]
    entry[side]['max_abs'] = value_mm * scale
    entry['max_abs'] = max(entry['before']['max_abs'], (entry['after'] or {'max_abs': 0.0})['max_abs'])


def test_every_claim_has_its_figures_drawn_from_its_own_runs():
    ids = {f.id for f in claims.PAPER_FIGURES}
    assert len(ids) == len(claims.PAPER_FIGURES)
    assert len({c.id for c in claims.CLAIMS}) == len(claims.CLAIMS)
    for c in claims.CLAIMS:
        assert c.our_figures and set(c.our_figures) <= ids, c.id
        figure_runs = {k for f in claims.PAPER_FIGURES if f.id in c.our_figures for k in f.runs}
        assert figure_runs & set(c.runs), c.id


def test_paper_like_runs_hold():
    v = verdicts(paper_like())
    for cid in ('ncfs_smallest', 'ncfs_under_load', 'ncfo_close_then_worse', 'pid_worst',
                'adaptation_literal_tracking', 'adaptation_literal_bounds', 'rig_ncfs_ncfo_similar',
                'rig_circle', 'rig_rotation', 'conclusion'):
        assert v[cid] == HOLDS, cid
    assert v['guo'] == NOT_JUDGED
    row = next(r for r in evaluate(paper_like()) if r.claim.id == 'rig_circle')
    assert row.ours == 'max position error NCFS 1.2 mm, PID 5 mm (paper: 1.4, 5)' and row.why == ''


def test_a_changed_metric_flips_the_verdict():
    runs = paper_like()
    # The PID becomes better than NCFS before the onset on x only: 1 of 12 fails.
    _set(runs, 'paper_sim_nominal', 'pid', 'x_m', 'before', 0.04)
    rows = {r.claim.id: r for r in evaluate(runs)}
    assert rows['ncfs_smallest'].verdict == IN_PART
    assert rows['ncfs_smallest'].ours.startswith('NCFS smallest max error on 11 of 12')
    assert 'x before: PID 0.04 < NCFS 0.05 mm' in rows['ncfs_smallest'].why
    assert rows['pid_worst'].verdict == IN_PART
    assert rows['ncfs_under_load'].verdict == HOLDS            # after the onset untouched
    # NCFS over the paper's 1.4 mm on the circle, still ahead of the PID: in part; PID below it: fails.
    _set(runs, 'paper_circle', 'ncfs', 'x_m', 'before', 1.5)
    assert verdicts(runs)['rig_circle'] == IN_PART
    for key in ('x_m', 'y_m', 'z_m'):
        _set(runs, 'paper_circle', 'pid', key, 'before', 0.1)
    v = verdicts(runs)
    assert v['rig_circle'] == FAILS
    assert v['conclusion'] == IN_PART                          # the circle part of three fails
    # NCFO only 2x worse after the onset: the degradation part fails on every axis.
    for key in _AXES:
        _set(runs, 'paper_sim_nominal', 'ncfo', key, 'after', 0.4)
    row = next(r for r in evaluate(runs) if r.claim.id == 'ncfo_close_then_worse')
    assert row.verdict == IN_PART and 'after 2x' in row.ours


def test_the_literal_adaptation_test_as_measured_does_not_hold():
    runs = paper_like()
    for key in _AXES:
        _set(runs, 'paper_sim', 'ncfs', key, 'after', 94.0)
    row = next(r for r in evaluate(runs) if r.claim.id == 'adaptation_literal_tracking')
    assert row.verdict == FAILS
    assert 'NCFS max position error after the onset 94 mm (x) with the adaptation, 0.2 mm without: 470x' in row.ours
    assert 'chatter' in row.why


def test_missing_runs_are_not_run_never_guessed():
    runs = [m for m in paper_like() if (m['scenario'], m['controller']) != ('paper_sim_nominal', 'pid')]
    rows = {r.claim.id: r for r in evaluate(runs)}
    for cid in ('ncfs_smallest', 'ncfs_under_load', 'ncfo_close_then_worse', 'pid_worst', 'conclusion'):
        assert rows[cid].verdict == NOT_RUN and rows[cid].ours == '-', cid
        assert rows[cid].missing == (('paper_sim_nominal', 'pid'),)
        assert 'no run of paper_sim_nominal/pid' in rows[cid].why
    assert rows['rig_circle'].verdict == HOLDS
    # The adaptive set-up is not among the runs: its rows wait for it ...
    assert rows['adaptation_tracking'].verdict == NOT_RUN
    assert rows['adaptation_bounds'].verdict == NOT_RUN
    # ... and read it once a run of that scenario is given.
    v = verdicts(paper_like() + [fake_metrics('paper_sim_adaptive', 'ncfs', 0.06, 0.22, fraction=0.1)])
    assert v['adaptation_tracking'] == HOLDS          # the whole-run max, 1.1x the nominal one
    assert v['adaptation_bounds'] == HOLDS
    v = verdicts(paper_like() + [fake_metrics('paper_sim_adaptive', 'ncfs', 0.06, 0.3, fraction=0.1)])
    assert v['adaptation_tracking'] == FAILS          # 1.5x


def test_a_run_that_ends_before_the_onset_cannot_judge_the_after_side():
    runs = paper_like()
    for m in runs[:3]:
        for key in _AXES:
            m['pose_error'][key]['after'] = None
    rows = {r.claim.id: r for r in evaluate(runs)}
    for cid in ('ncfs_under_load', 'ncfs_smallest', 'ncfo_close_then_worse', 'pid_worst', 'conclusion'):
        assert rows[cid].verdict == NOT_RUN and rows[cid].ours == '-', cid
        assert 'no data after the onset' in rows[cid].why, cid
    assert rows['rig_circle'].verdict == HOLDS
    # A shortened literal test (the demo's --duration 20) never switches the adaptation on:
    # not run, not "holds".
    for key in _AXES:
        runs[3]['pose_error'][key]['after'] = None
    rows = {r.claim.id: r for r in evaluate(runs)}
    assert rows['adaptation_literal_tracking'].verdict == NOT_RUN
    assert rows['adaptation_literal_bounds'].verdict == NOT_RUN


def test_bounds_rule_reads_theta1_and_theta4():
    runs = paper_like()
    m = next(m for m in runs if m['scenario'] == 'paper_sim')
    for leg in m['theta_fraction_on_bound']:
        leg[0], leg[3] = 0.0, 0.0
    assert verdicts(runs)['adaptation_literal_bounds'] == FAILS
    m['theta_fraction_on_bound'][2][3] = 0.25
    row = next(r for r in evaluate(runs) if r.claim.id == 'adaptation_literal_bounds')
    assert row.verdict == IN_PART and 'theta_hat4 on a bound 0-25 % of the run' in row.ours
    assert 'theta_hat1 on a bound 0 % of the run' in row.ours


def test_write_claims_draws_the_paper_figures(tmp_path, record_factory, monkeypatch):
    from hexapod_tools import figures
    from hexapod_tools.results import compute_metrics, save_npz

    drawn = {}
    real = figures.Figure.savefig

    def spy(fig, path, **kw):
        drawn[pathlib.Path(path).stem] = [
            (ax.get_ylabel(), [ln.get_label() for ln in ax.get_lines() if not ln.get_label().startswith('_')],
             len(ax.get_lines())) for ax in fig.axes]
        return real(fig, path, **kw)
    monkeypatch.setattr(figures.Figure, 'savefig', spy)
    metrics, paths = [], {}
    for seed, (sc, ctl) in enumerate((('paper_sim_nominal', 'pid'), ('paper_sim_nominal', 'ncfo'),
                                      ('paper_sim_nominal', 'ncfs'), ('paper_sim', 'ncfs'))):
        rec = record_factory(n=300, controller=ctl, scenario=sc, onset=0.3, seed=seed)
        save_npz(rec, tmp_path / f'{sc}-{ctl}.npz')
        paths[(sc, ctl)] = tmp_path / f'{sc}-{ctl}.npz'
        metrics.append(compute_metrics(rec, 1.0))
    md, text = claims.write_claims(metrics, paths, tmp_path / 'out')
    out = tmp_path / 'out'
    assert md == out / 'claims.md' and md.read_text() == text
    assert sorted(drawn) == ['fig04-09_position', 'fig05-09_orientation', 'fig08_adaptation_literal',
                             'fig10-11_literal']
    for stem in drawn:
        assert (out / 'figures' / f'{stem}.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    # Figs. 4-9: a panel per axis in the paper's units, the three controllers overlaid, the onset dashed.
    assert drawn['fig04-09_position'] == [(f'{a} error (mm)', ['pid', 'ncfo', 'ncfs'], 4) for a in 'xyz']
    assert drawn['fig05-09_orientation'] == [(f'psi_{a} error (deg)', ['pid', 'ncfo', 'ncfs'], 4)
                                             for a in 'xyz']
    # Runs of two scenarios are named with them; the literal test's ncfo is not among the runs.
    assert [p[1] for p in drawn['fig08_adaptation_literal']] == [
        ['ncfs (paper_sim_nominal)', 'ncfs (paper_sim)']] * 3
    # Figs. 10-11: theta_hat_1 and theta_hat_4 of the six legs, the two bounds, the onset.
    assert drawn['fig10-11_literal'] == [
        (f'theta_hat_{j}', [f'leg {i}' for i in range(1, 7)], 6 + 2 + 1) for j in (1, 4)]
    table = [ln for ln in text.splitlines() if ln.startswith('| ') and ln[2].isdigit()]
    assert len(table) == len(claims.CLAIMS)
    assert '[fig04-09_position](figures/fig04-09_position.png)' in text
    assert 'fig13-14_circle (not run)' in text
    got = json.loads((out / 'claims.json').read_text())
    assert [r['id'] for r in got] == [c.id for c in claims.CLAIMS]
    assert {r['id']: r['verdict'] for r in got}['rig_circle'] == NOT_RUN


def test_paper_figure_refuses_an_unknown_quantity(tmp_path, record_factory):
    from hexapod_tools.figures import write_paper_figure
    with pytest.raises(ValueError, match='quantities must be among'):
        write_paper_figure([record_factory(n=50)], ('roll',), 't', tmp_path / 'f.png')


def test_report_opens_with_the_claims(tmp_path, record_factory):
    from hexapod_tools.record_bag import write_record_bag
    from hexapod_tools.report import main

    bags = []
    for seed, ctl in enumerate(('ncfs', 'pid')):
        write_record_bag(record_factory(n=200, controller=ctl, scenario='paper_circle', onset=None, seed=seed),
                         tmp_path / ctl / 'bag')
        bags.append(str(tmp_path / ctl / 'bag'))
    assert main([*bags, '--out', str(tmp_path / 'out'), '--wall-time', '1', '--quiet']) == 0
    report = (tmp_path / 'out' / 'report.md').read_text()
    assert report.startswith("# The paper's claims, checked against these runs")
    assert report.index('# Controller comparison') > report.index('| 10 | 5 | Rig circle')
    assert (tmp_path / 'out' / 'figures' / 'fig13-14_circle.png').exists()
    row = next(ln for ln in report.splitlines() if ln.startswith('| 10 |'))
    assert '**' + NOT_RUN + '**' not in row                      # both runs of the circle are there


def test_readme_block_is_the_committed_runs_table():
    assert claims.main(['readme', '--runs', str(_REPO / 'docs' / 'claims' / 'runs.json'),
                        '--readme', str(_REPO / 'README.md'), '--check']) == 0


def test_readme_check_sees_a_changed_run(tmp_path, capsys):
    doc = {'produced_by': 'a test', 'runs': paper_like()}
    runs = tmp_path / 'runs.json'
    runs.write_text(json.dumps(doc))
    readme = tmp_path / 'README.md'
    readme.write_text(f'intro\n\n{claims.README_BEGIN}\nold\n{claims.README_END}\n\nrest\n')
    assert claims.main(['readme', '--runs', str(runs), '--readme', str(readme), '--check']) == 1
    assert claims.main(['readme', '--runs', str(runs), '--readme', str(readme)]) == 0
    text = readme.read_text()
    assert text.startswith('intro\n\n') and text.endswith('\n\nrest\n')
    assert '| Rig circle x = 0.1 cos(pi t/8), y = 0.1 sin(pi t/8) m: max error PID 5 mm, NCFS 1.4 mm' in text
    assert claims.main(['readme', '--runs', str(runs), '--readme', str(readme), '--check']) == 0
    changed = copy.deepcopy(doc)
    _set(changed['runs'], 'paper_circle', 'ncfs', 'x_m', 'before', 6.0)
    runs.write_text(json.dumps(changed))
    capsys.readouterr()
    assert claims.main(['readme', '--runs', str(runs), '--readme', str(readme), '--check']) == 1
    assert 'is not what' in capsys.readouterr().err


def test_save_collects_the_metrics_under_a_directory(tmp_path):
    for m in paper_like()[:2]:
        d = tmp_path / 'res' / m['controller']
        d.mkdir(parents=True)
        (d / 'metrics.json').write_text(json.dumps({**m, 'wall_time_s': 3.0, 'theta_final': []}))
    assert claims.main(['save', str(tmp_path / 'res'), '--out', str(tmp_path / 'runs.json'),
                        '--produced-by', 'two runs']) == 0
    doc = json.loads((tmp_path / 'runs.json').read_text())
    assert doc['produced_by'] == 'two runs'
    assert [(m['scenario'], m['controller']) for m in doc['runs']] == [
        ('paper_sim_nominal', 'ncfo'), ('paper_sim_nominal', 'ncfs')]
    assert 'wall_time_s' not in doc['runs'][0]
