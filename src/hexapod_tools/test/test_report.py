"""report: a record serialised per step into a bag comes back with the same metrics."""
from __future__ import annotations

import json
import numpy as np
import pytest

from hexapod_tools.figures import FIGURE_NAMES
from hexapod_tools.results import compute_metrics, load_npz
from hexapod_tools.record_bag import write_record_bag
from hexapod_tools.report import main


def test_report_reproduces_metrics(tmp_path, record_factory, metrics_close):
    rec = record_factory(n=750, onset=0.8, seed=21, controller='ncfo', scenario='step_dist')
    write_record_bag(rec, tmp_path / 'bag')
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out'), '--wall-time', '0.37']) == 0
    got = json.loads((tmp_path / 'out' / 'metrics.json').read_text())
    want = compute_metrics(rec, 0.37)
    assert got['pose_error']['x_m']['after'] is not None
    metrics_close(want, got)
    back = load_npz(tmp_path / 'out' / 'record.npz')
    np.testing.assert_array_equal(back.theta_hat, rec.theta_hat)
    np.testing.assert_array_equal(back.t_s, rec.t_s)
    for name in FIGURE_NAMES:
        assert (tmp_path / 'out' / name).stat().st_size > 0
    assert (tmp_path / 'out' / 'report.md').exists()


def test_report_default_wall_time_and_cli_metadata(tmp_path, record_factory, metrics_close):
    """Without run_info, metadata comes from flags; wall time from the bag (real time)."""
    rec = record_factory(n=400, onset=None, seed=4)
    write_record_bag(rec, tmp_path / 'bag', run_info=False, seq0=1000)
    rc = main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out'), '--scenario', 'sc',
               '--controller', 'pid', '--disturbance-onset', 'none',
               '--theta-min', ','.join(map(str, rec.theta_min)),
               '--theta-max', ','.join(map(str, rec.theta_max))])
    assert rc == 0
    got = json.loads((tmp_path / 'out' / 'metrics.json').read_text())
    assert got['scenario'] == 'sc' and got['controller'] == 'pid'
    assert got['real_time_factor'] == pytest.approx(1.0, abs=1e-9)
    assert got['pose_error']['z_m']['after'] is None
    want = compute_metrics(rec, got['wall_time_s'])
    want['scenario'], want['controller'] = 'sc', 'pid'
    metrics_close(want, got)


def test_report_needs_theta_bounds(tmp_path, record_factory, capsys):
    write_record_bag(record_factory(n=50), tmp_path / 'bag', run_info=False)
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out')]) == 1
    assert 'parameter bounds unknown' in capsys.readouterr().err


@pytest.mark.parametrize('kind', ['gap', 'duplicate', 'missing_topic'])
def test_report_refuses_holes(tmp_path, record_factory, capsys, kind):
    rec = record_factory(n=200, seed=8)
    kwargs = {'gap': dict(skip=[('/hexapod/leg_state', 50), ('/hexapod/leg_state', 51),
                                ('/hexapod/valve_command', 120)]),
              'duplicate': dict(duplicate=[('/hexapod/controller/status', 10)]),
              'missing_topic': dict(omit_topics=['/hexapod/plant/truth'])}[kind]
    write_record_bag(rec, tmp_path / 'bag', **kwargs)
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out')]) == 1
    err = capsys.readouterr().err
    assert not (tmp_path / 'out' / 'metrics.json').exists()
    if kind == 'gap':
        assert '/hexapod/leg_state: 2 missing sequence(s), first [50, 51]' in err
        assert '/hexapod/valve_command: 1 missing sequence(s), first [120]' in err
    elif kind == 'duplicate':
        assert '/hexapod/controller/status: 1 duplicate(s), first at [10]' in err
    else:
        assert 'missing from the bag: /hexapod/plant/truth' in err


