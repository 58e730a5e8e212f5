"""The hexapod node graph as data: which nodes run, with which arguments and start gates.

ROS-free and side-effect free but for two file checks (an existing ``--bag`` directory,
an optional ``config/controller_node.yaml``). :class:`GraphOptions` holds the user's
choices, validated; :func:`plan` turns them into a :class:`GraphPlan`: one
:class:`NodeLaunch` per process, in start order, each with its :class:`Gates`.

Sides, like the paper's xPC host/target split:

* target: ``plant_node``, ``kinematics_node``, ``controller_node`` (the real-time loop);
* host: ``trajectory_node``, ``markers_node`` (the platform as ``/hexapod/markers``; by
  default in lockstep, ``--markers``/``--no-markers``) and, with a bag, ``recorder_node``
  (reference source, viewing, recording, parameter tuning with ``ros2 param set``).

``role`` ``all`` runs both sides here; ``target`` and ``host`` run one side each, on two
machines of the same ROS domain.
"""
from __future__ import annotations

import ipaddress
import math
import pathlib
from dataclasses import dataclass, fields
from typing import Mapping

CONTROLLERS = ('ncfs', 'ncfo', 'pid')
MODES = ('lockstep', 'realtime')
ROLES = ('all', 'target', 'host')
#: The realtime recorder's nice value where the FIFO policy is permitted: a weight ~9x
#: a normal process's (kernel sched_prio_to_weight: 9548 against 1024).
RECORDER_NICE = -10
#: ``--rt-priority auto``: the plant's SCHED_FIFO priority where that policy is permitted.
AUTO_RT_PRIORITY = 50
#: Lowest explicit ``--rt-priority``: the trajectory node runs at N - 3 >= 0.
MIN_RT_PRIORITY = 3
MAX_RT_PRIORITY = 99

LEG_STATE = '/hexapod/leg_state'
PLANT_TRUTH = '/hexapod/plant/truth'
LEG_REFERENCE = '/hexapod/leg_reference'
SETPOINT = '/hexapod/setpoint'
POSE_ESTIMATE = '/hexapod/pose_estimate'
VALVE_COMMAND = '/hexapod/valve_command'
CONTROLLER_STATUS = '/hexapod/controller/status'
RUN_INFO = '/hexapod/run_info'
CLOCK = '/clock'
MARKERS = '/hexapod/markers'
#: The target side's nodes, each of which states the end of its run on run_info
#: (``published_by_<node>``): the host side's run ends once all three have.
TARGET_NODES = ('plant_node', 'kinematics_node', 'controller_node')
#: Realtime host side with ``--duration``: how long after the duration (from the runner's
#: start) the host waits for the target's end of run before it gives up (start-up, start
#: gates and the target's acknowledgement waits fit in it).
TARGET_END_GRACE_S = 60.0
#: Every topic the recorder records, in its order.
RECORDED_TOPICS = (RUN_INFO, SETPOINT, LEG_REFERENCE, LEG_STATE, PLANT_TRUTH, VALVE_COMMAND,
                   CONTROLLER_STATUS, POSE_ESTIMATE, CLOCK, MARKERS)


