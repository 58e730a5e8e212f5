"""hexapod_tools.bench_page: the benchmark page rendered from recorded JSON, and the
repository's page held to its JSON."""
from __future__ import annotations

import json
import pathlib

import pytest

from hexapod_tools import bench_page
from hexapod_tools.bench_page import main, record, render

_REPO = pathlib.Path(__file__).resolve().parents[3]

SPEC = """\
header: |
  # Bench
footer: |
  The end.
benchmarks:
  - name: speed
    title: how fast
    description: one loop, timed.
    figures:
      - label: real-time factor
        key: rtf
        format: '.1f'
        baseline: base.rtf
        baseline_label: the reference
        target: {op: '>=', value: 200}
      - label: step
        key: timing.step_us
        unit: us
        target: {op: '<=', value: 20}
      - label: rate
        key: rate_hz
        unit: Hz
        target: {op: between, value: [495, 505]}
      - label: renamed away
        key: timing.gone_us
        target: {op: '<=', value: 1}
  - name: never
    title: not yet run
    figures:
      - {key: anything}
"""

RESULT = {'rtf': 67.68, 'base': {'rtf': 2.93}, 'timing': {'step_us': 14.09}, 'rate_hz': 500.2}


def _fixture(tmp_path: pathlib.Path, result: dict = RESULT) -> pathlib.Path:
    bench = tmp_path / 'docs' / 'bench'
    bench.mkdir(parents=True)
    (bench / 'targets.yaml').write_text(SPEC)
    record(json.dumps(result), 'speed', bench, commit='abc1234', started_utc='2026-01-02T03:04:05Z',
           loadavg_start=1.25, command='scripts/bench.sh --save speed')
    return bench


def _render(bench: pathlib.Path) -> bench_page.Rendered:
    spec = bench_page.load_spec(bench / 'targets.yaml')
    return render(spec, bench_page.load_records(bench, [b['name'] for b in spec['benchmarks']]))


def _row(text: str, label: str) -> list[str]:
    rows = [ln for ln in text.splitlines() if ln.startswith(f'| {label} (')]
    assert len(rows) == 1, (label, text)
    return [c.strip() for c in rows[0].strip('|').split(' | ')]


def test_record_wraps_the_line_with_its_provenance(tmp_path):
    bench = tmp_path / 'bench'
    path = record('compiling...\n' + json.dumps(RESULT) + '\n', 'speed', bench, commit='abc1234-dirty',
                  started_utc='2026-01-02T03:04:05Z', loadavg_start=1.25, command='scripts/bench.sh --save speed')
    doc = json.loads(path.read_text())
    assert path == bench / 'speed.json'
    assert doc['result'] == RESULT
    assert doc['commit'] == 'abc1234-dirty' and doc['recorded_utc'] == '2026-01-02T03:04:05Z'
    assert doc['loadavg_1min_start'] == 1.25 and doc['loadavg_1min_end'] >= 0.0
    assert doc['machine_cpus'] >= 1 and doc['command'] == 'scripts/bench.sh --save speed'


def test_record_refuses_output_without_json(tmp_path):
    with pytest.raises(bench_page.SpecError, match='no JSON object'):
        record('Traceback: boom\n', 'speed', tmp_path, commit='x', started_utc='2026-01-02T03:04:05Z',
               loadavg_start=0.0, command='c')
    assert not (tmp_path / 'speed.json').exists()


def test_values_baselines_and_met(tmp_path):
    page = _render(_fixture(tmp_path))
    text = page.text
    assert text.splitlines()[2] == '# Bench' and text.rstrip().endswith('The end.')
    assert _row(text, 'real-time factor') == ['real-time factor (`rtf`)', '67.7', '2.9 (the reference)',
                                              '>= 200', '**no**']
    assert _row(text, 'step') == ['step (`timing.step_us`)', '14.09 us', '-', '<= 20 us', 'yes']
    assert _row(text, 'rate') == ['rate (`rate_hz`)', '500.2 Hz', '-', '495 to 505 Hz', 'yes']
    assert 'Recorded at commit `abc1234`, 2026-01-02T03:04:05Z' in text
    assert 'load average (1 min) 1.25 at the start' in text
    # the summary counts the met targets of the recorded figures (the missing one is not met)
    assert '| [`speed`](#speed-how-fast) | `abc1234`, 2026-01-02T03:04:05Z, load 1.25-' in text
    assert '| 2 of 4 |' in text


def test_a_target_not_met_shows_as_not_met(tmp_path):
    page = _render(_fixture(tmp_path, dict(RESULT, rtf=250.0, rate_hz=480.0)))
    assert _row(page.text, 'real-time factor')[-1] == 'yes'
    assert _row(page.text, 'rate')[-1] == '**no**'


def test_a_missing_key_is_reported(tmp_path):
    page = _render(_fixture(tmp_path))
    assert page.missing == ['speed: no key timing.gone_us in docs/bench/speed.json']
    assert _row(page.text, 'renamed away')[1:] == ['**missing**: no `timing.gone_us` in speed.json', '-',
                                                   '<= 1', '? (no figure)']


def test_a_missing_benchmark_file_is_not_run(tmp_path):
    page = _render(_fixture(tmp_path))
    assert page.not_run == ['never']
    assert '| `never` | not run | - |' in page.text
    assert '*Not run*: no `docs/bench/never.json` yet (`scripts/bench.sh --save never`).' in page.text


def test_check_holds_the_page_to_the_json(tmp_path, capsys):
    bench = _fixture(tmp_path)
    args = ['--root', str(tmp_path)]
    assert main(args + ['--check']) == 1               # no page yet
    assert main(args) == 0
    assert (tmp_path / 'docs' / 'BENCHMARKS.md').read_text() == _render(bench).text
    assert main(args + ['--check']) == 0
    record(json.dumps(dict(RESULT, rtf=70.0)), 'speed', bench, commit='def5678',
           started_utc='2026-01-03T03:04:05Z', loadavg_start=1.0, command='c')
    assert main(args + ['--check']) == 1               # a new run, the page not rendered again
    assert 'is not what' in capsys.readouterr().err


def test_a_bad_target_op_is_refused(tmp_path):
    bench = _fixture(tmp_path)
    (bench / 'targets.yaml').write_text(SPEC.replace("op: '>='", "op: '=>'"))
    with pytest.raises(bench_page.SpecError, match='target needs op'):
        bench_page.load_spec(bench / 'targets.yaml')
    assert main(['--root', str(tmp_path)]) == 2


def test_the_repository_page_is_what_its_json_renders():
    """docs/BENCHMARKS.md is generated: after `scripts/bench.sh --save ...` run
    `python -m hexapod_tools.bench_page`; every key of targets.yaml is in its recorded file."""
    bench = _REPO / 'docs' / 'bench'
    assert main(['--root', str(_REPO), '--check']) == 0
    assert _render(bench).missing == []
