"""plant_node: the simulated rig (the paper's target-side DAQ and hydraulics).

Wiring only; the physics is :class:`hexapod_plant.HexapodPlant`, built from the
scenario by :func:`hexapod_plant.scenario.plant_from_scenario` exactly as the offline
simulator builds it.

Subscribes ``/hexapod/valve_command`` (ValveCommand). Publishes ``/hexapod/leg_state``
(LegState: what the DAQ measures) and ``/hexapod/plant/truth`` (PlantTruth: ground
truth), both with ``sequence`` = plant step k, t_k = k * control_period_s, and
``/diagnostics``.

Clock modes (read-only ``clock_mode``):

* ``realtime``: a wall-clock timer steps the plant every period. With
  ``realtime.command_hold = arrival`` (default) a command holds from the moment it
  arrived, as a DAQ's analog output does: arriving delta after LegState k was
  published, it takes effect at t_k + delta, the one before it holding until then
  (:class:`hexapod_plant.command_hold.CommandHold`, :meth:`HexapodPlant.step_schedule`).
  With ``tick`` the period runs on the newest command at the timer tick (a DAQ that
  updates its outputs only at the sample instant: up to one period more delay). A
  period with no command newer than ``command_timeout_periods`` periods runs with
  u = 0 (stale). ``/diagnostics`` gives the arrival offsets (``command_offset_*_ms``),
  and each LegState carries the last one (``command_offset_s``: the arrival of the
  command answering the previous sample, after that sample's stamp; -1 if none), which
  the controller's delay compensation uses.
  Simulated time keeps to the wall clock: after a late tick the periods due are
  integrated at once (up to ``realtime.max_catch_up_periods``, the newest command held)
  and only the last state is published, so ``sequence`` then jumps (counted in
  ``caught_up_periods``; beyond the limit ``lost_periods``). Start gate
  (``realtime.required_subscribers``, empty by default; scripts/graph.sh sets it): the
  clock starts once those subscribers exist (matched ones for the plant's own writers),
  a ValveCommand publisher is matched to its reader, and an announcement came on each
  topic of ``realtime.wait_for_ready`` (the controller's and the kinematics node's once
  both ends of their pairs are matched, the recorder's once it matched every writer it
  records: :mod:`hexapod_ros.gate`), plus ``realtime.start_delay_s``. Measured here
  without it: the plant's LegState publish blocked ~330 ms inside DDS while the
  controller's subscription was being matched (lost periods, a 10-15 mm error when it
  fell in a measurement).
* ``lockstep``: the plant is the clock. It publishes ``/clock`` = t_k with the state
  of step k, then waits for the ValveCommand with sequence k, integrates exactly one
  period with it and publishes step k + 1. Start: once the topics in
  ``lockstep.required_subscribers`` (``topic:count``) have that many subscribers and a
  ValveCommand publisher is matched to its reader, plus ``lockstep.start_delay_s`` for
  the matching to settle, it publishes step 0.

Bad commands are never integrated: a NaN/Inf or out-of-range (|u| > u_max) input, or
a stale one (realtime), makes that period run with the valves in their safe state
(u = 0); an out-of-sequence command (lockstep) is dropped without stepping. Each is
logged (throttled) with its reason and counted in ``/diagnostics``.
"""
from __future__ import annotations

import json
import math
import time

import numpy as np
from rclpy.clock import Clock as RclpyClock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from hexapod_kinematics import DEFAULT_PARAMS, Geometry
from hexapod_kinematics.scenario import DisturbanceSection, PlantSection, load_scenario
from hexapod_msgs.msg import LegState, PlantTruth, ValveCommand
from hexapod_ros import diagnostics, topics
from hexapod_ros.gate import gate_from_parameters, parse_counts
from hexapod_ros.params import declare, declare_group
from hexapod_ros.qos import LATCHED_QOS, STEP_QOS, step_input_qos, step_qos
from hexapod_ros.spin import run
from hexapod_ros.stamps import set_stamp

from .command_hold import HOLDS, CommandHold, validate_command
from .realtime_clock import RealtimeClock
from .scenario import build_plant, disturbance_onset_s, plant_from_scenario
from .warmup import warm_up

CLOCK_MODES = ('realtime', 'lockstep')