def test_report_skips_the_watchdogs_safe_repeats(tmp_path, record_factory, capsys, metrics_close):
    """A realtime bag: the controller's watchdog repeats the last answered sequence with
    its safe output (mid-run and after the plant stopped); those repeats are skipped and
    counted, the record is the clean one.  A repeat that is not a safe output is still a
    duplicate (test_report_refuses_holes)."""
    rec = record_factory(n=120, seed=10)
    write_record_bag(rec, tmp_path / 'clean')
    write_record_bag(rec, tmp_path / 'bag', safe_repeats=[(40, 3), (119, 25)])
    assert main([str(tmp_path / 'clean'), '--out', str(tmp_path / 'a'), '--wall-time', '1']) == 0
    capsys.readouterr()
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'b'), '--wall-time', '1']) == 0
    err = capsys.readouterr().err
    assert '/hexapod/valve_command: 28 watchdog safe output(s) repeating an answered sequence skipped' in err
    assert '/hexapod/controller/status: 28 watchdog safe output(s)' in err
    np.testing.assert_array_equal(load_npz(tmp_path / 'b' / 'record.npz').valve_input, rec.valve_input)
    a = json.loads((tmp_path / 'a' / 'metrics.json').read_text())
    b = json.loads((tmp_path / 'b' / 'metrics.json').read_text())
    metrics_close(a, b)


def test_report_trims_to_common_range(tmp_path, record_factory, capsys):
    """A topic that starts early/ends late is trimmed (counted), not an error."""
    rec = record_factory(n=100, seed=9)
    skip = [(t, 0) for t in ('/hexapod/setpoint', '/hexapod/leg_reference')]
    skip += [('/hexapod/valve_command', 99)]
    write_record_bag(rec, tmp_path / 'bag', skip=skip)
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out'), '--wall-time', '1']) == 0
    err = capsys.readouterr().err
    assert '/hexapod/leg_state: 2 message(s) outside the common sequence range [1, 98] trimmed' in err
    back = load_npz(tmp_path / 'out' / 'record.npz')
    np.testing.assert_array_equal(back.pose_true, rec.pose_true[1:99])


def test_report_several_bags(tmp_path, record_factory, metrics_close):
    a = record_factory(n=120, controller='ncfs', seed=1)
    b = record_factory(n=120, controller='ncfo', seed=2)
    write_record_bag(a, tmp_path / 'x' / 'run')
    write_record_bag(b, tmp_path / 'y' / 'run')
    assert main([str(tmp_path / 'x' / 'run'), str(tmp_path / 'y' / 'run'),
                 '--out', str(tmp_path / 'out'), '--wall-time', '1']) == 0
    # Same bag names: the output subdirectories take the parents' names.
    for sub, rec in (('x', a), ('y', b)):
        got = json.loads((tmp_path / 'out' / sub / 'metrics.json').read_text())
        metrics_close(compute_metrics(rec, 1.0), got)
    text = (tmp_path / 'out' / 'report.md').read_text()
    assert '| ncfs |' in text and '| ncfo |' in text
    assert '](y/position_errors.png)' in text


def test_report_names_distinct_bags_by_their_own_names(tmp_path, record_factory):
    a = record_factory(n=60, controller='ncfs', seed=1)
    write_record_bag(a, tmp_path / 'x' / 'first')
    write_record_bag(a, tmp_path / 'x' / 'second')
    assert main([str(tmp_path / 'x' / 'first'), str(tmp_path / 'x' / 'second'),
                 '--out', str(tmp_path / 'out'), '--wall-time', '1']) == 0
    assert (tmp_path / 'out' / 'first' / 'metrics.json').exists()
    assert (tmp_path / 'out' / 'second' / 'metrics.json').exists()


def test_report_reads_sqlite3_bags(tmp_path, record_factory, metrics_close):
    from rosbags.rosbag2 import StoragePlugin
    rec = record_factory(n=150, seed=12)
    write_record_bag(rec, tmp_path / 'bag', storage=StoragePlugin.SQLITE3)
    assert list((tmp_path / 'bag').glob('*.db3'))
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out'), '--wall-time', '1']) == 0
    metrics_close(compute_metrics(rec, 1.0),
                  json.loads((tmp_path / 'out' / 'metrics.json').read_text()))


