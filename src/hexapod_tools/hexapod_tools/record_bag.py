"""Serialise a RunRecord into a bag of per-step messages, as the ROS graph publishes them (ROS-free).

The inverse of what ``report`` reads: step k of the record becomes one message with
``sequence = seq0 + k`` on each of the six per-step topics, and ``/hexapod/run_info``
carries the record's metadata.  Fields a RunRecord does not hold (velocities,
pressures, ...) are zero.  Used by the tests to check that ``report`` reproduces
``compute_metrics``, and handy to look at a simulated run in Foxglove/PlotJuggler.
"""
from __future__ import annotations

import json
import pathlib
from collections.abc import Iterable

import numpy as np
from rosbags.rosbag2 import StoragePlugin

from hexapod_tools.results import RunRecord

from .bag_writer import BagWriter, make_qos
from .report import RUN_INFO_TOPIC, STEP_TOPICS

__all__ = ['write_record_bag', 'step_messages']


def step_messages(record: RunRecord, typestore, k: int, seq: int) -> dict[str, object]:
    """The six per-step messages of step ``k`` (rosbags message objects) keyed by topic."""
    T = typestore.types
    t = float(record.t_s[k])
    sec = int(np.floor(t))
    stamp = T['builtin_interfaces/msg/Time'](sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)
    header = T['std_msgs/msg/Header'](stamp=stamp, frame_id='base')
    z6 = np.zeros(6)
    f = lambda a: np.array(a, dtype=np.float64)  # noqa: E731
    return {
        '/hexapod/setpoint': T['hexapod_msgs/msg/CartesianSetpoint'](
            header=header, sequence=seq, writer='/trajectory_node', pose=f(record.pose_desired[k]), velocity=z6,
            acceleration=z6, jerk=z6),
        '/hexapod/leg_reference': T['hexapod_msgs/msg/LegReference'](
            header=header, sequence=seq, writer='/kinematics_node', length_m=z6,
            stroke_m=f(record.stroke_desired_m[k]),
            velocity_m_s=z6, acceleration_m_s2=z6, jerk_m_s3=z6),
        '/hexapod/leg_state': T['hexapod_msgs/msg/LegState'](
            header=header, sequence=seq, writer='/plant_node', stroke_m=f(record.stroke_measured_m[k]),
            cap_pressure_pa=z6, rod_pressure_pa=z6, load_force_n=f(record.load_force_n[k]),
            supply_pressure_pa=0.0, command_offset_s=-1.0),
        '/hexapod/plant/truth': T['hexapod_msgs/msg/PlantTruth'](
            header=header, sequence=seq, pose=f(record.pose_true[k]), twist=z6,
            stroke_m=f(record.stroke_true_m[k]), stroke_velocity_m_s=z6, cap_pressure_pa=z6,
            rod_pressure_pa=z6, load_force_n=f(record.load_force_n[k]),
            disturbance_n=f(record.disturbance_n[k])),
        '/hexapod/valve_command': T['hexapod_msgs/msg/ValveCommand'](
            header=header, sequence=seq, writer='/controller_node', input=f(record.valve_input[k]),
            controller=record.controller),
        '/hexapod/controller/status': T['hexapod_msgs/msg/ControllerStatus'](
            header=header, sequence=seq, mode=record.controller, safe_state=False, message='',
            tracking_error_m=f(record.stroke_measured_m[k] - record.stroke_desired_m[k]),
            sliding_variable=f(record.sliding_variable[k]),
            parameter_estimates=f(record.theta_hat[k].reshape(24)),
            load_force_used_n=f(record.load_force_n[k]), period_s=record.control_period_s,
            compute_time_s=0.0, overruns=0),
    }


