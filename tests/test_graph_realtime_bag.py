"""System test: a realtime run recorded to a bag from its first step, and the report on it.

The realtime writers keep no history (hexapod_ros.qos), so the plant's clock starts only
once the recorder has announced that it matched every writer it records and the
controller and kinematics nodes that DDS matched their writers to it
(realtime.wait_for_ready, scripts/graph.sh), and the reference's t = 0 once the
first LegState arrives: every per-step topic is recorded from the run's start.  The
report joins a realtime bag's reference to the plant's samples by stamp (run_info's
clock_mode): realtime sequences can jump where the plant caught up late ticks (those
periods are integrated, not published), which it leaves out and counts, and it skips
the watchdog's safe outputs that repeat the last answered sequence after the plant stops.
"""
from __future__ import annotations

import numpy as np
import pytest

from hexapod_testing import ERROR_VS_LOCKSTEP_MAX, bag_sequences, run_graph

pytestmark = [pytest.mark.dds, pytest.mark.system, pytest.mark.realtime, pytest.mark.realtime_graph]

DURATION_S = 3.0


def test_realtime_bag_starts_with_the_run_and_reports(ros_env, tmp_path):
    from hexapod_tools.report import record_from_bag
    from hexapod_tools.run_logs import loop_stalls
    from hexapod_tools.simulate import load_scenario, run_scenario

    bag = tmp_path / 'bag'
    run, logs = run_graph(['--mode', 'realtime', '--scenario', 'paper_sim_nominal', '--controller', 'pid',
                           '--duration', str(DURATION_S), '--bag', str(bag)], ros_env, tmp_path / 'logs', 300.0)
    assert run.returncode == 0, run.stderr[-3000:] + logs
    n = int(round(DURATION_S / 0.002))
    seqs = bag_sequences(bag)
    ls = seqs['/hexapod/leg_state']
    assert ls[0] == 0 and ls[-1] == n and all(b > a for a, b in zip(ls, ls[1:])), (ls[:3], ls[-3:])
    assert seqs['/hexapod/setpoint'][0] == 0, 'the reference started before the recorder matched'
    assert seqs['/hexapod/leg_reference'][0] == 0, f'{seqs["/hexapod/leg_reference"][:3]}\n{logs}'
    # The loop's own account of the run: late ticks the plant caught up, watchdog trips.
    # Where the machine stalled the loop (this VM: stalls of up to ~3 ms, ~80/s above
    # 50 us), the recorder beside it is starved too and the bag's completeness is not
    # this design's to guarantee (issue 15): then the report's accounting is checked
    # on the bag as it is, and what completeness showed is printed.
    stalls = loop_stalls(tmp_path / 'logs')     # before the plant's end: the trip after it is the watchdog's job
    only = sorted(set(ls) ^ set(seqs['/hexapod/plant/truth']))
    first = {t: seqs[t][0] for t in ('/hexapod/leg_reference', '/hexapod/valve_command',
                                     '/hexapod/controller/status')}
    missing = sorted(set(range(n + 1)) - set(ls))
    print(f'[realtime bag] loop stalls logged: {stalls}; first recorded sequence: {first}; '
          f'{len(only)} sequences in one of LegState/PlantTruth only; {len(missing)} plant '
          'periods caught up, not published')
    # The start gates hold the clock until every reader of LegState (the trajectory's
    # start trigger among them) is matched, so the controller answers from the first
    # samples (seen, when the trajectory's reader was not waited for: ValveCommands from
    # 165-1389 on). Reference 0 answers LegState 0, so the first answer is to LegState 1
    # (2 when the reference is late); a stalled start delays it by the stall's periods
    # (the longest logged here ~60 ms: 30 periods), so 50 when the loop stalled.
    limit = 50 if stalls.any else 3
    assert first['/hexapod/valve_command'] <= limit and first['/hexapod/controller/status'] <= limit, \
        f'{first}\n{logs}'
    if stalls.any:
        notes: list[str] = []
        rec, _ = record_from_bag(bag, notes=notes, max_missing_fraction=1.0)
        print('[realtime bag] (loop stalled: completeness not judged)', '; '.join(notes))
        assert any(note.startswith('stamp join') for note in notes), notes
        assert rec.n_steps <= len(set(ls) & set(seqs['/hexapod/plant/truth']))
        assert np.ptp(rec.stroke_true_m[:, 0]) > 1e-3     # the platform moved
        return
    assert ls == seqs['/hexapod/plant/truth'], \
        f'LegState and PlantTruth are published together; in one only: {only[:20]} ({len(only)})\n{logs}'
    assert len(missing) < 0.05 * n, f'{len(missing)} plant periods caught up, not published'
    # run_info says realtime: the report joins the reference by stamp (the sequence join
    # of a realtime bag compares instants up to a period apart) and leaves caught-up
    # periods out, counted
    notes: list[str] = []
    rec, _ = record_from_bag(bag, notes=notes)
    by_seq, _ = record_from_bag(bag, overrides={'join': 'sequence'}) if not missing else (None, None)
    print('[realtime bag]', f'{rec.n_steps} steps ({len(missing)} caught-up periods);', '; '.join(notes))
    assert any(note.startswith('stamp join') for note in notes), notes
    assert rec.n_steps >= n + 1 - len(missing) - 0.05 * n
    assert np.ptp(rec.stroke_true_m[:, 0]) > 1e-3     # the platform moved
    leg_err = np.abs(rec.stroke_true_m - rec.stroke_desired_m).max()
    # the run had no stall: the loop's own error, against the lockstep run's over the
    # same 3 s (hexapod_testing.ERROR_VS_LOCKSTEP_MAX: why 5x)
    offline, _ = run_scenario(load_scenario('paper_sim_nominal'), 'pid', duration_s=DURATION_S)
    lockstep_err = np.abs(offline.stroke_true_m - offline.stroke_desired_m).max()
    msg = (f'[realtime bag] max leg error {1e3 * leg_err:.4f} mm (stamp join) vs lockstep '
           f'{1e3 * lockstep_err:.4f} mm (x{leg_err / lockstep_err:.2f})')
    if by_seq is not None:
        msg += f', {1e3 * np.abs(by_seq.stroke_true_m - by_seq.stroke_desired_m).max():.4f} mm (sequence join)'
    print(msg)
    assert leg_err <= ERROR_VS_LOCKSTEP_MAX * lockstep_err, 'realtime tracking is not the lockstep loop\'s'