def _realtime_pair(record_factory, n=600, lead_periods=3, offset_s=0.0007):
    """A plant record with smooth desired signals and the realtime reference beside it:
    the trajectory's ticks start ``lead_periods`` before the plant's step 0 and sit
    ``offset_s`` after its period grid, sequence 0 at its first tick."""
    import dataclasses

    rec = record_factory(n=n, seed=31, onset=0.5)
    dt = rec.control_period_s

    def desired(t):
        w = 2.0 * np.pi * np.array([1.0, 0.7, 0.5, 1.3, 0.9, 0.6])
        pose = np.array([0.0, 0.0, 1.6, 0.0, 0.0, 0.0]) + 0.02 * np.sin(np.outer(t, w))
        return pose, 0.25 + 0.03 * np.cos(np.outer(t, w))

    pose, stroke = desired(rec.t_s)
    rec = dataclasses.replace(rec, pose_desired=pose, stroke_desired_m=stroke)
    t_ref = (np.arange(n + 2 * lead_periods) - lead_periods) * dt + offset_s
    pose_r, stroke_r = desired(t_ref)
    ref = dataclasses.replace(record_factory(n=t_ref.size, seed=32), t_s=t_ref,
                              pose_desired=pose_r, stroke_desired_m=stroke_r)
    return rec, ref


def test_stamp_join_interpolates_the_realtime_reference(tmp_path, record_factory):
    """--join stamp (and auto with run_info clock_mode realtime): the reference comes back
    at the plant's sample instants (to linear interpolation, < 1 um here), where the
    sequence join is 3.35 periods off; the plant side is untouched."""
    from hexapod_tools.report import ReportError, record_from_bag

    rec, ref = _realtime_pair(record_factory)
    write_record_bag(rec, tmp_path / 'bag', reference=ref, run_info_extra={'clock_mode': 'realtime'})
    notes = []
    got, _ = record_from_bag(tmp_path / 'bag', notes=notes)          # auto -> stamp
    assert any('stamp join' in n for n in notes), notes
    assert got.n_steps == rec.n_steps
    np.testing.assert_array_equal(got.t_s, rec.t_s)
    np.testing.assert_allclose(got.pose_desired, rec.pose_desired, rtol=0, atol=1e-6)
    np.testing.assert_allclose(got.stroke_desired_m, rec.stroke_desired_m, rtol=0, atol=1e-6)
    for field in ('pose_true', 'stroke_true_m', 'valve_input', 'theta_hat', 'disturbance_n'):
        np.testing.assert_array_equal(getattr(got, field), getattr(rec, field))
    by_seq, _ = record_from_bag(tmp_path / 'bag', overrides={'join': 'sequence'})
    assert by_seq.t_s[0] == 0.0 and by_seq.n_steps == rec.n_steps
    off = np.abs(by_seq.pose_desired - rec.pose_desired)
    assert off.max() > 1e-4, 'control: the sequence join compares other instants'
    with pytest.raises(ReportError, match="join 'nearest': must be one of auto, sequence, stamp"):
        record_from_bag(tmp_path / 'bag', overrides={'join': 'nearest'})


