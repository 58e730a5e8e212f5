"""The scene against the kinematics, the colour scale's fixed points, the pickers."""
from __future__ import annotations

import numpy as np
import pytest

from hexapod_kinematics import Geometry, inverse_kinematics, rotation_matrix
from hexapod_tools.scene import (PoseHistory, ReferencePairing, StampDecimator, build_scene, force_color)

GEOM = Geometry()
POSES = [np.array([0.0, 0.0, 1.6, 0.0, 0.0, 0.0]),
         np.array([0.08, -0.05, 1.72, 0.04, -0.06, 0.09]),
         np.array([-0.1, 0.07, 1.5, -0.05, 0.03, -0.08])]


@pytest.mark.parametrize('pose', POSES)
def test_legs_are_the_ik_legs(pose):
    scene = build_scene(GEOM, pose, np.zeros(6))
    seg = scene.leg_segments_m
    length = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
    np.testing.assert_allclose(length, inverse_kinematics(GEOM, pose), rtol=0, atol=1e-12)
    np.testing.assert_allclose(scene.leg_lengths_m, inverse_kinematics(GEOM, pose), rtol=0, atol=1e-12)
    # the ends are a_i and p + R b_i
    np.testing.assert_array_equal(seg[:, 0], GEOM.base_joints_m)
    upper = pose[:3] + GEOM.platform_joints_m @ rotation_matrix(pose[3:]).T
    np.testing.assert_allclose(seg[:, 1], upper, rtol=0, atol=1e-12)
    np.testing.assert_allclose(scene.stroke_m, inverse_kinematics(GEOM, pose) - GEOM.q0_m, rtol=0, atol=1e-12)


def test_orientation_quaternion_rotates_as_R():
    pose = POSES[1]
    x, y, z, w = build_scene(GEOM, pose).orientation_xyzw
    # R of the unit quaternion (x, y, z, w)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    np.testing.assert_allclose(R, rotation_matrix(pose[3:]), rtol=0, atol=1e-12)


def test_colour_scale_end_points_and_midpoints():
    rgba = force_color([-2e4, -1e4, -5e3, 0.0, 5e3, 1e4, 3e4, np.nan], 1e4)
    np.testing.assert_array_equal(rgba, [
        [0, 0, 1, 1], [0, 0, 1, 1], [0.5, 0.5, 1, 1], [1, 1, 1, 1],
        [1, 0.5, 0.5, 1], [1, 0, 0, 1], [1, 0, 0, 1], [0.5, 0.5, 0.5, 1]])
    with pytest.raises(ValueError, match='f_max_n'):
        force_color([0.0], 0.0)


def test_scene_colours_are_the_scale_of_its_forces():
    f = np.array([-1e4, -2500.0, 0.0, 1250.0, 7500.0, 2e4])
    scene = build_scene(GEOM, POSES[1], f, f_max_n=1e4)
    np.testing.assert_array_equal(scene.leg_rgba, force_color(f, 1e4))
    assert np.isnan(build_scene(GEOM, POSES[1]).force_n).all()


def test_end_stop_warning_within_the_margin():
    # neutral pose: every leg at mid-stroke (0.25 m), far from both stops
    assert not build_scene(GEOM, POSES[0]).near_end_stop.any()
    assert build_scene(GEOM, POSES[0], margin_m=0.2500001).near_end_stop.all()
    assert not build_scene(GEOM, POSES[0], margin_m=0.2499999).near_end_stop.any()
    # raise the platform until the legs are 5 mm below full stroke
    pose = POSES[0].copy()
    for _ in range(50):                       # Newton on z for the mean stroke
        s = inverse_kinematics(GEOM, pose) - GEOM.q0_m
        pose[2] += (GEOM.stroke_m - 0.005 - s.mean()) * 0.9
    scene = build_scene(GEOM, pose, margin_m=0.01)
    np.testing.assert_allclose(scene.stroke_m, GEOM.stroke_m - 0.005, atol=1e-9)
    assert scene.near_end_stop.all()
    assert not build_scene(GEOM, pose, margin_m=0.004).near_end_stop.any()