class PlantNode(Node):
    def __init__(self):
        super().__init__('plant_node')
        self.period_s = declare(self, 'control_period_s', 0.002, 'Control period (s).',
                                read_only=True, min_value=1e-4, max_value=0.1)
        self.mode = declare(self, 'clock_mode', 'realtime', 'How time advances.',
                            read_only=True, choices=CLOCK_MODES)
        scenario_file = declare(self, 'scenario_file', '',
                                'Scenario YAML (plant:, disturbance:, seed:); overrides profile/disturbance/seed.',
                                read_only=True)
        profile = declare(self, 'profile', 'paper', 'Plant profile of config/plant.yaml.',
                          read_only=True, choices=('paper', 'realistic'))
        disturbance = declare(self, 'disturbance', 'none',
                              'Disturbance name of config/plant.yaml (none, paper, payload_step, random).',
                              read_only=True)
        seed = declare(self, 'seed', 0, 'Sensor-noise seed.', read_only=True, min_value=0)
        self.duration_s = declare(self, 'duration_s', 0.0, 'Stop stepping after this time; 0 = never (s).',
                                  read_only=True, min_value=0.0)
        self.exit_at_end = declare(self, 'exit_at_end', True,
                                   'With duration_s > 0: shut the node down after the last step.',
                                   read_only=True)
        self.timeout_periods = declare(self, 'command_timeout_periods', 3,
                                       'Realtime: a command older than this many periods is stale.',
                                       read_only=True, min_value=1, max_value=1000)
        self.command_hold = declare(self, 'realtime.command_hold', 'arrival',
                                    'Realtime: a command holds from its arrival (arrival) or from the '
                                    'next timer tick (tick).', read_only=True, choices=HOLDS)
        max_catch_up = declare(self, 'realtime.max_catch_up_periods', 10,
                               'Realtime: after a late tick integrate up to this many due periods '
                               'at once (0: one period per tick, simulated time falls behind).',
                               read_only=True, min_value=0, max_value=1000)
        self.publish_truth = declare(self, 'publish_truth', True, 'Publish /hexapod/plant/truth.',
                                     read_only=True)
        self.requirements = list(parse_counts(declare(
            self, 'lockstep.required_subscribers', ['/hexapod/leg_state:1'],
            'Lockstep start gate: "topic:count" subscribers that must exist.', read_only=True)).items())
        self.start_delay_s = declare(self, 'lockstep.start_delay_s', 0.5,
                                     'Lockstep: wait this long after the gate opens (s).',
                                     read_only=True, min_value=0.0, max_value=60.0)
        rt_required = parse_counts(declare(
            self, 'realtime.required_subscribers', [''],
            'Realtime start gate: the clock starts once these "topic:count" subscribers and a '
            'ValveCommand publisher exist, plus realtime.start_delay_s (empty: at once).',
            read_only=True))
        rt_delay_s = declare(self, 'realtime.start_delay_s', 0.5,
                             'Realtime: wait this long after the start gate opens (s).',
                             read_only=True, min_value=0.0, max_value=60.0)
        wait_for_ready = [t.strip() for t in declare(
            self, 'realtime.wait_for_ready', [''],
            'Realtime start gate: also wait for an announcement (latched) on each of these '
            'topics: the controller\'s and the kinematics node\'s once DDS matched their '
            'writers to the readers they expect, the recorder\'s once it matched every writer '
            'it records (the realtime writers keep no history for a late reader).',
            read_only=True) if t.strip()]
        for t in wait_for_ready:
            if not t.startswith('/'):
                raise ValueError(f'realtime.wait_for_ready: {t!r} is not an absolute topic name')
        self._not_ready: list[str] = []
        if self.mode == 'realtime':
            self.requirements, self.start_delay_s = list(rt_required.items()), rt_delay_s
            self._not_ready = list(dict.fromkeys(wait_for_ready))
            for t in self._not_ready:
                self.create_subscription(String, t, lambda msg, t=t: self._on_ready(t, msg),
                                         LATCHED_QOS)
        geom = Geometry.from_params(declare_group(self, 'geometry', DEFAULT_PARAMS,
                                                  'Joint geometry (read-only)', read_only=True))
        if scenario_file:
            scenario = load_scenario(scenario_file)
            self.plant = plant_from_scenario(scenario, geometry=geom)
            section = scenario.disturbance
        else:
            section = DisturbanceSection(disturbance)
            self.plant = build_plant(PlantSection(profile), section, seed, geometry=geom, where='parameters')
        # The rig's part of the run metadata (the controller publishes its own part).
        self.create_publisher(String, topics.RUN_INFO, LATCHED_QOS).publish(String(data=json.dumps(
            {'plant_profile': self.plant.params.name, 'disturbance_onset_s': disturbance_onset_s(section)})))
        self.u_max = float(self.plant.params.u_max)
        self.q0 = float(geom.q0_m)
        self.last_k = (math.inf if self.duration_s <= 0.0
                       else int(math.floor(self.duration_s / self.period_s + 1e-9)))
        # lockstep with a duration: a progress line every 1 % of the steps (hexapod_bringup shows it)
        self._progress_steps = max(1, self.last_k // 100) if self.mode == 'lockstep' and self.duration_s > 0 else 0
        self.k = 0
        self.steady = RclpyClock(clock_type=ClockType.STEADY_TIME)

        self.diag = diagnostics.DiagnosticsReporter(self, 'plant')
        for key in ('steps', 'commands', 'rejected_nonfinite', 'rejected_out_of_range',
                    'stale_steps', 'out_of_sequence', 'step_overruns', 'caught_up_periods', 'lost_periods'):
            self.diag.set(key, 0)
        lockstep = self.mode == 'lockstep'
        self.gate = gate_from_parameters(self, lockstep)
        self.state_pub = self.gate.create_publisher(LegState, topics.LEG_STATE, step_qos(lockstep))
        self.truth_pub = (self.gate.create_publisher(PlantTruth, topics.PLANT_TRUTH, step_qos(lockstep))
                          if self.publish_truth else None)
        # realtime: never apply a replayed history of old commands (VOLATILE)
        self.cmd_sub = self.create_subscription(ValveCommand, topics.VALVE_COMMAND, self._on_command,
                                                step_input_qos(lockstep))
        self._refusal_loggers = {}
        self.hold = CommandHold(self.period_s, self.timeout_periods, self.command_hold)
        self.realtime_clock = RealtimeClock(self.period_s, max_catch_up)
        self._offsets_s: list[float] = []
        self._publish_ns: dict[int, int] = {}
        self._latency_s: list[float] = []
        self._gate_open_ns = None
        self._command_offset_s = -1.0     # the next LegState's command_offset_s
        if self.mode == 'lockstep':
            self.clock_pub = self.gate.create_publisher(Clock, topics.CLOCK, STEP_QOS)
        if self.mode == 'lockstep' or self.requirements or self._not_ready:   # a start gate
            self._gate = self.create_timer(0.02, self._check_gate, clock=self.steady)
        else:
            self._start_realtime()
        self.get_logger().info(
            f'{self.plant.params.name} plant, disturbance {self.plant.disturbance.kind}, '
            f'{self.mode} at {1.0 / self.period_s:.0f} Hz')

    # --- validation --------------------------------------------------------------
    def _valid_input(self, msg: ValveCommand):
        """(u, kind, reason) of :func:`.command_hold.validate_command`, a refusal counted."""
        u, kind, reason = validate_command(msg.input, self.u_max)
        if kind:
            self.diag.increment(f'rejected_{kind}')
        return u, kind, reason

    def _refuse(self, kind: str, what: str) -> None:
        """Log a refusal, throttled per kind so one kind cannot hide another."""
        self.diag.status(diagnostics.WARN, what)
        logger = self._refusal_loggers.get(kind)
        if logger is None:
            logger = self._refusal_loggers[kind] = self.get_logger().get_child(kind)
        logger.error(f'{what}: valves held at u = 0 for this period', throttle_duration_sec=1.0)

    # --- publishing --------------------------------------------------------------
    def _publish_step(self) -> None:
        k = self.k
        t = k * self.period_s
        if self.mode == 'lockstep':
            c = Clock()
            set_stamp(c.clock, t)
            self.clock_pub.publish(c)
        m = self.plant.measure()
        msg = LegState()
        if self.mode == 'lockstep':
            set_stamp(msg.header.stamp, t)
        msg.header.frame_id = 'base'
        msg.sequence = k
        msg.stroke_m = m.leg_length_m - self.q0
        msg.cap_pressure_pa = m.cap_pressure_pa
        msg.rod_pressure_pa = m.rod_pressure_pa
        msg.load_force_n = m.load_force_n
        msg.supply_pressure_pa = float(m.supply_pressure_pa)
        msg.command_offset_s, self._command_offset_s = self._command_offset_s, -1.0
        if self.mode != 'lockstep':
            # the wall-clock stamp and the period origin of the command hold: one instant,
            # just before the publication (a consumer measures its delay from the stamp)
            msg.header.stamp = self.get_clock().now().to_msg()
        self._publish_ns[k] = now_ns = self.steady.now().nanoseconds
        self.hold.period_started(1e-9 * now_ns)
        if len(self._publish_ns) > 1000:
            self._publish_ns.pop(next(iter(self._publish_ns)))
        self.state_pub.publish(msg)
        if self.truth_pub is not None:
            s = self.plant.truth()
            tr = PlantTruth()
            tr.header.stamp = msg.header.stamp
            tr.header.frame_id = 'base'
            tr.sequence = k
            tr.pose, tr.twist = s.pose, s.twist
            tr.stroke_m, tr.stroke_velocity_m_s = s.stroke_m, s.stroke_velocity_m_s
            tr.cap_pressure_pa, tr.rod_pressure_pa = s.cap_pressure_pa, s.rod_pressure_pa
            tr.load_force_n, tr.disturbance_n = s.load_force_n, s.disturbance_n
            self.truth_pub.publish(tr)

    def _advance(self, u: np.ndarray | None, schedule=None, publish: bool = True) -> None:
        t0 = time.perf_counter()
        if schedule is None:
            self.plant.step(u, self.period_s)
        else:
            self.plant.step_schedule(schedule, self.period_s)
        dt = time.perf_counter() - t0
        if dt > self.period_s:
            self.diag.increment('step_overruns')
        self.k += 1
        self.diag.increment('steps')
        if self._progress_steps and self.k % self._progress_steps == 0:
            self.get_logger().info(f'progress: t = {self.k * self.period_s:.3f} s')
        if publish or self.k >= self.last_k:
            self._publish_step()
        if self.k >= self.last_k:
            self.get_logger().info(f'duration reached at step {self.k} (t = {self.k * self.period_s:.3f} s)')
            if self.exit_at_end:
                self.create_timer(0.1, self._shutdown, clock=self.steady)

    def _shutdown(self) -> None:
        """End the run once every matched reliable reader acknowledged every sample (a
        starved recorder otherwise lost the last ones with this process), at most 5 s."""
        pubs = [p for p in (self.state_pub, self.truth_pub, getattr(self, 'clock_pub', None)) if p is not None]
        unacked = [p.topic_name for p in pubs
                   if not p.publisher.wait_for_all_acked(Duration(seconds=5.0 / len(pubs)))]
        if unacked:
            self.get_logger().warning(f'exiting with samples not acknowledged on {", ".join(unacked)}')
        self.get_logger().info('exiting at the end of the run')
        self.context.try_shutdown()

    def _window_stats(self, samples: list, prefix: str, percentiles: dict) -> None:
        """Once ``samples`` (s) holds 500: ``/diagnostics`` ``{prefix}_{name}_ms`` for each
        ``name: percentile`` of that window (100 = max), and a new window."""
        if len(samples) >= 500:
            ms = 1e3 * np.array(samples)
            for name, q in percentiles.items():
                self.diag.set(f'{prefix}_{name}_ms', round(float(np.percentile(ms, q)), 4))
            samples.clear()

    def _record_latency(self, seq: int) -> None:
        sent = self._publish_ns.get(seq)
        if sent is not None:
            self._latency_s.append(1e-9 * (self.steady.now().nanoseconds - sent))
            self._window_stats(self._latency_s, 'command_latency', {'p50': 50, 'p99': 99})

    # --- callbacks ---------------------------------------------------------------
    def _check_gate(self) -> None:
        missing = []   # each count queried once: the same numbers decide and are logged
        for t, n in self.requirements:
            have = self._subscribers(t)
            if have < n:
                missing.append(f'{t} ({have}/{n} subscribers)')
        if self.cmd_sub.get_publisher_count() < 1:   # matched to this reader
            missing.append(f'a {topics.VALVE_COMMAND} publisher')
        missing += [f'an announcement on {t}' for t in self._not_ready]
        now = self.steady.now().nanoseconds
        if missing:
            self._gate_open_ns = None
            self.get_logger().info(f'{self.mode} start gate waiting for: {", ".join(missing)}',
                                   throttle_duration_sec=5.0)
            return
        if self._gate_open_ns is None:
            self._gate_open_ns = now
        if now - self._gate_open_ns >= self.start_delay_s * 1e9:
            self._gate.cancel()
            self.destroy_timer(self._gate)
            if self.mode == 'realtime':
                self.get_logger().info('realtime: all participants present, starting the clock')
                self._start_realtime()
                return
            self.get_logger().info('lockstep: all participants present, publishing step 0')
            self._publish_step()

    def _on_ready(self, topic: str, msg: String) -> None:
        if topic in self._not_ready:
            self._not_ready.remove(topic)
            self.get_logger().info(f'realtime: ready on {topic} ({msg.data})')

    def _subscribers(self, topic: str) -> int:
        # The plant's own writers: the subscriptions DDS has matched to them (a volatile
        # writer sends to those only; the blocking publish waited for them); the others as
        # the ROS graph lists them
        own = {topics.LEG_STATE: self.state_pub, topics.PLANT_TRUTH: self.truth_pub}.get(topic)
        if own is not None:
            return own.get_subscription_count()
        return self.count_subscribers(topic)

    def _start_realtime(self) -> None:
        self._publish_step()
        self.create_timer(self.period_s, self._on_timer, clock=self.steady)

    def _on_command(self, msg: ValveCommand) -> None:
        self.diag.increment('commands')
        self._record_latency(msg.sequence)
        if self.mode == 'realtime':
            u, kind, reason = self._valid_input(msg)
            if reason:
                self._refuse(kind, f'command {msg.sequence} refused: {reason}')
            offset_s = self.hold.command(u, 1e-9 * self.steady.now().nanoseconds)
            self._offsets_s.append(offset_s)
            # the controller's delay compensation needs it (LegState.command_offset_s):
            # measured from the stamp of the sample it answers, i.e. the latest one
            if msg.sequence == self.k:
                self._command_offset_s = offset_s
            self._window_stats(self._offsets_s, 'command_offset', {'p50': 50, 'max': 100})
            return
        if self.k >= self.last_k:
            return   # the run is over: the answer to the last state is not integrated
        if msg.sequence != self.k:
            n = self.diag.increment('out_of_sequence')
            self.diag.status(diagnostics.WARN, f'out-of-sequence command {msg.sequence}')
            self.get_logger().error(
                f'command with sequence {msg.sequence} while waiting for {self.k}: dropped, '
                f'not integrated ({n} so far)', throttle_duration_sec=1.0)
            return
        u, kind, reason = self._valid_input(msg)
        if reason:
            self._refuse(kind, f'command {msg.sequence} refused: {reason}')
        self._advance(u)

    def _on_timer(self) -> None:
        if self.k >= self.last_k:
            return
        now_s = 1e-9 * self.steady.now().nanoseconds
        tick = self.realtime_clock.tick(now_s, self.k)     # (realtime_clock: late ticks caught up)
        if tick.lost:
            self.diag.increment('lost_periods', tick.lost)
        if tick.caught_up:
            self.diag.increment('caught_up_periods', tick.caught_up)
            self.get_logger().warning(
                f'tick {1e3 * tick.late_s:.1f} ms late at step {self.k}: {tick.caught_up} period(s) '
                'caught up', throttle_duration_sec=1.0)
        for i in range(tick.periods):
            if i and self.k >= self.last_k:
                break
            self._advance(None, self._period_schedule(now_s), publish=i == tick.periods - 1)

    def _period_schedule(self, now_s: float) -> list:
        """The realtime inputs of the period that closes at ``now_s``; a stale one is
        counted and logged (u = 0 throughout)."""
        inp = self.hold.inputs(now_s)
        if inp.stale:
            self.diag.increment('stale_steps')
            self._refuse('stale', f'stale command ({1e3 * inp.age_s:.1f} ms old)')
        return inp.schedule


def main(args=None):
    return run(PlantNode, args, warm_up=warm_up)


if __name__ == '__main__':
    raise SystemExit(main())