@pytest.mark.parametrize('case', ['plant_periods_missing', 'reference_gap', 'too_many_missing'])
def test_stamp_join_leaves_out_and_counts_what_it_cannot_join(tmp_path, record_factory, case):
    from hexapod_tools.report import ReportError, record_from_bag

    rec, ref = _realtime_pair(record_factory)
    skip = {'plant_periods_missing': [('/hexapod/leg_state', 200), ('/hexapod/plant/truth', 200),
                                      ('/hexapod/valve_command', 301)],
            'reference_gap': [('/hexapod/setpoint', j) for j in range(250, 255)],
            'too_many_missing': [('/hexapod/leg_state', k) for k in range(100, 140)]}[case]
    write_record_bag(rec, tmp_path / 'bag', reference=ref, skip=skip)
    notes = []
    if case == 'too_many_missing':
        with pytest.raises(ReportError, match='40 of the plant.s 600 steps .* left out'):
            record_from_bag(tmp_path / 'bag', overrides={'join': 'stamp'}, notes=notes)
        return
    got, _ = record_from_bag(tmp_path / 'bag', overrides={'join': 'stamp'}, notes=notes)
    text = '\n'.join(notes)
    if case == 'plant_periods_missing':
        assert got.n_steps == rec.n_steps - 2
        assert "/hexapod/leg_state: 1 of the plant's sequences [0, 599] not in the bag" in text
        assert "/hexapod/valve_command: 1 of the plant's sequences" in text
        kept = np.setdiff1d(np.arange(rec.n_steps), [200, 301])
    else:
        # setpoint row j is at (j - 3) periods + 0.7 ms: rows 249 and 255 bracket a
        # 6-period hole, which holds the plant steps 247..252
        assert '/hexapod/setpoint: 6 step(s) in a reference gap of more than 3 periods left out' in text
        kept = np.setdiff1d(np.arange(rec.n_steps), np.arange(247, 253))
        assert got.n_steps == kept.size
    np.testing.assert_array_equal(got.t_s, rec.t_s[kept])
    np.testing.assert_allclose(got.pose_desired, rec.pose_desired[kept], rtol=0, atol=1e-6)


@pytest.mark.parametrize('period', ['0', '-0.002', 'nan'])
def test_report_refuses_a_bad_control_period(tmp_path, record_factory, capsys, period):
    write_record_bag(record_factory(n=50), tmp_path / 'bag')
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out'), f'--control-period={period}']) == 1
    assert 'control_period_s must be a positive number of seconds' in capsys.readouterr().err
    assert not (tmp_path / 'out' / 'metrics.json').exists()


def _progress_lines(text: str, label: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.startswith(label + ':')]


def test_report_without_a_terminal_shows_a_line_per_10_percent(tmp_path, record_factory):
    """The CLI as a script or CI runs it (stderr a pipe, not a terminal): one progress line
    at each 10 % of the bag's messages, counted from its metadata; none with --quiet."""
    import os
    import pathlib
    import subprocess
    import sys

    import hexapod_tools
    from hexapod_tools.report import bag_message_count

    rec = record_factory(n=200, seed=4)
    write_record_bag(rec, tmp_path / 'bag')
    total = bag_message_count(tmp_path / 'bag')
    assert total == 6 * 200 + 1                       # the six step topics and run_info
    # the subprocess imports the hexapod_tools this test imports (source or install)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(pathlib.Path(hexapod_tools.__file__).parents[1]), os.environ.get('PYTHONPATH', '')]))

    def run(*extra):
        return subprocess.run([sys.executable, '-m', 'hexapod_tools.report', str(tmp_path / 'bag'),
                               '--out', str(tmp_path / 'out'), '--wall-time', '1', *extra],
                              capture_output=True, text=True, timeout=300, env=env)

    r = run()
    assert r.returncode == 0, r.stderr
    lines = _progress_lines(r.stderr, 'report bag')
    assert [int(ln.split()[2]) for ln in lines] == list(range(10, 101, 10)), r.stderr
    assert f'({total} of {total} messages, ' in lines[-1] and 'messages per wall s' in lines[-1]
    assert '\r' not in r.stderr
    assert 'report: wrote' in r.stdout
    q = run('--quiet')
    assert q.returncode == 0, q.stderr
    assert _progress_lines(q.stderr, 'report bag') == [] and ' % (' not in q.stderr
    assert 'report: wrote' in q.stdout and (tmp_path / 'out' / 'metrics.json').exists()


