"""System test: foxglove_live serves the scene and the leg signals over the Foxglove
WebSocket protocol, to a real client (``websockets``; subprotocol ``foxglove.sdk.v1``, the
SDK's name for the protocol ``foxglove.websocket.v1``).

The test publishes 1.2 s of a moving platform (PlantTruth, setpoints, LegStates at 2 ms
steps) to the installed node; the client receives the channel advertisements, subscribes
to the scene and the leg states, and must get one scene per 1/30 s of the stamps, each
byte for byte the SceneUpdate of the truth and setpoint of its stamp, and the leg states
as published. A non-loopback bind address is refused.
"""
from __future__ import annotations

import asyncio
import json
import re
import struct
import threading
import time

import numpy as np
import pytest

from hexapod_testing import installed_executable, start_process, stop_process

pytestmark = [pytest.mark.dds, pytest.mark.system]

STEPS = 600                     # 1.2 s at 2 ms
STEP_NS = 2_000_000
PREVIEW = 10
T0_NS = 10_000_000_000          # the run's first stamp; the warm-up's are 0
WARM_UP_SEQ = 10**9


def _pose(k: int) -> np.ndarray:
    t = k * STEP_NS * 1e-9
    return np.array([0.05 * np.sin(2 * t), 0.04 * np.cos(3 * t) - 0.04, 1.6 + 0.03 * np.sin(t),
                     0.02 * np.sin(4 * t), -0.03 * np.sin(t), 0.05 * np.sin(2 * t)])


def _force(k: int) -> np.ndarray:
    return np.linspace(-12e3, 12e3, 6) * np.cos(k / 100.0)


def _publish(node, n_steps: int, warm: threading.Event, done: threading.Event) -> None:
    """Warm-up samples stamped 0 every 20 ms until the client saw them (so both ends of each
    DDS pair have matched: the test sees only its writer's side), then the run from T0_NS."""
    from hexapod_msgs.msg import CartesianSetpoint, LegState, PlantTruth
    from hexapod_ros.qos import VOLATILE_STEP_QOS
    from hexapod_ros.stamps import set_stamp

    truth_pub, sp_pub, ls_pub = [node.create_publisher(t, name, VOLATILE_STEP_QOS) for t, name in (
        (PlantTruth, '/hexapod/plant/truth'), (CartesianSetpoint, '/hexapod/setpoint'),
        (LegState, '/hexapod/leg_state'))]

    def setpoint(k, t_ns):
        sp = CartesianSetpoint(sequence=k, writer='/trajectory_node')
        set_stamp(sp.header.stamp, t_ns * 1e-9)
        sp.pose = (_pose(k) + 0.001).tolist()
        sp_pub.publish(sp)

    def sample(k, t_ns):
        tr = PlantTruth(sequence=k)
        set_stamp(tr.header.stamp, t_ns * 1e-9)
        tr.pose, tr.load_force_n = _pose(k).tolist(), _force(k).tolist()
        truth_pub.publish(tr)
        ls = LegState(sequence=k, writer='/plant_node')
        set_stamp(ls.header.stamp, t_ns * 1e-9)
        ls.stroke_m, ls.cap_pressure_pa, ls.rod_pressure_pa, ls.load_force_n = (v.tolist() for v in _leg_state(k))
        ls_pub.publish(ls)

    deadline = time.monotonic() + 30.0
    while not warm.wait(0.02):
        assert time.monotonic() < deadline, 'foxglove_live never passed a warm-up sample on'
        setpoint(WARM_UP_SEQ, 0)
        sample(WARM_UP_SEQ, 0)
    # setpoints PREVIEW steps ahead of the truth, as the trajectory node sends them
    for j in range(PREVIEW):
        setpoint(j, T0_NS + j * STEP_NS)
    for k in range(n_steps):
        setpoint(k + PREVIEW, T0_NS + (k + PREVIEW) * STEP_NS)
        sample(k, T0_NS + k * STEP_NS)
        time.sleep(0.002)
    done.set()


def _leg_state(k: int):
    return (0.25 + 0.001 * np.arange(6) + 1e-6 * k, 1e7 + np.arange(6) * k, 5e6 - np.arange(6) * k, _force(k))


def _server_port(proc, log, timeout_s: float = 60.0) -> int:
    """The port the live server (started with port:=0) says it bound, from its log."""
    deadline = time.monotonic() + timeout_s
    while True:
        assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
        m = re.search(r'foxglove server on ws://127\.0\.0\.1:(\d+)', log.read_text())
        if m:
            return int(m.group(1))
        time.sleep(0.1)


async def _client(port: int, on_subscribed, warm: threading.Event, done: threading.Event, timeout_s: float):
    import websockets

    channels, scenes, states = {}, [], []
    # The SDK (0.30) speaks the protocol under its new name only; foxglove.websocket.v1 is the
    # same protocol under the old one, which it refuses in the handshake (HTTP 400).
    async with websockets.connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1', 'foxglove.websocket.v1'],
                                  max_size=None) as ws:
        assert ws.subprotocol == 'foxglove.sdk.v1'
        subscribed = False
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=1.0)
            except asyncio.TimeoutError:
                if done.is_set():
                    break                           # the run is over and nothing more came
                continue
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get('op') == 'advertise':
                    channels.update({c['topic']: c for c in msg['channels']})
                if not subscribed and {'/hexapod/scene', '/hexapod/leg_state'} <= set(channels):
                    await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                        {'id': 1, 'channelId': channels['/hexapod/scene']['id']},
                        {'id': 2, 'channelId': channels['/hexapod/leg_state']['id']}]}))
                    subscribed = True
                    on_subscribed()
                continue
            assert frame[0] == 0x01, f'binary opcode {frame[0]}'
            sub, log_time = struct.unpack_from('<IQ', frame, 1)
            (scenes if sub == 1 else states).append((log_time, bytes(frame[13:])))
            if not warm.is_set() and any(t == 0 for t, _ in scenes) and any(t == 0 for t, _ in states):
                warm.set()
    return channels, scenes, states


