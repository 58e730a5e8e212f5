"""kinematics_node over real DDS: references, refusals with hold, FK pose estimates."""
from __future__ import annotations

import math
import os
import signal
import time

import numpy as np
import pytest

from hexapod_testing import REPO, installed_executable, spin_until, start_process, stop_process

pytestmark = [pytest.mark.dds, pytest.mark.system]


class _Harness:
    """Test-side node: publishes setpoints/leg states, collects references/poses."""

    def __init__(self, ctx):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from rclpy.executors import SingleThreadedExecutor

        from hexapod_msgs.msg import CartesianSetpoint, LegReference, LegState
        from hexapod_ros import topics
        from hexapod_ros.qos import VOLATILE_STEP_QOS, STEP_QOS

        self.node = rclpy.create_node('kinematics_node_test', context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.sp_pub = self.node.create_publisher(CartesianSetpoint, topics.SETPOINT, STEP_QOS)
        self.ls_pub = self.node.create_publisher(LegState, topics.LEG_STATE, STEP_QOS)
        self.refs, self.poses, self.diags = [], [], []
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self.diags.append, 10)
        # volatile (the node's realtime writers keep no history): waited for in kin_node
        self.subs = [
            self.node.create_subscription(LegReference, topics.LEG_REFERENCE, self.refs.append, VOLATILE_STEP_QOS),
            self.node.create_subscription(PoseStamped, topics.POSE_ESTIMATE, self.poses.append, VOLATILE_STEP_QOS)]

    def wait(self, cond, timeout_s=20.0, what=''):
        spin_until(self.ex, cond, timeout_s, what, 0.02)

    def counters(self) -> dict:
        """The node's newest /diagnostics values."""
        for arr in reversed(self.diags):
            for st in arr.status:
                if 'kinematics' in st.name:
                    return {kv.key: kv.value for kv in st.values}
        return {}

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


@pytest.fixture
def kin_node(rclpy_context, ros_env, tmp_path):
    proc = start_process([str(installed_executable('hexapod_kinematics', 'kinematics_node')),
                          '--ros-args', '--params-file', str(REPO / 'config' / 'geometry.yaml'),
                          '-p', 'stroke_margin_m:=0.01'],
                         ros_env, tmp_path / 'kinematics_node.log')
    h = _Harness(rclpy_context)
    try:
        h.wait(lambda: h.sp_pub.get_subscription_count() > 0 and h.ls_pub.get_subscription_count() > 0
               and all(s.get_publisher_count() > 0 for s in h.subs), what='kinematics_node')
        time.sleep(0.3)
        yield h, proc, tmp_path / 'kinematics_node.log'
    finally:
        h.close()
        stop_process(proc)


def _setpoint(k, X, Xd=None, Xdd=None, Xddd=None):
    from hexapod_msgs.msg import CartesianSetpoint

    m = CartesianSetpoint()
    m.sequence, m.writer = k, '/trajectory_node'
    m.pose = np.asarray(X, float)
    m.velocity = np.zeros(6) if Xd is None else np.asarray(Xd, float)
    m.acceleration = np.zeros(6) if Xdd is None else np.asarray(Xdd, float)
    m.jerk = np.zeros(6) if Xddd is None else np.asarray(Xddd, float)
    return m