@dataclass(frozen=True)
class GraphOptions:
    """What to run; validated on construction (ValueError naming the option).

    Parameters
    ----------
    scenario : path
        Scenario YAML file (resolved by the caller; read by the nodes).
    controller : {'ncfs', 'ncfo', 'pid'}
        The controller's start mode.
    mode : {'lockstep', 'realtime'}
        Lockstep: the plant is the clock, one step per answered command. Realtime: a
        wall-clock timer steps the plant at 500 Hz.
    duration_s : float or None
        Run length (s, simulated in lockstep) > 0; None runs until interrupted.
    bag : path or None
        rosbag2 directory to record into (must not exist); host side only.
    role : {'all', 'target', 'host'}
        Which side of the graph runs here.
    expect_recorder : bool
        Gates count a recorder although none runs here (a target whose host records).
    log_dir : path or None
        Directory for one ``<executable>.log`` per node.
    rt_priority : 'auto', 'off' or int in 3..99
        The plant's SCHED_FIFO priority in realtime mode (controller N-1, kinematics N-2,
        trajectory N-3; the recorder keeps the normal policy).
    keep_going : bool
        When a node dies early, report it and leave the others running.
    peer : str or None
        The other side's IPv4 address (a graph split over one link): DDS on this side's
        end of that link only, discovery by unicast to both (hexapod_ros.dds.peer_env).
    markers : bool or None
        Run ``markers_node`` on the host side; None: in lockstep only (in realtime a
        viewer reading 1000 samples/s competes with the loop for the CPU).
    foxglove_port : int or None
        Run ``foxglove_live`` on the host side, its WebSocket server on 127.0.0.1:PORT.
    """

    scenario: pathlib.Path
    controller: str = 'ncfs'
    mode: str = 'lockstep'
    duration_s: float | None = None
    bag: pathlib.Path | None = None
    role: str = 'all'
    expect_recorder: bool = False
    log_dir: pathlib.Path | None = None
    rt_priority: str | int = 'auto'
    keep_going: bool = False
    peer: str | None = None
    markers: bool | None = None
    foxglove_port: int | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__           # frozen: normalise once, here
        set_(self, 'scenario', pathlib.Path(self.scenario))
        if self.controller not in CONTROLLERS:
            raise ValueError(f'--controller must be ncfs, ncfo or pid, got {self.controller!r}')
        if self.mode not in MODES:
            raise ValueError(f'--mode must be lockstep or realtime, got {self.mode!r}')
        if self.role not in ROLES:
            raise ValueError(f'--role must be all, target or host, got {self.role!r}')
        set_(self, 'rt_priority', _rt_priority(self.rt_priority))
        if self.duration_s is not None:
            d = self.duration_s
            if isinstance(d, bool) or not isinstance(d, (int, float)) or not math.isfinite(d) or d <= 0:
                raise ValueError(f'--duration must be a number of seconds > 0, got {d!r}')
            set_(self, 'duration_s', float(d))
        if self.bag is not None:
            set_(self, 'bag', pathlib.Path(self.bag))
            if self.role == 'target':
                raise ValueError('--bag records on the host side: use --role host or all')
            if self.bag.exists():
                raise ValueError(f'--bag: bag directory {self.bag} already exists')
        if self.log_dir is not None:
            set_(self, 'log_dir', pathlib.Path(self.log_dir))
        if self.peer is not None:
            set_(self, 'peer', _peer_address(self.peer))
        if self.foxglove_port is not None:
            p = self.foxglove_port
            if isinstance(p, bool) or not isinstance(p, int) or not 1 <= p <= 65535:
                raise ValueError(f'--foxglove must be a TCP port in 1..65535, got {p!r}')
        if self.markers is None:
            set_(self, 'markers', self.mode == 'lockstep')
        for name in ('expect_recorder', 'keep_going', 'markers'):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f'--{name.replace("_", "-")} is a flag (bool), got {getattr(self, name)!r}')

    @property
    def recording(self) -> bool:
        """A recorder is part of the graph (here or on the host): the gates count it."""
        return self.bag is not None or self.expect_recorder


def _peer_address(value) -> str:
    """A unicast IPv4 address of another machine, normalised; ValueError otherwise."""
    try:
        address = ipaddress.IPv4Address(str(value).strip())
    except ValueError:
        raise ValueError(f'--peer must be the other side\'s IPv4 address, got {value!r}') from None
    if address.is_loopback or address.is_unspecified or address.is_multicast:
        raise ValueError(f'--peer must be the unicast address of another machine, got {value!r} '
                         '(not loopback, unspecified or multicast)')
    return str(address)


def _rt_priority(value) -> str | int:
    """'auto', 'off' or an int in 3..99 (a string of digits is converted)."""
    if value in ('auto', 'off'):
        return value
    if isinstance(value, str) and value.isdigit():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or not MIN_RT_PRIORITY <= value <= MAX_RT_PRIORITY:
        raise ValueError(f'--rt-priority must be auto, off or {MIN_RT_PRIORITY}..{MAX_RT_PRIORITY}, got {value!r}')
    return value


