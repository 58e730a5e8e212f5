"""CommandHold: the realtime plant's record of when each command arrived (no ROS)."""
import numpy as np
import pytest

from hexapod_plant.command_hold import CommandHold

P = 0.002


def _u(v):
    return np.full(6, float(v))


def _sched(inp):
    return [(round(off, 9), float(u[0])) for off, u in inp.schedule]


def test_arrival_holds_from_the_offset_and_carries_over():
    h = CommandHold(P, 3, "arrival")
    h.period_started(10.0)
    assert _sched(h.inputs(10.0)) == [(0.0, 0.0)]        # nothing yet: u = 0, not stale
    h.period_started(10.002)
    assert h.command(_u(1), 10.0027) == pytest.approx(0.0007)
    inp = h.inputs(10.004)
    assert _sched(inp) == [(0.0, 0.0), (0.0007, 1.0)] and not inp.stale
    h.period_started(10.004)
    h.command(_u(2), 10.0043)
    h.command(_u(3), 10.0051)                          # two in one period (a late tick)
    assert _sched(h.inputs(10.006)) == [(0.0, 1.0), (0.0003, 2.0), (0.0011, 3.0)]
    h.period_started(10.006)                           # no command this period: the last holds
    assert _sched(h.inputs(10.008)) == [(0.0, 3.0)]


def test_same_instant_newer_wins_and_early_arrival_starts_the_period():
    h = CommandHold(P, 3, "arrival")
    h.period_started(1.0)
    h.command(_u(1), 0.9995)                           # before the sample (clock skew): offset 0
    h.command(_u(2), 0.9999)
    assert _sched(h.inputs(1.002)) == [(0.0, 2.0)]


def test_tick_hold_uses_the_newest_at_the_tick():
    h = CommandHold(P, 3, "tick")
    h.period_started(0.0)
    h.command(_u(1), 0.0005)
    h.command(_u(2), 0.0012)
    assert _sched(h.inputs(0.002)) == [(0.0, 2.0)]


@pytest.mark.parametrize("hold", ["arrival", "tick"])
def test_stale_after_timeout_then_fresh_again(hold):
    h = CommandHold(P, 3, hold)
    h.period_started(0.0)
    h.command(_u(5), 0.0004)
    for k in range(1, 4):                               # 3 periods: still fresh
        assert not h.inputs(k * P + 0.0003).stale
        h.period_started(k * P + 0.0004)
    inp = h.inputs(4 * P + 0.0005)
    assert inp.stale and _sched(inp) == [(0.0, 0.0)] and inp.age_s == pytest.approx(4 * P + 0.0001)
    h.period_started(4 * P + 0.0006)
    h.command(_u(1), 4 * P + 0.0010)
    inp = h.inputs(5 * P + 0.0006)
    assert not inp.stale
    # after a stale period the valves start the next period closed (u = 0), not at 5 V
    assert _sched(inp) == ([(0.0, 0.0), (0.0004, 1.0)] if hold == "arrival" else [(0.0, 1.0)])


def test_offsets_are_clamped_into_the_period():
    h = CommandHold(P, 3, "arrival")
    h.period_started(0.0)
    assert h.command(_u(1), 0.0035) == pytest.approx(0.999 * P)   # tick late: still this period


@pytest.mark.parametrize("kw, needle", [({"period_s": 0.0}, "period_s"), ({"timeout_periods": 0}, "timeout"),
                                        ({"hold": "later"}, "hold")])
def test_bad_parameters_refused(kw, needle):
    args = {"period_s": P, "timeout_periods": 3, "hold": "arrival", **kw}
    with pytest.raises(ValueError, match=needle):
        CommandHold(**args)
