"""hexapod_ros.problems: a problem is active for hold_s after it was noted, then not."""
from __future__ import annotations

import math

import pytest

from hexapod_ros.problems import RecentProblem


def test_a_problem_is_active_for_its_hold_then_clears():
    p = RecentProblem(2.0)
    assert p.active(0.0) == ''
    p.note('command 3 refused', 10.0)
    assert p.active(10.0) == 'command 3 refused'
    assert p.active(11.999) == 'command 3 refused'
    assert p.active(12.0) == ''
    p.note('stale command', 13.0)                      # a new one restarts the hold
    assert p.active(14.5) == 'stale command'
    assert p.active(15.0) == ''


@pytest.mark.parametrize('hold', [0.0, -1.0, math.nan, math.inf])
def test_a_hold_that_is_not_positive_and_finite_is_refused(hold):
    with pytest.raises(ValueError, match='hold_s'):
        RecentProblem(hold)