def write_record_bag(record: RunRecord, path: str | pathlib.Path, *, seq0: int = 0,
                     run_info: bool = True, skip: Iterable[tuple[str, int]] = (),
                     duplicate: Iterable[tuple[str, int]] = (), omit_topics: Iterable[str] = (),
                     safe_repeats: Iterable[tuple[int, int]] = (),
                     storage: StoragePlugin = StoragePlugin.MCAP,
                     reference: RunRecord | None = None, reference_seq0: int = 0,
                     run_info_extra: dict | None = None) -> dict[str, int]:
    """Write ``record`` as a bag at ``path``; returns per-topic counts.

    ``skip``/``duplicate``: (topic, k) pairs to drop / write twice (to test the report's
    gap and duplicate detection); ``safe_repeats``: (k, count) pairs, ``count`` watchdog
    safe outputs (ValveCommand from ``safe``, ControllerStatus ``safe_state``) repeating
    step k's sequence after it, as a realtime controller publishes them while no fresh
    sample arrives; ``omit_topics``: topics not written at all;
    ``storage``: MCAP (default) or SQLITE3.  Bag
    (receive) time of step k is ``t0 + t_s[k] - t_s[0]`` (a real-time run).
    ``reference``: the setpoint and leg_reference messages come from this record instead
    (its own ``t_s`` as their stamps, sequences from ``reference_seq0``), as a realtime
    trajectory node's, whose ticks are not the plant's steps; ``skip`` applies to them by
    their row in it.  ``run_info_extra``: more run_info keys (e.g. ``clock_mode``).
    """
    skip_set, dup_set, omit = set(skip), set(duplicate), set(omit_topics)
    repeats = dict(safe_repeats)
    n = record.n_steps
    t0_ns = 1_700_000_000 * 10**9
    with BagWriter(path, storage=storage) as bag:
        store = bag.typestore
        if run_info:
            bag.add_topic(RUN_INFO_TOPIC, 'std_msgs/msg/String',
                          offered_qos=[make_qos(transient_local=True, depth=1)])
            meta = {**record.metadata(), **(run_info_extra or {})}
            bag.write(RUN_INFO_TOPIC, t0_ns, store.serialize_cdr(
                store.types['std_msgs/msg/String'](data=json.dumps(meta)), 'std_msgs/msg/String'))
        for topic, msgtype in STEP_TOPICS.items():
            if topic not in omit:
                bag.add_topic(topic, msgtype)
        ref_topics = ('/hexapod/setpoint', '/hexapod/leg_reference') if reference is not None else ()
        if reference is not None:
            for k in range(reference.n_steps):
                t_ns = t0_ns + int(round((reference.t_s[k] - record.t_s[0]) * 1e9))
                for topic, msg in step_messages(reference, store, k, reference_seq0 + k).items():
                    if topic in ref_topics and topic not in omit and (topic, k) not in skip_set:
                        bag.write(topic, t_ns, store.serialize_cdr(msg, STEP_TOPICS[topic]))
        for k in range(n):
            t_ns = t0_ns + int(round((record.t_s[k] - record.t_s[0]) * 1e9))
            for topic, msg in step_messages(record, store, k, seq0 + k).items():
                if topic in omit or topic in ref_topics or (topic, k) in skip_set:
                    continue
                data = store.serialize_cdr(msg, STEP_TOPICS[topic])
                bag.write(topic, t_ns, data)
                if (topic, k) in dup_set:
                    bag.write(topic, t_ns, data)
            if repeats.get(k, 0):    # the same safe pair each time, later receive times
                msgs = step_messages(record, store, k, seq0 + k)
                cmd, st = msgs['/hexapod/valve_command'], msgs['/hexapod/controller/status']
                cmd.controller, cmd.input = 'safe', np.zeros(6)
                st.safe_state, st.message = True, 'watchdog: no fresh leg_state'
                safe = [(t, store.serialize_cdr(m, STEP_TOPICS[t]))
                        for t, m in (('/hexapod/valve_command', cmd), ('/hexapod/controller/status', st))]
                for j in range(repeats[k]):
                    for topic, data in safe:
                        bag.write(topic, t_ns + (j + 1) * 2_000_000, data)
        return bag.close()