def test_decimator_takes_one_per_period_of_stamp_time():
    d = StampDecimator(30.0)
    stamps = np.arange(0, 1_000_000_000, 2_000_000)          # 1 s at 500 Hz
    taken = [int(t) for t in stamps if d.take(int(t))]
    assert len(taken) == 30
    # the first at or past each multiple of 1/30 s
    assert taken[:4] == [0, 34_000_000, 68_000_000, 100_000_000]
    # a dropped sample moves the pick to the next one; a clock going back restarts
    d2 = StampDecimator(30.0)
    assert [t for t in (0, 30_000_000, 36_000_000, 40_000_000) if d2.take(t)] == [0, 36_000_000]
    assert d2.take(2_000_000)


def test_pose_history_pairs_by_stamp():
    h = PoseHistory(depth=3)
    assert h.at(0) is None
    for k in range(5):
        h.add(k * 10, np.full(6, float(k)))
    assert h.at(30)[0] == 3.0
    assert h.at(35)[0] == 3.0
    assert h.at(100)[0] == 4.0
    assert h.at(5)[0] == 2.0                   # older than all kept: the oldest kept


def test_pairing_waits_for_the_reference_of_the_stamp():
    p = ReferencePairing()
    pose = lambda v: np.full(6, float(v))  # noqa: E731
    # a sample before any reference waits; the reference of its stamp releases it
    assert p.add_sample(0, 'a') == []
    out = p.add_reference(0, pose(0))
    assert [(i, r[0]) for i, r in out] == [('a', 0.0)]
    # references ahead: paired at once with the one of its stamp
    for t in (10, 20, 30):
        assert p.add_reference(t, pose(t)) == []
    assert [(i, r[0]) for i, r in p.add_sample(20, 'b')] == [('b', 20.0)]
    # no reference up to its stamp: released by the next sample, with the newest there is
    assert p.add_sample(40, 'c') == []
    assert [(i, r[0]) for i, r in p.add_sample(50, 'd')] == [('c', 30.0)]
    assert p.add_reference(45, pose(45)) == []          # 'd' waits for a stamp >= 50
    assert [(i, r[0]) for i, r in p.add_reference(50, pose(50))] == [('d', 50.0)]
    # nothing ever: released without a reference
    q = ReferencePairing()
    assert q.add_sample(0, 'x') == [] and q.add_sample(5, 'y') == [('x', None)]


def test_scene_feed_picks_pairs_and_builds_what_build_scene_builds():
    from types import SimpleNamespace

    from hexapod_kinematics import Geometry
    from hexapod_tools.scene import SceneFeed, build_scene

    geom = Geometry()
    X = geom.neutral_pose
    feed = SceneFeed(geom, rate_hz=10.0, f_max_n=5e3, margin_m=0.02)   # one scene per 100 ms of stamps
    truth = [SimpleNamespace(pose=X + [0.001 * k, 0, 0, 0, 0, 0], load_force_n=np.full(6, 100.0 * k))
             for k in range(3)]
    ref = X + [0, 0.01, 0, 0, 0, 0]
    assert feed.on_truth(0, truth[0]) == []                 # picked, waits for its reference
    out = feed.on_reference(0, ref)
    assert len(out) == 1 and out[0][0] is truth[0]
    want = build_scene(geom, truth[0].pose, truth[0].load_force_n, f_max_n=5e3, margin_m=0.02)
    np.testing.assert_array_equal(out[0][1].platform_joints_m, want.platform_joints_m)
    np.testing.assert_array_equal(out[0][1].leg_rgba, want.leg_rgba)
    np.testing.assert_array_equal(out[0][2].platform_joints_m, build_scene(geom, ref).platform_joints_m)
    assert feed.on_truth(50_000_000, truth[1]) == []        # 50 ms later: not picked
    feed.on_reference(200_000_000, ref)
    out = feed.on_truth(100_000_000, truth[2])              # the next period's, its reference ahead: at once
    assert [t for t, _, _ in out] == [truth[2]] and out[0][2] is not None
