"""hexapod_ros.spin: the start-up objects leave the garbage collector's full passes."""
from __future__ import annotations

import gc


def test_freeze_startup_objects_takes_them_out_of_full_collections():
    from hexapod_ros.spin import freeze_startup_objects

    startup = [{'k': [i]} for i in range(20000)]      # what imports and a node build leave
    walked_before = len(gc.get_objects())
    try:
        frozen = freeze_startup_objects()
        assert frozen >= 40000                        # the dicts and their lists, at least
        assert gc.get_freeze_count() == frozen
        walked_after = len(gc.get_objects())          # what a full collection now walks
        assert walked_after < 0.05 * walked_before, (walked_before, walked_after)
        assert startup[-1] == {'k': [19999]}          # frozen, not freed
    finally:
        gc.unfreeze()