def test_foxglove_live_serves_scene_and_leg_states(ros_env, rclpy_context, tmp_path):
    import rclpy

    from hexapod_kinematics import Geometry
    from hexapod_tools.live_view import leg_state_json, scene_update
    from hexapod_tools.scene import StampDecimator, build_scene

    exe = installed_executable('hexapod_tools', 'foxglove_live')
    log = tmp_path / 'foxglove_live.log'
    proc = start_process([str(exe), '--ros-args', '-p', 'port:=0'], ros_env, log)
    node = rclpy.create_node('foxglove_feeder', context=rclpy_context)
    warm, done = threading.Event(), threading.Event()
    try:
        port = _server_port(proc, log)
        feeder = threading.Thread(target=_publish, args=(node, STEPS, warm, done), daemon=True)
        channels, scenes, states = asyncio.run(_client(port, feeder.start, warm, done, 60.0))
        feeder.join(timeout=30.0)
    finally:
        node.destroy_node()
        stop_process(proc)

    assert warm.is_set() and done.is_set(), log.read_text()[-2000:]
    assert {'/hexapod/scene', '/hexapod/leg_state', '/hexapod/valve_command',
            '/hexapod/controller/status'} <= set(channels), channels
    assert channels['/hexapod/scene']['schemaName'] == 'foxglove.SceneUpdate'
    assert channels['/hexapod/scene']['encoding'] == 'protobuf'
    assert channels['/hexapod/leg_state']['encoding'] == 'json'

    # one scene at the first step at or past each multiple of 1/30 s of the stamps (after the
    # warm-up's, stamped 0)
    pick = StampDecimator(30.0)
    pick.take(0)
    expected = [k for k in range(STEPS) if pick.take(T0_NS + k * STEP_NS)]
    assert len(expected) == 36
    run_scenes = [(t, p) for t, p in scenes if t >= T0_NS]
    assert [t for t, _ in run_scenes] == [T0_NS + k * STEP_NS for k in expected], log.read_text()[-2000:]
    geom = Geometry()
    for (t_ns, payload), k in zip(run_scenes, expected):
        want = scene_update(build_scene(geom, _pose(k), _force(k)), build_scene(geom, _pose(k) + 0.001), t_ns)
        assert payload == want.encode(), f'scene at step {k} differs'

    # every leg state of the run, in order, as published
    run_states = [(t, json.loads(p)) for t, p in states if t >= T0_NS]
    assert [s['sequence'] for _, s in run_states] == list(range(STEPS))
    for t_ns, got in run_states:
        k = got['sequence']
        assert t_ns == T0_NS + k * STEP_NS
        assert got == leg_state_json(k, t_ns, *_leg_state(k))


def test_foxglove_live_refuses_a_non_loopback_address(ros_env, tmp_path):
    exe = installed_executable('hexapod_tools', 'foxglove_live')
    import subprocess

    run = subprocess.run([str(exe), '--ros-args', '-p', 'host:=0.0.0.0', '-p', 'port:=0'], env=ros_env,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 1, run.stdout + run.stderr
    assert "foxglove host '0.0.0.0' is not a loopback address" in run.stderr


def test_live_client_subscribes_to_every_channel_and_counts(ros_env, rclpy_context, tmp_path):
    """hexapod_tools.live_client (the benchmark's stand-in for a Foxglove app): connects,
    subscribes to every advertised channel and counts what arrives, at most what was sent."""
    import rclpy

    from hexapod_msgs.msg import LegState
    from hexapod_ros.qos import VOLATILE_STEP_QOS
    from hexapod_tools.live_client import watch

    exe = installed_executable('hexapod_tools', 'foxglove_live')
    log = tmp_path / 'foxglove_live.log'
    proc = start_process([str(exe), '--ros-args', '-p', 'port:=0'], ros_env, log)
    node = rclpy.create_node('live_client_feeder', context=rclpy_context)
    pub = node.create_publisher(LegState, '/hexapod/leg_state', VOLATILE_STEP_QOS)
    stop, sent = threading.Event(), [0]

    def feed():
        while not stop.wait(0.002):
            pub.publish(LegState(sequence=sent[0], writer='/plant_node'))
            sent[0] += 1

    feeder = threading.Thread(target=feed, daemon=True)
    try:
        port = _server_port(proc, log)
        feeder.start()
        got = asyncio.run(watch(port, 3.0, connect_timeout_s=10.0))
    finally:
        stop.set()
        feeder.join(timeout=5.0)
        node.destroy_node()
        stop_process(proc)
    assert got['connected'], got
    assert {'/hexapod/scene', '/hexapod/leg_state', '/hexapod/valve_command',
            '/hexapod/controller/status'} <= set(got['channels']), got
    n = got['messages'].get('/hexapod/leg_state', 0)
    assert 0 < n <= sent[0], (n, sent[0])
    assert got['bytes'] > 0 and got['seconds'] >= 2.999, got   # it received for the whole 3 s
    assert asyncio.run(watch(1, 0.1, connect_timeout_s=0.5))['connected'] is False   # nothing listens on port 1
