"""plant_node over real DDS: lockstep accounting, bad commands, realtime safe state."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from hexapod_testing import PERIOD_S, installed_executable, spin_for, spin_until, start_process, stop_process

pytestmark = [pytest.mark.dds, pytest.mark.system]


class _Rig:
    def __init__(self, ctx):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock

        from hexapod_msgs.msg import LegState, PlantTruth, ValveCommand
        from hexapod_ros import topics
        from hexapod_ros.qos import VOLATILE_STEP_QOS, STEP_QOS

        self.node = rclpy.create_node('plant_node_test', context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        from std_msgs.msg import String

        from hexapod_ros.qos import LATCHED_QOS

        self.states, self.clocks, self.truths, self.diags, self.infos = [], [], [], [], []
        self.node.create_subscription(String, topics.RUN_INFO, self.infos.append, LATCHED_QOS)
        # volatile, as the realtime writers are: LegState's match is waited for (matched)
        self.state_sub = self.node.create_subscription(LegState, topics.LEG_STATE, self.states.append,
                                                       VOLATILE_STEP_QOS)
        self.node.create_subscription(Clock, topics.CLOCK, self.clocks.append, STEP_QOS)
        self.node.create_subscription(PlantTruth, topics.PLANT_TRUTH, self.truths.append, VOLATILE_STEP_QOS)
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self.diags.append, 10)
        self.cmd_pub = self.node.create_publisher(ValveCommand, topics.VALVE_COMMAND, STEP_QOS)

    def spin_until(self, cond, timeout_s, what):
        spin_until(self.ex, cond, timeout_s, what, 0.01)

    def spin_for(self, seconds):
        spin_for(self.ex, seconds)

    def counters(self) -> dict:
        for arr in reversed(self.diags):
            for st in arr.status:
                if 'plant' in st.name:
                    return {kv.key: kv.value for kv in st.values}
        return {}

    def statuses(self) -> list[tuple[int, str]]:
        """(level, message) of every plant status received, in order."""
        return [(int.from_bytes(st.level, 'little') if isinstance(st.level, bytes) else int(st.level), st.message)
                for arr in self.diags for st in arr.status if 'plant' in st.name]

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


def _wire_command(seq, u):
    from rclpy.serialization import serialize_message

    return serialize_message(_command(seq, u))


def _command(seq, u, writer='/controller_node'):
    from hexapod_msgs.msg import ValveCommand

    m = ValveCommand()
    m.sequence, m.writer = seq, writer
    m.input = np.asarray(u, dtype=float)
    m.controller = 'test'
    return m


@pytest.fixture
def rig(rclpy_context):
    r = _Rig(rclpy_context)
    yield r
    r.close()


def test_lockstep_one_step_per_command_bad_ones_counted(rig, ros_env, tmp_path):
    import json

    from hexapod_kinematics import Geometry
    from hexapod_kinematics.scenario import DisturbanceSection, PlantSection
    from hexapod_plant.scenario import build_plant

    proc = start_process([str(installed_executable('hexapod_plant', 'plant_node')),
                          '--ros-args', '-p', 'clock_mode:=lockstep', '-p', 'disturbance:=paper',
                          '-p', 'lockstep.start_delay_s:=0.3',
                          # this rig's subscriptions are volatile: hold step 0 for their match
                          '-p', "lockstep.expected_subscribers:=['/hexapod/leg_state:1','/hexapod/plant/truth:1']"],
                         ros_env, tmp_path / 'plant_node.log')
    n_cmd = 60
    rng = np.random.default_rng(3)
    us = [rng.uniform(-2.0, 2.0, 6) for _ in range(n_cmd)]
    us[10] = np.array([math.nan, 0, 0, 0, 0, 0])      # refused: stepped with u = 0
    us[20] = np.array([0, 0, 50.0, 0, 0, 0])           # refused: out of range
    try:
        rig.spin_until(lambda: len(rig.states) == 1, 30, 'step 0')
        for k in range(n_cmd):
            if k == 30:
                rig.cmd_pub.publish(_command(k + 5, np.ones(6)))   # future: dropped
                rig.cmd_pub.publish(_command(k - 1, np.ones(6)))   # past: dropped
            if k == 40:   # in range, the awaited sequence, not the bound controller: dropped
                rig.cmd_pub.publish(_command(k, np.full(6, 9.0), writer='/rogue'))
                rig.cmd_pub.publish(_command(k, np.full(6, -9.0), writer=''))
            if k == 45:   # bytes that are no ValveCommand (a raw writer): dropped, counted
                rig.cmd_pub.publish(b'junk')
                rig.cmd_pub.publish(bytes(_wire_command(k, np.full(6, 9.0)))[:40])
            rig.cmd_pub.publish(_command(k, us[k]))
            rig.spin_until(lambda: len(rig.states) == k + 2, 10, f'step {k + 1}')
        time.sleep(0.3)
        for _ in range(20):
            rig.ex.spin_once(timeout_sec=0.01)
        assert [m.sequence for m in rig.states] == list(range(n_cmd + 1))
        assert [m.sequence for m in rig.truths] == list(range(n_cmd + 1))
        assert all(m.command_offset_s == -1.0 for m in rig.states), 'lockstep measures no offset'
        assert len(rig.clocks) == n_cmd + 1
        t = [c.clock.sec + 1e-9 * c.clock.nanosec for c in rig.clocks]
        np.testing.assert_allclose(t, 0.002 * np.arange(n_cmd + 1), atol=1e-9)
        # The same plant stepped offline with the inputs as the node must apply them.
        ref = build_plant(PlantSection('paper'), DisturbanceSection('paper'), 0, geometry=Geometry())
        applied = [np.zeros(6) if k in (10, 20) else us[k] for k in range(n_cmd)]
        for k, msg in enumerate(rig.states):
            if k:
                ref.step(applied[k - 1], 0.002)
            np.testing.assert_array_equal(msg.stroke_m, ref.measure().leg_length_m - Geometry().q0_m)
            np.testing.assert_array_equal(msg.cap_pressure_pa, ref.measure().cap_pressure_pa)
        # /diagnostics is periodic: the newest one received may predate the last steps
        rig.spin_until(lambda: rig.counters().get('steps') == str(n_cmd), 5, 'diagnostics after the last step')
        c = rig.counters()
        assert c['out_of_sequence'] == '2'
        assert c['rejected_nonfinite'] == '1' and c['rejected_out_of_range'] == '1'
        assert c['rejected_writer'] == '2' and c['commands'] == str(n_cmd + 2)
        assert c['rejected_undecodable'] == '2'
        assert c['steps'] == str(n_cmd)
        # /diagnostics said WARN with the problem while it was recent, and is OK again after
        # problems.HOLD_S without one (one refusal must not leave the plant WARN for good)
        warned = [m for lv, m in rig.statuses() if lv == 1]
        assert warned and all('refused' in m or 'sequence' in m or 'controller' in m for m in warned), \
            rig.statuses()
        rig.spin_until(lambda: rig.statuses()[-1] == (0, 'ok'), 5, 'OK again')
        # the rig's part of the run metadata: the paper disturbance starts at 60 s
        assert [json.loads(m.data) for m in rig.infos] == [{'plant_profile': 'paper', 'disturbance_onset_s': 60.0}]
        assert proc.poll() is None
    finally:
        stop_process(proc)
    log = (tmp_path / 'plant_node.log').read_text()
    assert 'non-finite' in log and 'outside' in log and 'dropped' in log
    assert "command 40 from '/rogue', not the bound controller '/controller_node'" in log


@pytest.mark.realtime
def test_realtime_stale_command_gives_safe_state(rig, ros_env, tmp_path):
    proc = start_process([str(installed_executable('hexapod_plant', 'plant_node')),
                          '--ros-args', '-p', 'clock_mode:=realtime'],
                         ros_env, tmp_path / 'plant_node.log')
    try:
        rig.spin_until(lambda: len(rig.states) > 50, 30, 'realtime states')
        rig.spin_until(lambda: rig.cmd_pub.get_subscription_count() > 0, 10, 'command subscription')
        # Another writer's command (a sequence no state had) is dropped and counted; one
        # answer to the plant's current state, then silence: after 3 periods it is stale,
        # u = 0. The current state from the newest received one's wall-clock stamp, a period
        # back: this listener may be behind the plant by more than the 3 periods the plant
        # accepts an answer for.
        rig.cmd_pub.publish(_command(2 ** 64 - 1, np.full(6, 10.0)))
        s = rig.states[-1]
        behind = int((time.time() - (s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec)) / PERIOD_S)
        rig.cmd_pub.publish(_command(s.sequence + max(0, behind - 1), np.full(6, 1.0)))
        rig.spin_until(lambda: int(rig.counters().get('stale_steps', '0')) > 10, 10, 'stale steps')
        rig.spin_until(lambda: int(rig.counters().get('out_of_sequence', '0')) >= 1, 5, 'the dropped command')
        assert proc.poll() is None
        seqs = np.array([m.sequence for m in rig.states])
        assert np.all(np.diff(seqs) >= 1), 'realtime sequence must increase'
        # a jump only where a late tick was caught up (simulated time keeps to the wall clock)
        rig.spin_until(lambda: 'caught_up_periods' in rig.counters(), 5, 'diagnostics')
        assert int(np.sum(np.diff(seqs) - 1)) <= int(rig.counters()['caught_up_periods'])
    finally:
        stop_process(proc)
    log = (tmp_path / 'plant_node.log').read_text()
    assert 'stale command' in log and f'command {2 ** 64 - 1} answers no recent state' in log


@pytest.mark.realtime
def test_realtime_commands_hold_from_their_arrival(rig, ros_env, tmp_path):
    """Realtime, hold on arrival: every LegState answered at once; the plant reports the
    arrival offsets within the period (diagnostics) and integrates without stale steps."""
    from hexapod_msgs.msg import LegState
    from hexapod_ros import topics
    from hexapod_ros.qos import VOLATILE_STEP_QOS

    proc = start_process([str(installed_executable('hexapod_plant', 'plant_node')),
                          '--ros-args', '-p', 'clock_mode:=realtime'],
                         ros_env, tmp_path / 'plant_node.log')
    answered = []

    def answer(msg):
        rig.cmd_pub.publish(_command(msg.sequence, np.full(6, 0.2)))
        answered.append(msg.sequence)

    try:
        rig.spin_until(lambda: rig.cmd_pub.get_subscription_count() > 0 and len(rig.states) > 5, 30,
                       'plant running')
        rig.node.create_subscription(LegState, topics.LEG_STATE, answer, VOLATILE_STEP_QOS)
        rig.spin_until(lambda: 'command_offset_p50_ms' in rig.counters(), 20, 'arrival offsets')
        c = rig.counters()
        assert 0.0 < float(c['command_offset_p50_ms']) < 2.0
        assert float(c['command_offset_max_ms']) <= 0.999 * 2.0 + 1e-9
        assert int(c['commands']) >= 500 and proc.poll() is None
        # each LegState after an answered one carries that command's arrival offset
        offsets = np.array([m.command_offset_s for m in rig.states[-200:]])
        measured = offsets[offsets >= 0.0]
        assert np.all((offsets == -1.0) | ((offsets >= 0.0) & (offsets < 0.002))), offsets
        # (an offset only where this Python harness's answer beat the period's end: its
        # round trip through DDS on a shared 2-core VM is not bounded, so not a majority)
        assert len(measured) >= 20, f'{len(measured)} of 200 LegStates carried an offset'
        assert abs(np.median(measured) * 1e3 - float(c['command_offset_p50_ms'])) < 0.5
    finally:
        stop_process(proc)


@pytest.mark.realtime
def test_realtime_start_gate_waits_for_the_graph(rig, ros_env, tmp_path):
    """realtime.required_subscribers: no LegState and no stepping until that many
    LegState subscriptions are matched (and a ValveCommand publisher exists), then the
    clock starts at step 0 after realtime.start_delay_s."""
    from hexapod_msgs.msg import LegState
    from hexapod_ros import topics
    from hexapod_ros.qos import REALTIME_INPUT_QOS

    log = tmp_path / 'plant_node.log'
    proc = start_process([str(installed_executable('hexapod_plant', 'plant_node')),
                          '--ros-args', '-p', 'clock_mode:=realtime',
                          '-p', "realtime.required_subscribers:=['/hexapod/leg_state:2']",
                          '-p', 'realtime.start_delay_s:=0.3'], ros_env, log)
    try:
        rig.spin_until(lambda: rig.cmd_pub.get_subscription_count() > 0, 30, 'plant up')
        rig.spin_for(1.5)
        assert not rig.states, 'published before the start gate opened'
        assert 'starting the clock' not in log.read_text()
        late = []
        rig.node.create_subscription(LegState, topics.LEG_STATE, late.append, REALTIME_INPUT_QOS)
        rig.spin_until(lambda: len(rig.states) > 10, 20, 'the clock started')
        assert rig.states[0].sequence == 0
        seqs = [m.sequence for m in rig.states]
        assert all(b > a for a, b in zip(seqs, seqs[1:])), 'steps in order (a late tick may skip some)'
        assert 'starting the clock' in log.read_text() and proc.poll() is None
    finally:
        stop_process(proc)


@pytest.mark.realtime
def test_realtime_start_gate_waits_for_every_announcement(rig, ros_env, tmp_path):
    """realtime.wait_for_ready: the clock does not start, with every subscriber there,
    until a latched announcement came on each listed topic (here the recorder's, then
    the controller's); the realtime LegState writer offers VOLATILE durability (no
    history for a late reader)."""
    from rclpy.qos import DurabilityPolicy
    from std_msgs.msg import String

    from hexapod_ros import topics
    from hexapod_ros.qos import LATCHED_QOS

    log = tmp_path / 'plant_node.log'
    proc = start_process([str(installed_executable('hexapod_plant', 'plant_node')),
                          '--ros-args', '-p', 'clock_mode:=realtime',
                          '-p', "realtime.required_subscribers:=['/hexapod/leg_state:1']",
                          '-p', "realtime.wait_for_ready:=['/hexapod/recorder/ready','/hexapod/controller/ready']",
                          '-p', 'realtime.start_delay_s:=0.1'], ros_env, log)
    try:
        rig.spin_until(lambda: rig.cmd_pub.get_subscription_count() > 0
                       and rig.state_sub.get_publisher_count() > 0, 30, 'plant up')
        rig.spin_for(1.5)
        assert not rig.states, 'the clock started before the announcements'
        waiting = [line for line in log.read_text().splitlines() if 'start gate waiting for:' in line]
        assert waiting and waiting[-1].endswith(
            'an announcement on /hexapod/recorder/ready, an announcement on /hexapod/controller/ready'), waiting
        offered = [i.qos_profile.durability for i in rig.node.get_publishers_info_by_topic(topics.LEG_STATE)]
        assert offered == [DurabilityPolicy.VOLATILE]
        ready_pub = rig.node.create_publisher(String, topics.RECORDER_READY, LATCHED_QOS)
        ready_pub.publish(String(data='/tmp/some_bag'))
        rig.spin_until(lambda: 'ready on /hexapod/recorder/ready (/tmp/some_bag)' in log.read_text(),
                       20, 'the recorder announcement taken')
        rig.spin_for(1.0)
        assert not rig.states, 'the clock started with the controller not announced'
        ctrl_pub = rig.node.create_publisher(String, topics.CONTROLLER_READY, LATCHED_QOS)
        ctrl_pub.publish(String(data='/controller_node'))
        rig.spin_until(lambda: len(rig.states) > 10, 20, 'the clock started')
        assert rig.states[0].sequence == 0
        text = log.read_text()
        assert 'ready on /hexapod/controller/ready (/controller_node)' in text and 'starting the clock' in text
        assert proc.poll() is None
    finally:
        stop_process(proc)


def test_bad_scenario_refused_with_reason(ros_env, tmp_path):
    import subprocess

    import yaml

    from hexapod_testing import REPO

    scenario = yaml.safe_load((REPO / 'config' / 'scenarios' / 'paper_sim.yaml').read_text())
    scenario['plant']['overrides'] = {'warp_drive': 1}
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump(scenario))
    out = subprocess.run([str(installed_executable('hexapod_plant', 'plant_node')),
                          '--ros-args', '-p', f'scenario_file:={bad}'],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 1
    assert f'{bad}: plant.overrides.warp_drive: unknown plant parameter' in out.stderr


def test_bad_ready_topic_refused(ros_env):
    import subprocess

    out = subprocess.run([str(installed_executable('hexapod_plant', 'plant_node')),
                          '--ros-args', '-p', 'clock_mode:=realtime',
                          '-p', "realtime.wait_for_ready:=['hexapod/recorder/ready']"],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 1
    assert "realtime.wait_for_ready: 'hexapod/recorder/ready' is not an absolute topic name" in out.stderr