def requested_rt_priority(options: GraphOptions) -> int:
    """The plant's SCHED_FIFO priority asked for (0: the normal policy): realtime mode
    only, ``auto`` = 50. Whether the system permits it is the runner's to find out."""
    if options.mode != 'realtime' or options.rt_priority == 'off':
        return 0
    return AUTO_RT_PRIORITY if options.rt_priority == 'auto' else int(options.rt_priority)


@dataclass(frozen=True)
class Gates:
    """A node's start gates, each one ROS parameter of that node (None: not passed).

    Counts map topic -> how many; every field is rendered as ``-p name:=value`` in field
    order by :meth:`parameters`. ``mode`` picks the ``lockstep.``/``realtime.`` prefix
    of ``expected_subscribers``.
    """

    mode: str
    #: plant, ``lockstep.required_subscribers``: step 0 waits for every consumer of a step.
    lockstep_required_subscribers: Mapping[str, int] | None = None
    #: plant, ``realtime.required_subscribers``: the clock waits for the subscribers of its writers.
    realtime_required_subscribers: Mapping[str, int] | None = None
    #: ``<mode>.expected_subscribers``: the subscribers DDS must have matched to the node's
    #: writers (hexapod_ros.gate). Lockstep: the node holds its publications until then, so a
    #: late match loses nothing. Realtime: the node announces on /hexapod/<node>/ready then.
    expected_subscribers: Mapping[str, int] | None = None
    #: plant, ``realtime.wait_for_ready``: the clock waits for these announcements, since the
    #: realtime writers are volatile and the two ends of a pair match independently.
    wait_for_ready: tuple[str, ...] | None = None
    #: ``realtime.expected_publishers``: the reader's side of a node's announcement.
    expected_publishers: Mapping[str, int] | None = None
    #: trajectory, ``wait_for_subscribers``: the reference's t = 0 waits for the setpoint's readers.
    wait_for_subscribers: int | None = None
    #: recorder, ``transient_local_topics``: subscriptions whose history reaches a late match.
    transient_local_topics: tuple[str, ...] | None = None
    #: recorder, ``ready_publishers``: it announces once it matched each writer it records.
    ready_publishers: Mapping[str, int] | None = None

    def parameters(self) -> list[tuple[str, str]]:
        """``(name, value)`` of every gate set, values as the nodes parse them (a quoted
        YAML flow list: an unquoted ``a:3`` would be a mapping)."""
        out = []
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == 'mode' or value is None:
                continue
            name = _PARAMETER_NAMES.get(f.name, f.name)
            if f.name == 'expected_subscribers':
                name = f'{self.mode}.expected_subscribers'
            if isinstance(value, Mapping):
                text = '[' + ','.join(f"'{t}:{n}'" for t, n in value.items()) + ']'
            elif isinstance(value, tuple):
                text = '[' + ','.join(f"'{t}'" for t in value) + ']'
            else:
                text = str(value)
            out.append((name, text))
        return out


_PARAMETER_NAMES = {
    'lockstep_required_subscribers': 'lockstep.required_subscribers',
    'realtime_required_subscribers': 'realtime.required_subscribers',
    'wait_for_ready': 'realtime.wait_for_ready',
    'expected_publishers': 'realtime.expected_publishers',
}


@dataclass(frozen=True)
class NodeLaunch:
    """One node process: ``PACKAGE EXECUTABLE --ros-args *ros_args``.

    ``priority`` > 0 runs it under SCHED_FIFO at that priority once it is ready (0: the
    normal policy);
    ``nice`` < 0 runs it at that nice value of the normal policy (0: unchanged);
    ``stop_last`` ends it after all the others (the recorder, so it sees all they sent).
    """

    package: str
    executable: str
    ros_args: tuple[str, ...]
    priority: int = 0
    nice: int = 0
    gates: Gates | None = None
    stop_last: bool = False

    @property
    def arguments(self) -> tuple[str, ...]:
        """The command-line arguments after the executable."""
        return ('--ros-args', *self.ros_args)


