"""hexapod_tools.run_logs on log lines as the nodes write them."""
from __future__ import annotations

import pytest

from hexapod_tools.run_logs import (LoopStalls, ReentryStart, loop_stalls, resumes, reentry_starts, stale_input_age_ms,
                                    stamped_lines, watchdog_trips)

PLANT = """[INFO] [100.000000000] [plant_node]: realtime: all participants present, starting the clock
[WARN] [101.500000000] [plant_node]: tick 3.6 ms late at step 750: 1 period(s) caught up
[WARN] [102.000000000] [plant_node]: tick 8.9 ms late at step 1000: 4 period(s) caught up
[INFO] [103.000000000] [plant_node]: duration reached at step 1500 (t = 3.000 s)
"""
CONTROLLER = """[WARN] [101.500100000] [controller_node]: watchdog: no fresh leg_state for 6.7 ms: valves to the safe state (trip 1)
[WARN] [101.500200000] [controller_node]: watchdog: no fresh leg_state for 6.7 ms
[WARN] [103.006000000] [controller_node]: watchdog: no fresh leg_state for 6.1 ms: valves to the safe state (trip 2)
"""


def _logs(tmp_path, plant, controller):
    (tmp_path / 'plant_node.log').write_text(plant)
    (tmp_path / 'controller_node.log').write_text(controller)
    return tmp_path


def test_stalls_before_the_plants_end_are_counted_and_the_trip_after_it_is_not(tmp_path):
    s = loop_stalls(_logs(tmp_path, PLANT, CONTROLLER))
    assert s == LoopStalls(trips=1, late_ticks=2, caught_up_periods=5, ended=True) and s.any


def test_a_run_without_stalls_and_one_without_an_end(tmp_path):
    quiet = PLANT.splitlines()[0] + '\n' + PLANT.splitlines()[-1] + '\n'
    assert not loop_stalls(_logs(tmp_path, quiet, CONTROLLER.splitlines()[-1] + '\n')).any
    s = loop_stalls(_logs(tmp_path, PLANT.splitlines()[0] + '\n', CONTROLLER))
    assert s == LoopStalls(trips=2, late_ticks=0, caught_up_periods=0, ended=False)


def test_a_missing_log_is_an_error(tmp_path):
    (tmp_path / 'plant_node.log').write_text(PLANT)
    with pytest.raises(FileNotFoundError):
        loop_stalls(tmp_path)


def test_trips_resumes_and_re_entry_paths_with_their_figures():
    log = CONTROLLER + (
        '[INFO] [103.100000000] [controller_node]: fresh data again: controller re-initialised, resuming\n'
        '[INFO] [103.100100000] [controller_node]: re-entry path 2 from leg state 1550: largest gap 61.8 mm, '
        'on the reference in 6.76 s\n'
        '[WARN] [104.000000000] [controller_node]: watchdog: no fresh leg_reference for 20.8 ms: valves to the '
        'safe state (trip 3)\n'
        'a line without a stamp: valves to the safe state (trip 9)\n')
    trips = watchdog_trips(log)
    assert [t for t, _ in trips] == [101.5001, 103.006, 104.0]
    assert [stale_input_age_ms(why) for _, why in trips] == [('leg_state', 6.7), ('leg_state', 6.1),
                                                           ('leg_reference', 20.8)]
    assert stale_input_age_ms('reference refused: velocity') is None
    assert resumes(log) == [103.1]
    assert reentry_starts(log) == [ReentryStart(103.1001, 1550, 0.0618, 6.76)]
    assert stamped_lines(log)[0] == (101.5001, 'watchdog: ' + trips[0][1] + ': valves to the safe state (trip 1)')