def test_references_exact_refusals_held(kin_node):
    from hexapod_kinematics import Geometry, leg_derivatives

    h, proc, log = kin_node
    geom = Geometry()
    rng = np.random.default_rng(7)
    good = []
    # one at a time, as a 500 Hz source is answered (the realtime node keeps only the
    # newest setpoints when it falls behind: test_a_burst_is_answered_newest_first)
    def send(k, msg):
        h.sp_pub.publish(msg)
        h.wait(lambda: len(h.refs) == k + 1, what=f'reference {k}')

    for k in range(20):
        X = geom.neutral_pose + rng.uniform(-1, 1, 6) * [0.05, 0.05, 0.05, 0.03, 0.03, 0.03]
        good.append((X, rng.normal(size=6) * 0.03, rng.normal(size=6), rng.normal(size=6) * 10))   # within the leg rate limits
        send(k, _setpoint(k, *good[-1]))
    # Refused: NaN, Inf, a pose pushing the legs past the end stops, and a reachable pose
    # with a velocity no valve can follow (`ros2 topic pub` with velocity 1e6); each after
    # the quiet time, so the realtime node answers it with the held reference (one among
    # valid setpoints goes unanswered: RefusedAnswer, and test_faults' careless user).
    from hexapod_kinematics.reference import REFUSED_QUIET_S
    for k, sp in ((20, _setpoint(20, [math.nan, 0, 1.6, 0, 0, 0])),
                  (21, _setpoint(21, geom.neutral_pose, Xd=[0, math.inf, 0, 0, 0, 0])),
                  (22, _setpoint(22, geom.neutral_pose + [0, 0, 0.4, 0, 0, 0])),
                  (23, _setpoint(23, geom.neutral_pose, Xd=[1e6, 0, 0, 0, 0, 0]))):
        time.sleep(2 * REFUSED_QUIET_S)
        send(k, sp)
    rogue = _setpoint(24, geom.neutral_pose + [0.05, 0, 0, 0, 0, 0])   # reachable, not the trajectory's
    rogue.writer = ''
    h.sp_pub.publish(rogue)
    h.wait(lambda: len(h.refs) == 24, what='24 references')
    assert [r.sequence for r in h.refs] == list(range(24))
    for r, (X, Xd, Xdd, Xddd) in zip(h.refs[:20], good):
        q, qd, qdd, qddd = leg_derivatives(geom, X, Xd, Xdd, Xddd)
        np.testing.assert_allclose(r.length_m, q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r.stroke_m, q - geom.q0_m, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r.velocity_m_s, qd, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r.acceleration_m_s2, qdd, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r.jerk_m_s3, qddd, rtol=0, atol=1e-12)
    last_valid = h.refs[19]
    for r in h.refs[20:]:
        np.testing.assert_array_equal(r.stroke_m, last_valid.stroke_m)
        np.testing.assert_array_equal(r.velocity_m_s, np.zeros(6))
        np.testing.assert_array_equal(r.jerk_m_s3, np.zeros(6))
        assert np.all(np.isfinite(r.length_m))
    assert proc.poll() is None, 'node died on bad input'
    text = log.read_text()
    assert 'refused' in text and 'not finite' in text
    h.wait(lambda: h.counters().get('setpoints_refused') == '4', what='the refusals in /diagnostics')
    c = h.counters()
    assert (c['refused_nonfinite'], c['refused_unreachable'], c['refused_too_fast']) == ('2', '1', '1'), c
    h.wait(lambda: h.counters().get('refused_writer') == '1', what='the foreign setpoint counted')
    assert len(h.refs) == 24 and h.refs[-1].writer == '/kinematics_node', 'the foreign setpoint was not answered'
    assert h.counters()['setpoint_sequence_gaps'] == '0'


def test_a_burst_is_answered_newest_first(kin_node):
    """A burst of setpoints the realtime node cannot answer as they come (it is stopped while
    they are sent): its shallow queue drops the oldest, never the newest; every setpoint is
    answered or counted as a gap."""
    from hexapod_kinematics import Geometry

    h, proc, _ = kin_node
    n = 300
    os.kill(proc.pid, signal.SIGSTOP)
    try:
        for k in range(n):
            h.sp_pub.publish(_setpoint(k, Geometry().neutral_pose))
        time.sleep(0.2)
    finally:
        os.kill(proc.pid, signal.SIGCONT)
    h.wait(lambda: h.refs and h.refs[-1].sequence == n - 1, what='the last setpoint answered')
    seq = [r.sequence for r in h.refs]
    assert seq == sorted(set(seq)), 'answered out of order or twice'
    h.wait(lambda: int(h.counters().get('setpoints', 0)) == len(seq), what='the counts in /diagnostics')
    gaps = int(h.counters()['setpoint_sequence_gaps'])
    print(f'[kinematics] burst of {n}: {len(seq)} answered, {gaps} dropped by the queue')
    assert seq[0] + len(seq) + gaps == n   # a gap is counted from the first one answered
    # all n wait at once when the node resumes: a keep-last-10 queue answers about 10 of them
    # (more only as fast as the node takes them while DDS delivers the rest), a deep one all n
    assert len(seq) < n // 2, f'{len(seq)} of {n} answered: the realtime queue is deep'
    assert proc.poll() is None


