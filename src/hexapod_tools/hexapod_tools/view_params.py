"""The parameters every view node of the platform declares (``markers_node``,
``foxglove_live``): geometry, scene rate, colour scale, end-stop margin, read-only."""
from __future__ import annotations

from hexapod_kinematics.geometry import DEFAULT_PARAMS, Geometry
from hexapod_ros.params import declare, declare_group

from .scene import DEFAULT_END_STOP_MARGIN_M, DEFAULT_FORCE_MAX_N, SceneFeed


def declare_scene_feed(node) -> SceneFeed:
    """Declare ``geometry.*``, ``rate_hz``, ``force_max_n`` and ``stroke_margin_m`` on
    ``node``; the :class:`SceneFeed` they configure."""
    geom = Geometry.from_params(declare_group(node, 'geometry', DEFAULT_PARAMS, 'Joint geometry (read-only)',
                                              read_only=True))
    rate = declare(node, 'rate_hz', 30.0, 'Scenes per second of the truth stamps (Hz).', read_only=True,
                   min_value=0.1, max_value=500.0)
    f_max_n = declare(node, 'force_max_n', DEFAULT_FORCE_MAX_N,
                      'Leg force at the ends of the colour scale: -F blue, 0 white, +F red (N).', read_only=True,
                      min_value=1e-6)
    margin_m = declare(node, 'stroke_margin_m', DEFAULT_END_STOP_MARGIN_M,
                       'A leg this close to an end stop is flagged (m).', read_only=True,
                       min_value=0.0, max_value=0.5 * geom.stroke_m)
    return SceneFeed(geom, rate, f_max_n, margin_m)