@dataclass(frozen=True)
class GraphPlan:
    """The processes to start, in order, and how the run ends.

    ``ends_when``: ``'plant'`` (the plant exits by itself after ``duration_s``),
    ``'target'`` (host side: the trajectory node exits by itself once every target node
    stated the end of its run) or ``'interrupt'`` (Ctrl-C or SIGTERM).
    ``give_up_s``: host side, realtime, with a duration: wall time from the start after
    which the runner stops waiting for the target's end (None: no limit).
    """

    nodes: tuple[NodeLaunch, ...]
    ends_when: str
    duration_s: float | None = None
    give_up_s: float | None = None

    def node(self, executable: str) -> NodeLaunch:
        """The launch of ``executable``; KeyError if it is not in the plan."""
        for n in self.nodes:
            if n.executable == executable:
                return n
        raise KeyError(executable)


def _params(*pairs: tuple[str, str]) -> list[str]:
    out = []
    for name, value in pairs:
        out += ['-p', f'{name}:={value}']
    return out


def _gated(args: list[str], gates: Gates) -> tuple[str, ...]:
    return tuple(args + _params(*gates.parameters()))


def plan(options: GraphOptions, *, root: pathlib.Path, rt_priority: int = 0) -> GraphPlan:
    """The node launches and gates for ``options``.

    Parameters
    ----------
    options : GraphOptions
        What to run.
    root : path
        The workspace (``config/geometry.yaml``, ``config/controller_node.yaml``).
    rt_priority : int
        The plant's SCHED_FIFO priority the runner may use (0: the normal policy for all).

    Returns
    -------
    GraphPlan
    """
    root = pathlib.Path(root)
    mode = options.mode
    lockstep = mode == 'lockstep'
    sim = 'true' if lockstep else 'false'
    e = 1 if options.recording else 0          # a recorder is one more reader of each topic
    # a marker node of this graph: one more reader of the truth and the setpoints, waited for in
    # lockstep so that its scenes start with the run (a host's own viewer is not waited for)
    v = 1 if options.markers and options.role == 'all' else 0
    scenario = str(options.scenario)
    common = ['--params-file', str(root / 'config' / 'geometry.yaml')]
    # Always a float literal: ROS types "3" as an integer and duration_s is a double.
    duration = [] if options.duration_s is None else _params(('duration_s', f'{options.duration_s:.6f}'))
    n = rt_priority

    plant_gates = Gates(
        mode,
        lockstep_required_subscribers={LEG_STATE: 2 + e, LEG_REFERENCE: 1 + e, SETPOINT: 1 + e + v, CLOCK: 3 + e,
                                       PLANT_TRUTH: e + v},
        # the controller and the trajectory node (its t = 0 is its first LegState: matched
        # late, the reference starts late and the first samples go unanswered), and a
        # recorder, so that a bag starts with the run, with the kinematics node's pose
        # estimate (in realtime it takes leg states only while the pose has a reader)
        realtime_required_subscribers={LEG_STATE: 2 + 2 * e, PLANT_TRUTH: e, LEG_REFERENCE: 1 + e},
        expected_subscribers={LEG_STATE: 2 + e, PLANT_TRUTH: e, CLOCK: 3 + e} if lockstep else None,
        wait_for_ready=None if lockstep else (
            '/hexapod/controller/ready', '/hexapod/kinematics/ready', *(('/hexapod/recorder/ready',) if e else ())))
    kin_gates = Gates(
        mode, expected_subscribers={LEG_REFERENCE: 1 + e, POSE_ESTIMATE: e},
        expected_publishers=None if lockstep else {SETPOINT: 1})
    ctrl_gates = Gates(
        mode, expected_subscribers={VALVE_COMMAND: 1 + e, CONTROLLER_STATUS: e},
        expected_publishers=None if lockstep else {LEG_STATE: 1, LEG_REFERENCE: 1})
    traj_gates = Gates(
        mode, expected_subscribers={SETPOINT: 1 + e + v} if lockstep else None,
        # realtime: the reference's t = 0 waits for the kinematics node (and a recorder)
        wait_for_subscribers=None if lockstep else 1 + e)
    markers_gates = Gates(mode, expected_subscribers={MARKERS: e} if lockstep else None)
    rec_gates = Gates(
        mode,
        # lockstep: every subscription transient-local; realtime: the writers keep no history
        # for late readers, so only run_info, and the recorder announces its matches instead
        transient_local_topics=RECORDED_TOPICS if lockstep else (RUN_INFO,),
        ready_publishers=None if lockstep else {t: 1 for t in (
            SETPOINT, LEG_REFERENCE, LEG_STATE, PLANT_TRUTH, VALVE_COMMAND, CONTROLLER_STATUS, POSE_ESTIMATE)})

    nodes = []
    if options.role != 'host':
        nodes.append(NodeLaunch('hexapod_plant', 'plant_node', _gated(
            common + _params(('clock_mode', mode), ('scenario_file', scenario)) + duration, plant_gates),
            priority=n, gates=plant_gates))
        nodes.append(NodeLaunch('hexapod_kinematics', 'kinematics_node', _gated(
            common + _params(('use_sim_time', sim)), kin_gates),
            priority=max(0, n - 2), gates=kin_gates))
        ctrl = list(common)
        if (root / 'config' / 'controller_node.yaml').is_file():
            ctrl += ['--params-file', str(root / 'config' / 'controller_node.yaml')]
        nodes.append(NodeLaunch('hexapod_control', 'controller_node', _gated(
            ctrl + _params(('use_sim_time', sim), ('clock_mode', mode), ('mode', options.controller),
                           ('scenario_file', scenario)), ctrl_gates),
            priority=max(0, n - 1), gates=ctrl_gates))
    if options.role != 'target':
        # Realtime: the plant's clock ends the run; the reference keeps going until then.
        traj_duration = duration if lockstep else []
        # The reference source feeds the loop, from this machine (role all) or the host: just
        # below the target nodes, so a normal process starting up cannot starve it.
        traj_priority = max(0, n - 3)
        # Host side: the host's run ends with the target's (the target's nodes state their
        # end on run_info; a runner of its own cannot know when the target's clock started).
        end_with = (_params(('end_with_writers', '[' + ','.join(f"'{w}'" for w in TARGET_NODES) + ']'))
                    if options.role == 'host' else [])
        nodes.append(NodeLaunch('hexapod_kinematics', 'trajectory_node', _gated(
            _params(('use_sim_time', sim), ('clock_mode', mode), ('scenario_file', scenario)) + traj_duration
            + end_with, traj_gates), priority=traj_priority, gates=traj_gates))
        if options.markers:
            # Its stamps are the truth's: sim time in lockstep, as the other nodes.
            nodes.append(NodeLaunch('hexapod_tools', 'markers_node', _gated(
                common + _params(('use_sim_time', sim)), markers_gates), gates=markers_gates))
        if options.foxglove_port is not None:
            # loopback only (the node refuses any other address unless allow_remote is set by hand)
            nodes.append(NodeLaunch('hexapod_tools', 'foxglove_live', tuple(
                common + _params(('use_sim_time', sim), ('port', str(options.foxglove_port)))), gates=Gates(mode)))
        if options.bag is not None:
            # Bag time = wall-clock receive time, as `ros2 bag record` does by default, so the
            # report's real-time factor (simulated span / bag span) means something in lockstep.
            # The normal policy: under SCHED_FIFO its CPU time would count against the kernel's
            # RT budget (95 % of each second), which, once spent, holds the loop's FIFO nodes.
            # Where the FIFO policy is permitted (so is a negative nice), ahead of ordinary
            # work, which starved it behind the writers' 2 s of history (docs/REALTIME.md).
            nodes.append(NodeLaunch('hexapod_tools', 'recorder_node', _gated(
                _params(('use_sim_time', 'false'), ('bag_path', str(options.bag))), rec_gates),
                gates=rec_gates, stop_last=True, nice=RECORDER_NICE if n > 0 else 0))

    give_up = None
    if options.role == 'host':
        ends_when = 'target'
        if options.duration_s is not None and mode == 'realtime':
            give_up = options.duration_s + TARGET_END_GRACE_S
    elif options.duration_s is not None:
        ends_when = 'plant'                  # it exits by itself after the last step (exit_at_end)
    else:
        ends_when = 'interrupt'
    return GraphPlan(tuple(nodes), ends_when, options.duration_s, give_up)
