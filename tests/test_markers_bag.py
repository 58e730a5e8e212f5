"""System test: a lockstep graph's bag holds /hexapod/markers through the run, and each
scene is the recorded truth drawn as stated.

scripts/graph.sh runs the graph with its default markers_node and a recorder; the bag is
read with rosbags' AnyReader and CDR decoder (the markers were serialised by rclpy/rmw).
Every scene is stamped with a PlantTruth's stamp: its legs run from ``a_i`` to
``p + R b_i`` of that truth's pose (to 1e-9 m), its leg colours are that truth's leg
forces on the blue-white-red scale (F_max 10 kN, to float32), its ghost is the setpoint
of the same stamp; one scene per 1/30 s of simulated time from t = 0 to the end.
"""
from __future__ import annotations

import numpy as np
import pytest

from hexapod_testing import run_graph

pytestmark = [pytest.mark.dds, pytest.mark.system]

DURATION_S = 2.0
F_MAX_N = 1.0e4


def _stated_scale(f):
    """The scale as docs/DESIGN.md states it, written out: blue (-F) - white (0) - red (+F)."""
    s = np.clip(np.asarray(f, dtype=float) / F_MAX_N, -1.0, 1.0)
    return np.stack([np.where(s < 0, 1 + s, 1.0), 1 - np.abs(s), np.where(s > 0, 1 - s, 1.0)], axis=1)


def test_lockstep_bag_has_markers_of_the_true_pose(ros_env, tmp_path):
    from rosbags.highlevel import AnyReader

    from hexapod_kinematics import Geometry, inverse_kinematics, rotation_matrix
    from hexapod_ros.typestore import hexapod_typestore

    bag = tmp_path / 'bag'
    run, logs = run_graph(['--mode', 'lockstep', '--scenario', 'paper_sim_nominal', '--controller', 'pid',
                           '--duration', str(DURATION_S), '--bag', str(bag)], ros_env, tmp_path / 'logs')
    assert run.returncode == 0, run.stderr[-3000:] + logs

    truth, setpoint, markers = {}, {}, []
    with AnyReader([bag], default_typestore=hexapod_typestore()) as reader:
        conns = [c for c in reader.connections
                 if c.topic in ('/hexapod/plant/truth', '/hexapod/setpoint', '/hexapod/markers')]
        assert {c.msgtype for c in conns if c.topic == '/hexapod/markers'} == {'visualization_msgs/msg/MarkerArray'}
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == '/hexapod/markers':
                markers.append(msg)
                continue
            t_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            (truth if conn.topic == '/hexapod/plant/truth' else setpoint)[t_ns] = msg

    # one scene at the first 2 ms step at or past each multiple of 1/30 s, from 0 to the end
    period_ns, step_ns = round(1e9 / 30), 2_000_000
    expected = sorted({-(-k * period_ns // step_ns) * step_ns for k in range(61)})
    assert expected[-1] == 2_000_000_000 and len(expected) == 61
    stamps = [m.markers[0].header.stamp.sec * 1_000_000_000 + m.markers[0].header.stamp.nanosec for m in markers]
    assert stamps == expected, f'{len(stamps)} scenes, first {stamps[:3]}, last {stamps[-3:]}'

    geom = Geometry()
    moved = 0.0
    for m, t_ns in zip(markers, stamps):
        by = {(mk.ns, mk.id): mk for mk in m.markers}
        assert all(mk.header.frame_id == 'base' and mk.header.stamp == m.markers[0].header.stamp for mk in m.markers)
        X = np.asarray(truth[t_ns].pose)
        upper = X[:3] + geom.platform_joints_m @ rotation_matrix(X[3:]).T
        q = inverse_kinematics(geom, X)
        colours = _stated_scale(truth[t_ns].load_force_n)
        for i in range(6):
            leg = by[('legs', i)]
            assert leg.type == 5                                        # LINE_LIST
            ends = np.array([[p.x, p.y, p.z] for p in leg.points])
            np.testing.assert_allclose(ends[0], geom.base_joints_m[i], rtol=0, atol=1e-9)
            np.testing.assert_allclose(ends[1], upper[i], rtol=0, atol=1e-9)
            assert abs(np.linalg.norm(ends[1] - ends[0]) - q[i]) <= 1e-9
            rgba = np.array([leg.color.r, leg.color.g, leg.color.b, leg.color.a], dtype=np.float32)
            np.testing.assert_array_equal(rgba, np.append(colours[i], 1.0).astype(np.float32))
        Xd = np.asarray(setpoint[t_ns].pose)
        ghost = np.array([[p.x, p.y, p.z] for p in by[('ghost', 0)].points])
        np.testing.assert_allclose(ghost[:6], Xd[:3] + geom.platform_joints_m @ rotation_matrix(Xd[3:]).T,
                                   rtol=0, atol=1e-9)
        moved = max(moved, float(np.abs(X[:3] - np.asarray(geom.neutral_pose)[:3]).max()))
    assert moved > 1e-3                                # the scenes followed a moving platform
    forces = np.array([truth[t].load_force_n for t in stamps])
    assert np.ptp(forces) > 100.0                      # and the colours a changing load