def test_report_progress_runs_over_the_bags(tmp_path, record_factory, capsys):
    """Two bags: the percentages are of both bags' messages, the label names the bag read;
    a bag that cannot be opened counts no messages and is reported as before."""
    write_record_bag(record_factory(n=100, seed=1), tmp_path / 'x' / 'run')
    write_record_bag(record_factory(n=300, seed=2), tmp_path / 'y' / 'run')
    assert main([str(tmp_path / 'x' / 'run'), str(tmp_path / 'y' / 'run'),
                 '--out', str(tmp_path / 'out'), '--wall-time', '1']) == 0
    err = capsys.readouterr().err
    first = _progress_lines(err, 'report bag 1 of 2 (x)')
    second = _progress_lines(err, 'report bag 2 of 2 (y)')
    # x holds 601 of the 2402 messages: it reaches 20 %, y takes it from there to 100 %
    assert [int(ln.split()[6]) for ln in first] == [10, 20], err
    assert [int(ln.split()[6]) for ln in second] == list(range(30, 101, 10)), err
    assert '(2402 of 2402 messages, ' in second[-1]
    bags = [str(tmp_path / 'x' / 'run'), str(tmp_path / 'x' / 'none')]
    assert main(bags + ['--out', str(tmp_path / 'out2'), '--wall-time', '1']) == 1
    err = capsys.readouterr().err
    assert 'no such bag' in err                       # a bag without messages to count: 0 of them
    assert '(601 of 601 messages, ' in _progress_lines(err, 'report bag 1 of 2 (run)')[-1]
    assert main(bags + ['--out', str(tmp_path / 'out3'), '--wall-time', '1', '--quiet']) == 1
    err = capsys.readouterr().err
    assert 'no such bag' in err and ' % (' not in err


def _published(n: int, **short) -> dict:
    """run_info keys of two writers stating n messages on each per-step topic."""
    plant = {'/hexapod/leg_state': n, '/hexapod/plant/truth': n}
    other = {'/hexapod/setpoint': n, '/hexapod/leg_reference': n, '/hexapod/valve_command': n,
             '/hexapod/controller/status': n}
    for topic, extra in short.items():
        (plant if topic in plant else other)[topic] += extra
    return {'published_by_plant_node': plant, 'published_by_others': other}


def test_report_says_complete_when_every_published_message_is_there(tmp_path, record_factory, capsys):
    rec = record_factory(n=120, seed=3)
    write_record_bag(rec, tmp_path / 'bag', run_info_extra=_published(120))
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out'), '--quiet']) == 0
    assert 'complete: every message published on 6 topics is in the bag' in capsys.readouterr().err


def test_report_counts_what_is_missing_per_topic(tmp_path, record_factory, capsys):
    rec = record_factory(n=120, seed=3)
    # the tail of the valve commands lost (the report's join trims it), and two writers
    # that published more than the bag holds
    skip = [('/hexapod/valve_command', k) for k in range(100, 120)]
    write_record_bag(rec, tmp_path / 'bag', skip=skip,
                     run_info_extra=_published(120, **{'/hexapod/leg_state': 3}))
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out'), '--quiet']) == 0
    err = capsys.readouterr().err
    assert ('incomplete: /hexapod/leg_state: 3 of 123 missing, '
            '/hexapod/valve_command: 20 of 120 missing') in err


def test_report_says_when_it_cannot_tell(tmp_path, record_factory, capsys):
    write_record_bag(record_factory(n=60, seed=3), tmp_path / 'bag')
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out'), '--quiet']) == 0
    assert 'completeness unknown' in capsys.readouterr().err


def test_report_refuses_a_malformed_published_count(tmp_path, record_factory, capsys):
    write_record_bag(record_factory(n=60, seed=3), tmp_path / 'bag',
                     run_info_extra={'published_by_x': {'/hexapod/leg_state': -1}})
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out'), '--quiet']) == 1
    assert 'published_by_x: count of /hexapod/leg_state is -1' in capsys.readouterr().err
