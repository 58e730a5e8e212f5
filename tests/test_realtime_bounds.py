"""The realtime tests' bound helpers (hexapod_testing.settled, error_vs_lockstep): no ROS."""
from __future__ import annotations

import types

import numpy as np
import pytest

from hexapod_testing import PERIOD_S, SETTLE_S, error_vs_lockstep, settled


def test_steps_after_a_safe_state_or_a_missed_status_are_left_out_for_the_settling_time():
    n_settle = int(round(SETTLE_S / PERIOD_S))
    seq = np.arange(10_000)
    assert settled(seq, np.zeros(len(seq), bool)).all()
    safe = np.zeros(len(seq), bool)
    safe[1000:1004] = True
    m = settled(seq, safe)
    assert m[:1000].all() and not m[1000:1003 + n_settle].any() and m[1003 + n_settle:].all()
    gap = np.delete(seq, [5000])                      # a status the listener did not get
    m = settled(gap, np.zeros(len(gap), bool))
    assert m[:5000].all() and not m[5000:5000 + n_settle - 1].any() and m[5000 + n_settle - 1:].all()
    assert settled(gap, np.zeros(len(gap), bool), gaps_may_hide_safe=False).all()   # only a dropped status
    m = settled(gap, np.isin(gap, [7000]), gaps_may_hide_safe=False)                 # the safe one still counts
    assert not m[6999:6999 + n_settle].any() and m[:6999].all()


def test_the_error_is_compared_over_the_same_steps():
    t = np.arange(100) * PERIOD_S
    err = np.zeros((100, 6))
    err[20, 3], err[80, 1] = 1e-4, 5e-4              # the lockstep run's largest errors
    offline = types.SimpleNamespace(t_s=t, stroke_measured_m=err, stroke_desired_m=np.zeros((100, 6)))
    rt, lk, ratio = error_vs_lockstep([10, 20, 30], np.full((3, 6), 2e-4), offline)
    assert (rt, lk) == (2e-4, 1e-4) and ratio == pytest.approx(2.0)
    assert error_vs_lockstep([79, 80], np.full((2, 6), 2e-4), offline)[2] == pytest.approx(0.4)
    with pytest.raises(ValueError, match='ends before step 100'):
        error_vs_lockstep([100], np.zeros((1, 6)), offline)
