"""hexapod_ros.log.Throttle: one event per kind and interval."""
from hexapod_ros.log import Throttle


def test_throttle_lets_one_event_per_kind_and_interval_through():
    th = Throttle()
    # kind a at 0, 0.5, 1.0, 1.2, 2.0 s with a 1 s interval: 0, 1.0 and 2.0 pass
    assert [th.due('a', t, 1.0) for t in (0.0, 0.5, 1.0, 1.2, 2.0)] == [True, False, True, False, True]
    assert th.due('b', 1.2, 1.0), 'another kind is not hidden by a'
    assert all(th.due('c', 0.0, 0.0) for _ in range(3)), 'interval 0: every one'
