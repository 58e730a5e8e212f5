"""trajectory_node over real DDS: lockstep preview on /clock, realtime sequence."""
from __future__ import annotations

import time

import numpy as np
import pytest

from hexapod_testing import installed_executable, spin_until, start_process, stop_process

pytestmark = [pytest.mark.dds, pytest.mark.system]


@pytest.fixture
def harness(rclpy_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from hexapod_msgs.msg import CartesianSetpoint
    from hexapod_ros import topics
    from hexapod_ros.qos import LATCHED_QOS, VOLATILE_STEP_QOS, STEP_QOS

    node = rclpy.create_node('trajectory_node_test', context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    got, info = [], []
    # volatile, as the realtime writer is; each test waits for the match (sub)
    node.sub = node.create_subscription(CartesianSetpoint, topics.SETPOINT, got.append, VOLATILE_STEP_QOS)
    node.create_subscription(String, topics.RUN_INFO, info.append, LATCHED_QOS)
    clock_pub = node.create_publisher(Clock, topics.CLOCK, STEP_QOS)
    yield node, ex, got, info, clock_pub
    ex.shutdown()
    node.destroy_node()


def _clock(k, dt=0.002):
    from rosgraph_msgs.msg import Clock

    m = Clock()
    t_ns = k * int(dt * 1e9)
    m.clock.sec, m.clock.nanosec = divmod(t_ns, 10**9)
    return m


def test_lockstep_publishes_ahead_of_clock_exactly(harness, ros_env, tmp_path):
    from hexapod_kinematics import make_trajectory

    node, ex, got, info, clock_pub = harness
    import yaml

    from hexapod_testing import REPO

    data = yaml.safe_load((REPO / 'config' / 'scenarios' / 'paper_sim.yaml').read_text())
    data.update(name='test_circle', trajectory={'type': 'circle', 'ramp_s': 1.0})
    scenario = tmp_path / 'scn.yaml'
    scenario.write_text(yaml.safe_dump(data))
    proc = start_process([str(installed_executable('hexapod_kinematics', 'trajectory_node')),
                          '--ros-args', '-p', 'clock_mode:=lockstep', '-p', 'use_sim_time:=true',
                          '-p', 'preview_steps:=5', '-p', f'scenario_file:={scenario}'],
                         ros_env, tmp_path / 'trajectory_node.log')
    try:
        spin_until(ex, lambda: clock_pub.get_subscription_count() > 0 and
                    node.sub.get_publisher_count() > 0, 20, 'trajectory_node')
        time.sleep(0.5)
        assert got == [], 'lockstep must not publish before the first /clock'
        for k in range(0, 40):
            clock_pub.publish(_clock(k))
            spin_until(ex, lambda: len(got) >= k + 6, 10, f'setpoints up to {k + 5}')
        time.sleep(0.2)
        ex.spin_once(timeout_sec=0.05)
        assert [m.sequence for m in got] == list(range(45))
        traj = make_trajectory({'type': 'circle', 'ramp_s': 1.0})
        for m in got:
            X, Xd, Xdd, Xddd = traj.evaluate(m.sequence * 0.002)
            np.testing.assert_array_equal(m.pose, X)
            np.testing.assert_array_equal(m.jerk, Xddd)
    finally:
        stop_process(proc)


@pytest.mark.realtime
def test_realtime_sequences_consecutive_and_duration_respected(harness, ros_env, tmp_path):
    node, ex, got, info, clock_pub = harness
    proc = start_process([str(installed_executable('hexapod_kinematics', 'trajectory_node')),
                          '--ros-args', '-p', 'duration_s:=0.5', '-p', 'trajectory.type:=paper_sim',
                          '-p', 'start_when_published:=none', '-p', 'start_on_leg_state:=false'],
                         ros_env, tmp_path / 'trajectory_node.log')
    try:
        # Duration 0.5 s at 2 ms: sequences 0..250, then silence. The node holds t = 0
        # until this subscriber has matched (wait_for_subscribers), so nothing is missed.
        spin_until(ex, lambda: got and got[-1].sequence == 250, 30, 'sequence 250')
        time.sleep(0.3)
        ex.spin_once(timeout_sec=0.05)
        assert [m.sequence for m in got] == list(range(251))
        assert proc.poll() is None
    finally:
        assert stop_process(proc) == 0


@pytest.mark.realtime
def test_realtime_reference_starts_with_the_plants_clock(harness, ros_env, tmp_path):
    """start_on_leg_state (default): t = 0 is held, nothing published, until a LegState
    arrives; then the trajectory starts from sequence 0."""
    from hexapod_msgs.msg import LegState
    from hexapod_ros import topics
    from hexapod_ros.qos import STEP_QOS

    node, ex, got, info, clock_pub = harness
    ls_pub = node.create_publisher(LegState, topics.LEG_STATE, STEP_QOS)
    proc = start_process([str(installed_executable('hexapod_kinematics', 'trajectory_node')),
                          '--ros-args', '-p', 'trajectory.type:=paper_sim', '-p', 'start_when_published:=none'],
                         ros_env, tmp_path / 'trajectory_node.log')
    try:
        spin_until(ex, lambda: ls_pub.get_subscription_count() > 0 and
                   node.sub.get_publisher_count() > 0, 20, 'trajectory_node')
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.01)
        assert got == [], 'the reference must not start before the plant does'
        ls_pub.publish(LegState(sequence=0))
        spin_until(ex, lambda: len(got) > 20, 20, 'setpoints after the first LegState')
        assert got[0].sequence == 0 and proc.poll() is None
    finally:
        assert stop_process(proc) == 0


@pytest.mark.realtime
def test_realtime_leg_state_reader_opens_only_once_its_setpoint_readers_matched(harness, ros_env, tmp_path):
    """The plant's start gate counts the trajectory's LegState reader: that reader opens only
    once the rest of the start condition held (here a second setpoint reader), so the
    plant's clock cannot start before the reference can; the start's log line says when."""
    from hexapod_msgs.msg import CartesianSetpoint, LegState
    from hexapod_ros import topics
    from hexapod_ros.qos import STEP_QOS, VOLATILE_STEP_QOS

    node, ex, got, info, clock_pub = harness
    ls_pub = node.create_publisher(LegState, topics.LEG_STATE, STEP_QOS)
    log = tmp_path / 'trajectory_node.log'
    proc = start_process([str(installed_executable('hexapod_kinematics', 'trajectory_node')),
                          '--ros-args', '-p', 'trajectory.type:=paper_sim', '-p', 'start_when_published:=none',
                          '-p', 'wait_for_subscribers:=2'], ros_env, log)
    try:
        spin_until(ex, lambda: node.sub.get_publisher_count() > 0, 20, 'trajectory_node')
        t_end = time.monotonic() + 1.5
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.01)
        assert ls_pub.get_subscription_count() == 0, 'LegState reader open with one of two setpoint readers'
        second = node.create_subscription(CartesianSetpoint, topics.SETPOINT, lambda m: None, VOLATILE_STEP_QOS)
        spin_until(ex, lambda: ls_pub.get_subscription_count() > 0, 20, "the trajectory's LegState reader")
        assert got == []
        ls_pub.publish(LegState(sequence=0))
        spin_until(ex, lambda: len(got) > 20, 20, 'setpoints after the first LegState')
        assert got[0].sequence == 0
        node.destroy_subscription(second)
    finally:
        assert stop_process(proc) == 0
    text = log.read_text()
    assert 'realtime start: waiting for 2 setpoint reader(s)' in text
    line = next(x for x in text.splitlines() if 't = 0 ' in x)
    assert '2 setpoint reader(s) at' in line and "the plant's first LegState at" in line, line
    print(line)


def test_bad_trajectory_spec_refused_with_reason(ros_env, tmp_path):
    import subprocess

    out = subprocess.run([str(installed_executable('hexapod_kinematics', 'trajectory_node')),
                          '--ros-args', '-p', 'trajectory.spec_yaml:={type: spiral}'],
                         env=ros_env, capture_output=True, text=True, timeout=30)
    assert out.returncode == 1
    assert 'spiral' in out.stderr or 'spiral' in out.stdout
