"""The realtime plant's clock and command validation (no ROS), on hand-given times."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hexapod_plant.command_hold import validate_command
from hexapod_plant.realtime_clock import RealtimeClock, Tick

T = 0.002


def test_ticks_on_time_integrate_one_period():
    c = RealtimeClock(T, max_catch_up=10)
    for k in range(5):
        t = c.tick(10.0 + (k + 1) * T + 1e-4, k)     # each as late as the first
        assert (t.periods, t.caught_up, t.lost) == (1, 0, 0)
        assert t.late_s == pytest.approx(0.0, abs=1e-9)


def test_a_late_tick_catches_up_the_periods_due():
    c = RealtimeClock(T, max_catch_up=10)
    c.tick(1.0, 0)                                    # t = 0 at 1.0 - T
    t = c.tick(1.0 + 3.5 * T, 1)                      # periods closing at 1 + T, + 2T, + 3T
    assert (t.periods, t.caught_up, t.lost) == (3, 2, 0)
    assert t.late_s == pytest.approx(2.5 * T)
    t = c.tick(1.0 + 4 * T + 1e-4, 4)                 # back on time
    assert (t.periods, t.caught_up, t.lost) == (1, 0, 0)


def test_beyond_max_catch_up_the_periods_are_lost_and_time_falls_behind():
    c = RealtimeClock(T, max_catch_up=2)
    c.tick(1.0, 0)
    t = c.tick(1.0 + 6 * T, 1)                        # 6 periods due: 1 + 2 caught up, 3 lost
    assert (t.periods, t.caught_up, t.lost) == (3, 2, 3)
    assert t.late_s == pytest.approx(2 * T)
    t = c.tick(1.0 + 7 * T, 4)                        # the origin moved by the 3 lost periods
    assert (t.periods, t.caught_up, t.lost) == (1, 0, 0)


def test_no_catch_up_at_all():
    c = RealtimeClock(T, max_catch_up=0)
    c.tick(0.0, 0)
    assert c.tick(5 * T, 1) == Tick(1, 0, 4, pytest.approx(0.0, abs=1e-12))   # 4 of 5 due lost


@pytest.mark.parametrize('period, catch_up', [(0.0, 1), (-T, 1), (math.nan, 1), (T, -1)])
def test_clock_arguments_are_validated(period, catch_up):
    with pytest.raises(ValueError):
        RealtimeClock(period, catch_up)


def test_validate_command():
    u, kind, why = validate_command([10.0, -10.0, 0, 1, 2, 3], 10.0)
    assert kind == '' and why == '' and np.array_equal(u, [10.0, -10.0, 0, 1, 2, 3])
    for bad, k in (([math.nan] + [0.0] * 5, 'nonfinite'), ([math.inf] + [0.0] * 5, 'nonfinite'),
                   ([10.01] + [0.0] * 5, 'out_of_range')):
        u, kind, why = validate_command(bad, 10.0)
        assert kind == k and why and not np.any(u)
    assert 'outside +-10.0 V' in validate_command([0.0] * 5 + [-11.0], 10.0)[2]
