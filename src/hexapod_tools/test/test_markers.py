"""markers_node's conversion of a scene into a MarkerArray (message objects only, no DDS)."""
from __future__ import annotations

import numpy as np

from hexapod_kinematics import Geometry, inverse_kinematics
from hexapod_tools.scene import WARNING_RGBA, build_scene

GEOM = Geometry()


def test_marker_layout_colours_and_warning():
    from std_msgs.msg import Header
    from visualization_msgs.msg import Marker

    from hexapod_tools.markers_node import JOINT_RGBA, scene_markers

    pose = np.array([0.0, 0.0, 1.6, 0.0, 0.0, 0.0])
    for _ in range(50):                       # raise the platform until the legs are 5 mm below full stroke
        pose[2] += (GEOM.stroke_m - 0.005 - (inverse_kinematics(GEOM, pose) - GEOM.q0_m).mean()) * 0.9
    pose[3] = 0.01                             # tilted: some legs past the margin, some not
    f = np.array([-1e4, -5e3, 0.0, 2.5e3, 1e4, 4e4])
    scene = build_scene(GEOM, pose, f, margin_m=0.01)
    assert 0 < scene.near_end_stop.sum() < 6
    header = Header(frame_id='base')
    arr = scene_markers(scene, None, header)
    by = {(m.ns, m.id): m for m in arr.markers}
    assert sorted(by) == [('base', 0), ('joints', 0)] + [('legs', i) for i in range(6)] + [('platform', 0)]
    for i in range(6):
        leg = by[('legs', i)]
        assert leg.type == Marker.LINE_LIST and leg.action == Marker.ADD and leg.header.frame_id == 'base'
        np.testing.assert_array_equal([[p.x, p.y, p.z] for p in leg.points], scene.leg_segments_m[i])
        rgba = np.float32([leg.color.r, leg.color.g, leg.color.b, leg.color.a])
        np.testing.assert_array_equal(rgba, np.float32(scene.leg_rgba[i]))
    joints = by[('joints', 0)]
    assert joints.type == Marker.SPHERE_LIST and len(joints.points) == len(joints.colors) == 12
    warn = np.concatenate([scene.near_end_stop, scene.near_end_stop])
    for c, w in zip(joints.colors, warn):
        np.testing.assert_array_equal(np.float32([c.r, c.g, c.b, c.a]), np.float32(WARNING_RGBA if w else JOINT_RGBA))
    ghost = scene_markers(scene, build_scene(GEOM, pose), header)
    g = {(m.ns, m.id): m for m in ghost.markers}
    assert g[('ghost', 0)].color.a == np.float32(0.3) and len(g[('ghost', 1)].points) == 12
