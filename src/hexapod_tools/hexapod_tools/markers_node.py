"""markers_node: the platform as ``visualization_msgs/MarkerArray`` on ``/hexapod/markers``.

Reads ``/hexapod/plant/truth`` (true pose, leg forces) and ``/hexapod/setpoint`` (the
reference pose, drawn as a ghost) through shallow queues
(:func:`hexapod_ros.qos.viewer_input_qos`: best effort in realtime, so no writer of the loop
keeps samples for it; reliable and transient-local in lockstep, so it has the run from
its start). About
``rate_hz`` times a second of the truth's stamps (:class:`hexapod_tools.scene.StampDecimator`:
simulated time in lockstep, so a bag has markers through the run however fast it ran)
it publishes the scene of the newest truth (:func:`hexapod_tools.scene.build_scene`),
stamped with that truth's stamp, in frame ``base``.

Markers (namespace, id: type):

* ``legs``, i: LINE_LIST, points ``[a_i, p + R b_i]`` (m), colour the leg force on the
  blue-white-red scale (``force_max_n``);
* ``joints``, 0: SPHERE_LIST, the six base joints then the six platform joints; a joint of
  a leg within ``stroke_margin_m`` of an end stop is amber;
* ``base``, 0 and ``platform``, 0: LINE_STRIP, the closed joint hexagons;
* ``ghost``, 0 (LINE_STRIP, platform hexagon) and 1 (LINE_LIST, legs): the reference
  pose of the truth's stamp (:class:`hexapod_tools.scene.ReferencePairing`: a scene waits
  for it, at most until the next scene), translucent; absent without any setpoint.

Parameters: ``geometry.*`` (read-only), ``force_max_n`` (10 kN), ``stroke_margin_m``
(0.01 m), ``rate_hz`` (30); lockstep (``use_sim_time``): ``lockstep.expected_subscribers``
holds the markers until the recorder is matched (:mod:`hexapod_ros.gate`).
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point
from rclpy.node import Node
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from hexapod_kinematics.warmup import warm_up
from hexapod_msgs.msg import CartesianSetpoint, PlantTruth
from hexapod_ros import topics
from hexapod_ros.gate import gate_from_parameters
from hexapod_ros.qos import step_qos, viewer_input_qos
from hexapod_ros.spin import run
from hexapod_ros.stamps import stamp_ns

from .scene import (BASE_RGBA, FRAME, GHOST_RGBA, JOINT_DIAMETER_M, JOINT_RGBA, LEG_WIDTH_M, OUTLINE_WIDTH_M,
                    PLATFORM_RGBA, WARNING_RGBA, Scene)
from .view_params import declare_scene_feed



def _points(xyz) -> list[Point]:
    return [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in np.asarray(xyz, dtype=float)]


def _color(rgba) -> ColorRGBA:
    r, g, b, a = (float(v) for v in rgba)
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _marker(header, ns: str, mid: int, kind: int, width_m: float, points, rgba) -> Marker:
    m = Marker(header=header, ns=ns, id=mid, type=kind, action=Marker.ADD)
    m.pose.orientation.w = 1.0                         # points are in the frame itself
    m.scale.x = m.scale.y = m.scale.z = width_m
    m.points = _points(points)
    m.color = _color(rgba)
    return m


def scene_markers(scene: Scene, ghost: Scene | None, header) -> MarkerArray:
    """The MarkerArray of ``scene`` (and ``ghost``, the reference pose), all with ``header``."""
    out = MarkerArray()
    for i, seg in enumerate(scene.leg_segments_m):
        out.markers.append(_marker(header, 'legs', i, Marker.LINE_LIST, LEG_WIDTH_M, seg, scene.leg_rgba[i]))
    joints = _marker(header, 'joints', 0, Marker.SPHERE_LIST, JOINT_DIAMETER_M,
                     np.vstack([scene.base_joints_m, scene.platform_joints_m]), JOINT_RGBA)
    warn = np.concatenate([scene.near_end_stop, scene.near_end_stop])
    joints.colors = [_color(WARNING_RGBA if w else JOINT_RGBA) for w in warn]
    out.markers.append(joints)
    ring = [0, 1, 2, 3, 4, 5, 0]
    out.markers.append(_marker(header, 'base', 0, Marker.LINE_STRIP, OUTLINE_WIDTH_M,
                               scene.base_joints_m[ring], BASE_RGBA))
    out.markers.append(_marker(header, 'platform', 0, Marker.LINE_STRIP, OUTLINE_WIDTH_M,
                               scene.platform_joints_m[ring], PLATFORM_RGBA))
    if ghost is not None:
        out.markers.append(_marker(header, 'ghost', 0, Marker.LINE_STRIP, OUTLINE_WIDTH_M,
                                   ghost.platform_joints_m[ring], GHOST_RGBA))
        out.markers.append(_marker(header, 'ghost', 1, Marker.LINE_LIST, OUTLINE_WIDTH_M,
                                   ghost.leg_segments_m.reshape(12, 3), GHOST_RGBA))
    return out


class MarkersNode(Node):
    def __init__(self):
        super().__init__('markers_node')
        self.feed = declare_scene_feed(self)
        lockstep = bool(self.get_parameter('use_sim_time').value)
        viewer_qos = viewer_input_qos(lockstep)
        self.gate = gate_from_parameters(self, lockstep)
        self.pub = self.gate.create_publisher(MarkerArray, topics.MARKERS, step_qos(lockstep))
        self.create_subscription(PlantTruth, topics.PLANT_TRUTH, self._on_truth, viewer_qos)
        self.create_subscription(CartesianSetpoint, topics.SETPOINT, self._on_setpoint, viewer_qos)
        self.published = 0

    def _on_setpoint(self, msg: CartesianSetpoint) -> None:
        self._publish(self.feed.on_reference(stamp_ns(msg.header.stamp), msg.pose))

    def _on_truth(self, msg: PlantTruth) -> None:
        self._publish(self.feed.on_truth(stamp_ns(msg.header.stamp), msg))

    def _publish(self, scenes) -> None:
        for truth, scene, ghost in scenes:
            header = truth.header
            header.frame_id = FRAME
            self.pub.publish(scene_markers(scene, ghost, header))
            self.published += 1


def main(args=None):
    return run(MarkersNode, args, warm_up=warm_up)


if __name__ == '__main__':
    raise SystemExit(main())