def test_pose_estimate_and_fk_failure_reported(kin_node):
    from hexapod_kinematics import Geometry, inverse_kinematics, rotation_matrix
    from hexapod_msgs.msg import LegState

    h, proc, log = kin_node
    geom = Geometry()
    X = geom.neutral_pose + np.array([0.03, -0.02, 0.04, 0.02, -0.01, 0.03])
    ok = LegState(sequence=1)
    ok.stroke_m = inverse_kinematics(geom, X) - geom.q0_m
    bad = LegState(sequence=2)
    bad.stroke_m = np.array([math.nan, 0.25, 0.25, 0.25, 0.25, 0.25])
    impossible = LegState(sequence=3)
    impossible.stroke_m = np.array([-5.0, 0.25, 0.25, 0.25, 0.25, 9.0])
    for m in (ok, bad, impossible, ok):
        h.ls_pub.publish(m)
    h.wait(lambda: len(h.poses) >= 2, what='two pose estimates')
    time.sleep(0.3)
    h.ex.spin_once(timeout_sec=0.05)
    assert len(h.poses) == 2, 'a failed FK must not publish a pose'
    p = h.poses[0].pose
    np.testing.assert_allclose([p.position.x, p.position.y, p.position.z], X[:3], atol=1e-9)
    qx, qy, qz, qw = p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w
    R = np.array([[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                  [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
                  [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]])
    np.testing.assert_allclose(R, rotation_matrix(X[3:]), atol=1e-9)
    assert proc.poll() is None
    assert 'FK failed' in log.read_text()


def test_pose_estimate_only_while_it_has_a_reader(kin_node):
    """Realtime: the node takes leg states only while /hexapod/pose_estimate has a reader,
    and picks them up again within a few of its demand checks."""
    from geometry_msgs.msg import PoseStamped
    from hexapod_kinematics import Geometry, inverse_kinematics
    from hexapod_kinematics.kinematics_node import POSE_DEMAND_CHECK_S
    from hexapod_msgs.msg import LegState
    from hexapod_ros import topics
    from hexapod_ros.qos import VOLATILE_STEP_QOS

    h, proc, log = kin_node
    geom = Geometry()
    state = LegState(sequence=1)
    state.stroke_m = inverse_kinematics(geom, geom.neutral_pose) - geom.q0_m
    slack_s = 10 * POSE_DEMAND_CHECK_S + 2.0          # the check's period, and DDS unmatching
    h.node.destroy_subscription(h.subs.pop())         # the harness's pose reader
    h.wait(lambda: h.ls_pub.get_subscription_count() == 0, slack_s, 'the node to drop its leg states')
    h.ls_pub.publish(state)
    n_poses = len(h.poses)
    h.subs.append(h.node.create_subscription(PoseStamped, topics.POSE_ESTIMATE, h.poses.append,
                                             VOLATILE_STEP_QOS))
    h.wait(lambda: h.ls_pub.get_subscription_count() == 1, slack_s, 'the node to take leg states again')
    time.sleep(0.3)
    assert len(h.poses) == n_poses, 'a leg state sent while nobody read the pose was answered'
    h.ls_pub.publish(state)
    h.wait(lambda: len(h.poses) == n_poses + 1, what='the pose of a leg state sent after the reader came back')
    text = log.read_text()
    assert 'pose estimate paused' in text and text.count('has a reader: estimating the pose') == 2
    assert proc.poll() is None
