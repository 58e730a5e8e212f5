"""graph: start, watch and end the hexapod node graph.

``ros2 run hexapod_bringup graph [options]`` or ``scripts/graph.sh [options]`` (which
sources the workspace first); ``--help`` lists the options.

Before any node starts the options and the scenario file are checked (exit status 2
with the reason). Then each node of :func:`hexapod_bringup.plan.plan` is started with
``ros2 run PKG EXE --ros-args ...`` when a ``ros2`` CLI is on PATH (a Jazzy install),
else as the installed executable ``install/PKG/lib/PKG/EXE`` with the same arguments;
with ``--sched-fifo N`` when its plan gives it a SCHED_FIFO priority and the system
permits that policy (the node enters it once ready: :mod:`hexapod_ros.sched`).

Each node writes its output to ``<executable>.log`` in ``--log-dir``, or, without it, in
a temporary directory whose lines the runner copies to its stderr (removed at the end).
Files, not pipes: a node never blocks on a runner that reads late. When a node dies
early the runner names it, its exit status and the last lines of its log, then ends the
others and exits 1; with ``--keep-going`` it leaves them running (the plant and the
controller hold their safe states on missing input) until Ctrl-C or the end of the run.

End of a run: with ``--duration`` and a plant here, when the plant exits by itself
after the last step; on the host side (``--role host``), when the trajectory node exits
by itself, which it does once the target's nodes have stated the end of their run on
``/hexapod/run_info`` (realtime with ``--duration``: exit status 1 if that has not come
60 s after the duration); otherwise on Ctrl-C or SIGTERM.

``--peer ADDRESS`` (two machines, or two network namespaces): DDS only on this side's
address towards ADDRESS (found from the routing table), discovery by unicast to both;
the Fast-DDS profile is written to ``fastdds_peer.xml`` in the log directory
(:func:`hexapod_ros.dds.peer_profile_xml`). Then every node gets SIGINT (SIGKILL after 10 s; a second Ctrl-C
kills at once), the recorder last so that it sees all the others sent. The recorder
runs in a process group of its own so that a terminal's Ctrl-C reaches it only through
the runner; every node gets SIGTERM if the runner itself dies.

Exit status: 0 at the end of a run, 1 when a node failed, 2 for bad options or a bad
scenario, 130 on Ctrl-C or SIGTERM.
"""
from __future__ import annotations

import argparse
import ctypes
import dataclasses
import os
import pathlib
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from typing import TextIO

from hexapod_ros.sched import OPTION as SCHED_OPTION

from .plan import GraphOptions, GraphPlan, NodeLaunch, plan, requested_rt_priority

#: How often the runner looks at its nodes and their logs (s).
POLL_S = 0.2
#: How long a node may take to stop after SIGINT before it gets SIGKILL (s).
STOP_TIMEOUT_S = 10.0
#: Log lines shown for a node that died.
TAIL_LINES = 20
#: The plant's progress line (every 1 % of a lockstep run) and its start of the run.
PROGRESS_LINE = re.compile(r'progress: t = ([0-9]+(?:\.[0-9]+)?) s')
RUN_START_LINE = 'publishing step 0'


class GraphError(Exception):
    """A reason not to start the graph (exit status 2); the message says what to fix."""


def check_scenario(path: str | os.PathLike):
    """The scenario, every section checked (:func:`hexapod_tools.simulate.load_scenario`);
    a ScenarioError (ValueError) names the file and the key."""
    from hexapod_tools.simulate import load_scenario
    return load_scenario(path)


def workspace_root() -> pathlib.Path:
    """The directory holding ``config/`` (:func:`hexapod_kinematics.config.config_dir`):
    the repository, or the installed share of hexapod_kinematics."""
    from hexapod_kinematics.config import config_dir
    return config_dir().resolve().parent


def resolve_scenario(arg: str) -> pathlib.Path:
    """A scenario file as given, else ``config/scenarios/ARG.yaml``; GraphError if neither."""
    from hexapod_kinematics.scenario import ScenarioError, find_scenario
    try:
        return find_scenario(arg).resolve()
    except ScenarioError as exc:
        raise GraphError(str(exc)) from None


def local_address_towards(peer: str) -> str:
    """This machine's IPv4 address on the route to ``peer`` (a connected UDP socket
    sends nothing); GraphError when there is no route, or it is the peer itself."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect((peer, 7400))
            local = s.getsockname()[0]
    except OSError as exc:
        raise GraphError(f'--peer {peer}: no route to it from here ({exc.strerror or exc})') from None
    if local == peer or local.startswith('127.'):
        raise GraphError(f'--peer {peer} is an address of this machine: give the other side\'s')
    return local


def write_peer_profile(peer: str, directory: pathlib.Path) -> pathlib.Path:
    """``directory/fastdds_peer.xml``: the Fast-DDS profile of this side of a split
    towards ``peer`` (:func:`hexapod_ros.dds.peer_profile_xml`)."""
    from hexapod_ros.dds import peer_profile_xml

    path = pathlib.Path(directory) / 'fastdds_peer.xml'
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(peer_profile_xml(local_address_towards(peer), peer))
    return path


def node_environment(root: pathlib.Path, environ=None, peer: str | None = None,
                     peer_profile: pathlib.Path | None = None) -> dict[str, str]:
    """The nodes' environment: ROS_DOMAIN_ID 42 unless set, unbuffered Python output,
    and DDS kept on this machine unless the user chose a discovery range (the rule of
    scripts/env.sh, for a shell that did not source it), or, with ``peer``, on the link
    to it (:func:`hexapod_ros.dds.peer_env`)."""
    from hexapod_ros.dds import FASTDDS_RMW, localhost_env, peer_env, ros_localhost_env

    env = dict(os.environ if environ is None else environ)
    env.setdefault('ROS_DOMAIN_ID', '42')
    env['PYTHONUNBUFFERED'] = '1'
    if peer is not None:
        return peer_env(env, peer, peer_profile)
    if not env.get('ROS_AUTOMATIC_DISCOVERY_RANGE'):
        if (env.get('RMW_IMPLEMENTATION', FASTDDS_RMW) == FASTDDS_RMW
                and not env.get('FASTRTPS_DEFAULT_PROFILES_FILE')):
            env = localhost_env(env, root / 'config' / 'fastdds_localhost.xml')
        else:
            env = ros_localhost_env(env)
    return env


def permitted_rt_priority(options: GraphOptions, stream: TextIO) -> int:
    """The plant's SCHED_FIFO priority to use: the requested one if a process may enter that
    policy here (root, CAP_SYS_NICE or an rtprio limit: tried in a child), else 0 (said on
    ``stream``)."""
    n = requested_rt_priority(options)
    if n == 0:
        return 0
    try_it = f'import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param({n}))'
    if subprocess.run([sys.executable, '-c', try_it], stdout=subprocess.DEVNULL,
                      stderr=subprocess.DEVNULL).returncode == 0:
        return n
    print('[graph] SCHED_FIFO not permitted here: the target nodes run with the normal policy', file=stream)
    return 0


def command(node: NodeLaunch, root: pathlib.Path, ros2: str | None) -> list[str]:
    """The command line of ``node``: through ``ros2 run`` if ``ros2`` is given, else the
    installed executable; ``nice -n N`` first when the node has a nice value,
    ``--sched-fifo N`` among its arguments when it has a priority."""
    prefix = ['nice', '-n', str(node.nice)] if node.nice else []
    if ros2:
        cmd = [ros2, 'run'] + (['--prefix', ' '.join(prefix)] if prefix else []) + [node.package, node.executable]
    else:
        cmd = prefix + [str(installed_executable(node, root))]
    return cmd + ([SCHED_OPTION, str(node.priority)] if node.priority > 0 else []) + list(node.arguments)


def shell_line(cmd: list[str], env: dict[str, str], base_env=None) -> str:
    """``cmd`` as one shell-quoted line, prefixed with ``env -u NAME NAME=VALUE ...`` for
    each variable the nodes' environment removes, sets or changes from ``base_env``
    (default: this process's), so that a pasted line starts the node as the runner did."""
    base = os.environ if base_env is None else base_env
    changes = [a for k in sorted(set(base) - set(env)) for a in ('-u', k)]
    changes += [f'{k}={v}' for k, v in sorted(env.items()) if base.get(k) != v]
    return shlex.join((['env'] + changes if changes else []) + list(cmd))


def installed_executable(node: NodeLaunch, root: pathlib.Path) -> pathlib.Path:
    """``install/PKG/lib/PKG/EXE``; GraphError if it is not built."""
    exe = root / 'install' / node.package / 'lib' / node.package / node.executable
    if not os.access(exe, os.X_OK):
        raise GraphError(f'{exe} not built: run scripts/setup.sh')
    return exe


def describe_status(returncode: int) -> str:
    """``status 1``, or ``status -9 (killed by SIGKILL)`` for a signal."""
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f'signal {-returncode}'
        return f'status {returncode} (killed by {name})'
    return f'status {returncode}'


def log_tail(path: pathlib.Path, lines: int = TAIL_LINES) -> list[str]:
    """The last ``lines`` lines of a log file (read from its last 64 kB)."""
    try:
        with open(path, 'rb') as fh:
            fh.seek(max(0, os.path.getsize(path) - 65536))
            return fh.read().decode(errors='replace').splitlines()[-lines:]
    except OSError:
        return []


def end_session(proc: subprocess.Popen, timeout_s: float = 30.0) -> None:
    """End a graph started in its own session (``start_new_session``): SIGINT to the
    session, as a terminal's Ctrl-C, then SIGKILL if it has not ended in ``timeout_s``."""
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    except ProcessLookupError:
        pass


_libc = ctypes.CDLL(None, use_errno=True)
_PR_SET_PDEATHSIG = 1


def _end_with_runner(runner_pid: int):
    """preexec_fn of every node: SIGTERM when the runner dies, so none is left behind."""
    def preexec() -> None:
        _libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != runner_pid:            # the runner died before the prctl
            os.kill(os.getpid(), signal.SIGTERM)
    return preexec


@dataclasses.dataclass
class NodeProcess:
    """A started node: its launch, process, log file and how far the runner read it."""

    node: NodeLaunch
    proc: subprocess.Popen
    log_path: pathlib.Path
    offset: int = 0
    partial: bytes = b''
    reported: bool = False

    @property
    def name(self) -> str:
        return self.node.executable


class Runner:
    """Starts the nodes of a plan, watches them and their logs, ends them.

    Parameters
    ----------
    graph_plan : GraphPlan
        What to start and when the run ends.
    commands : list of list of str
        The command line of each node of the plan, in order.
    log_dir : path
        Where each node writes ``<executable>.log``.
    env : dict
        The nodes' environment.
    cwd : path
        The nodes' working directory.
    echo : bool
        Copy the nodes' log lines to ``stream`` (no --log-dir).
    progress_label : str or None
        Show the progress of a lockstep run under this label (None: no progress).
    quiet : bool
        No progress output.
    keep_going : bool
        A node that dies early is reported, the others keep running.
    stream : text stream
        The runner's messages (default stderr).
    """

    def __init__(self, graph_plan: GraphPlan, commands: list[list[str]], *, log_dir: pathlib.Path,
                 env: dict[str, str], cwd: pathlib.Path, echo: bool = False, progress_label: str | None = None,
                 quiet: bool = False, keep_going: bool = False, stream: TextIO | None = None) -> None:
        self.plan = graph_plan
        self.commands = commands
        self.log_dir = pathlib.Path(log_dir)
        self.env, self.cwd = env, cwd
        self.echo, self.keep_going = echo, keep_going
        self.progress_label = None if quiet else progress_label
        self.stream = sys.stderr if stream is None else stream
        self.procs: list[NodeProcess] = []
        self.failed = False
        self.signal: int | None = None       # the SIGINT/SIGTERM that ends the run
        self._progress = None
        self._stopping = False
        self._hurry = False                   # a second signal while stopping: SIGKILL now

    # --- messages --------------------------------------------------------------
    def say(self, text: str) -> None:
        """A runner message on the stream (kept clear of a live progress bar)."""
        if self._progress is not None:
            from tqdm import tqdm
            with tqdm.external_write_mode(file=self.stream):
                self.stream.write(text + '\n')
        else:
            self.stream.write(text + '\n')
        self.stream.flush()

    # --- signals ---------------------------------------------------------------
    def on_signal(self, signum: int, _frame) -> None:
        """SIGINT/SIGTERM: end the run at the next look; while stopping, kill at once."""
        if self._stopping:
            self._hurry = True
        self.signal = signum

    # --- start -----------------------------------------------------------------
    def start(self) -> None:
        """Start every node in plan order (stops early if a signal came)."""
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for node, cmd in zip(self.plan.nodes, self.commands):
            if self.signal is not None:
                return
            log_path = self.log_dir / f'{node.executable}.log'
            with open(log_path, 'wb') as log:
                proc = subprocess.Popen(
                    cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT, env=self.env,
                    cwd=self.cwd, preexec_fn=_end_with_runner(os.getpid()),
                    # the recorder apart: a terminal's Ctrl-C reaches it through the runner, last
                    process_group=0 if node.stop_last else None)
            self.procs.append(NodeProcess(node, proc, log_path))
            self.say(f'[graph] {node.executable} (pid {proc.pid}): {shell_line(cmd, self.env)}')

    # --- watch -----------------------------------------------------------------
    def watch(self) -> int:
        """Follow the run until it ends; returns the exit status (0, 1 or 130)."""
        t_end = None if self.plan.give_up_s is None else time.monotonic() + self.plan.give_up_s
        while True:
            self.follow_logs()
            if self.signal is not None:
                return 1 if self.failed else 130
            for p in self.procs:
                rc = p.proc.poll()
                if rc is None or p.reported:
                    continue
                p.reported = True
                if self.plan.ends_when == 'plant' and p.name == 'plant_node':
                    if rc != 0:
                        self.report(p, 'exited')
                        return 1
                    if self._progress is not None:
                        self._progress.update(self.plan.duration_s)
                    self.say('[graph] run finished')
                    return 1 if self.failed else 0
                if self.plan.ends_when == 'target' and p.name == 'trajectory_node' and rc == 0:
                    self.say('[graph] run finished: the target\'s nodes ended their run')
                    return 1 if self.failed else 0
                self.report(p, 'exited early')
                self.failed = True
                if not self.keep_going:
                    self.say('[graph] stopping the graph')
                    return 1
                if all(q.proc.poll() is not None for q in self.procs):
                    self.say('[graph] no node left running')
                    return 1
                self.say('[graph] --keep-going: the other nodes keep running (Ctrl-C ends them)')
            if t_end is not None and time.monotonic() >= t_end:
                self.say(f'[graph] ERROR: the target\'s end of run did not come within '
                         f'{self.plan.give_up_s:.0f} s: stopping (is the target running, the link up?)')
                return 1
            time.sleep(POLL_S)

    def report(self, p: NodeProcess, what: str) -> None:
        """Name a node that ended, its exit status and the end of its log."""
        self.follow_logs()
        tail = log_tail(p.log_path)
        where = 'its output' if self.echo else str(p.log_path)
        self.say(f'[graph] ERROR: {p.name} {what} with {describe_status(p.proc.returncode)}; '
                 f'the last {len(tail)} lines of {where}:')
        for line in tail:
            self.say(f'[graph]   | {line}')

    def follow_logs(self) -> None:
        """Read what the nodes wrote since the last look: the plant's progress, and each
        line copied to the stream when echoing."""
        for p in self.procs:
            try:
                with open(p.log_path, 'rb') as fh:
                    fh.seek(p.offset)
                    data = fh.read()
            except OSError:
                continue
            if not data:
                continue
            p.offset += len(data)
            *lines, p.partial = (p.partial + data).split(b'\n')
            for raw in lines:
                line = raw.decode(errors='replace')
                if p.name == 'plant_node' and self._on_plant_line(line):
                    continue
                if self.echo:
                    self.say(line)

    def _on_plant_line(self, line: str) -> bool:
        """Progress from a plant line; True if it is a progress line (never echoed: the
        progress shows it, or --quiet asked for none)."""
        m = PROGRESS_LINE.search(line)
        if self.progress_label is not None:
            if self._progress is None and (m is not None or RUN_START_LINE in line):
                self._start_progress()          # the run's wall time counts from step 0
            if m is not None:
                self._progress.update(float(m.group(1)))
        return m is not None

    def _start_progress(self) -> None:
        from hexapod_tools.progress import Progress
        self._progress = Progress(self.plan.duration_s, self.progress_label, stream=self.stream)

    # --- stop ------------------------------------------------------------------
    def stop(self) -> None:
        """SIGINT to every node but the recorder, SIGKILL after 10 s; then the recorder."""
        self._stopping = True
        try:
            for last in (False, True):
                group = [p for p in self.procs if p.node.stop_last == last and p.proc.poll() is None]
                for p in group:
                    p.proc.send_signal(signal.SIGINT)
                deadline = time.monotonic() + STOP_TIMEOUT_S
                while any(p.proc.poll() is None for p in group):
                    if self._hurry or time.monotonic() >= deadline:
                        for p in group:
                            if p.proc.poll() is None:
                                why = 'a second interrupt' if self._hurry else f'did not stop in {STOP_TIMEOUT_S:.0f} s'
                                self.say(f'[graph] {p.name}: {why}: killing')
                                p.proc.kill()
                                p.proc.wait()
                        break
                    self.follow_logs()
                    time.sleep(0.1)
            self.follow_logs()
        finally:
            if self._progress is not None:
                self._progress.close()
                self._progress = None


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog='graph', formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Run the hexapod node graph, like the paper\'s xPC host/target split.',
        epilog='target: plant_node, kinematics_node, controller_node (the real-time side); host: '
               'trajectory_node, in lockstep\nmarkers_node and, with --bag, recorder_node. Without --duration the graph runs '
               'until Ctrl-C. ROS_DOMAIN_ID\ndefaults to 42; DDS stays on this machine unless '
               'ROS_AUTOMATIC_DISCOVERY_RANGE is set.')
    ap.add_argument('--scenario', default='paper_sim', metavar='NAME|FILE',
                    help='config/scenarios/NAME.yaml or a file (default paper_sim)')
    ap.add_argument('--controller', default='ncfs', metavar='ncfs|ncfo|pid', help='start mode (default ncfs)')
    ap.add_argument('--mode', default='lockstep', metavar='lockstep|realtime',
                    help='lockstep: the plant is the clock; realtime: 500 Hz wall clock (default lockstep)')
    ap.add_argument('--duration', type=float, default=None, metavar='S',
                    help='run length, s (simulated in lockstep); the plant exits after it')
    ap.add_argument('--bag', type=pathlib.Path, default=None, metavar='DIR',
                    help='record a rosbag2 (MCAP) bag into DIR (must not exist)')
    ap.add_argument('--role', default='all', metavar='all|target|host',
                    help='the side that runs here (default all)')
    ap.add_argument('--expect-recorder', action='store_true',
                    help='target side: the gates wait for the host\'s recorder too')
    ap.add_argument('--log-dir', type=pathlib.Path, default=None, metavar='DIR',
                    help='one <executable>.log per node here (else their output on stderr)')
    ap.add_argument('--rt-priority', default='auto', metavar='auto|off|N',
                    help='realtime: SCHED_FIFO priority N (3..99) of the plant, controller N-1, kinematics '
                         'N-2, trajectory N-3 (the recorder: normal policy); auto = 50 where permitted (default auto)')
    ap.add_argument('--peer', default=None, metavar='ADDRESS',
                    help='the other side\'s IPv4 address (target and host on two machines): DDS only '
                         'on the link to it, discovery by unicast to both sides')
    ap.add_argument('--keep-going', action='store_true',
                    help='when a node dies early, report it and leave the others running')
    ap.add_argument('--markers', action=argparse.BooleanOptionalAction, default=None,
                    help='host side: run markers_node, the platform as /hexapod/markers (default: in lockstep)')
    ap.add_argument('--foxglove', type=int, nargs='?', const=8765, default=None, metavar='PORT',
                    help='host side: run foxglove_live, a Foxglove WebSocket server on 127.0.0.1:PORT '
                         '(default 8765) with the scene and the leg signals')
    ap.add_argument('--quiet', action='store_true', help='no progress output')
    return ap.parse_args(argv)


def main(argv=None) -> int:
    """The command line; returns the exit status (130 for a Ctrl-C before any node started).

    SIGINT and SIGTERM are only noted until the runner takes them over: a KeyboardInterrupt
    raised in the imports of the scenario check can be lost (CPython ignores an exception
    raised in importlib's module-lock callback; seen: the graph started after a Ctrl-C
    0.3 s into the run), a noted signal cannot."""
    early: list[int] = []
    previous = {s: signal.signal(s, lambda signum, _frame: early.append(signum))
                for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _main(argv, early)
    except KeyboardInterrupt:                # before the handlers above (interpreter start-up)
        print('[graph] interrupted before any node started', file=sys.stderr)
        return 130
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _main(argv, early: list[int]) -> int:
    args = parse_args(argv)
    stream = sys.stderr
    try:
        root = workspace_root()
        options = GraphOptions(pathlib.Path(args.scenario), controller=args.controller, mode=args.mode,
                               duration_s=args.duration, bag=args.bag and args.bag.absolute(), role=args.role,
                               expect_recorder=args.expect_recorder,
                               log_dir=args.log_dir and args.log_dir.absolute(), rt_priority=args.rt_priority,
                               keep_going=args.keep_going, peer=args.peer, markers=args.markers,
                               foxglove_port=args.foxglove)
        options = dataclasses.replace(options, scenario=resolve_scenario(args.scenario))
    except (ValueError, GraphError) as exc:
        print(f'[graph] ERROR: {exc}', file=stream)
        return 2
    try:
        check_scenario(options.scenario)
    except ValueError as exc:
        print(f'[graph] ERROR: {exc}', file=stream)
        return 2
    if early:
        print('[graph] interrupted before any node started', file=stream)
        return 130
    ros2 = shutil.which('ros2')
    tmp = None if options.log_dir else tempfile.mkdtemp(prefix='hexapod-graph-')
    log_dir = options.log_dir or pathlib.Path(tmp)
    try:
        graph_plan = plan(options, root=root, rt_priority=permitted_rt_priority(options, stream))
        commands = [command(n, root, ros2) for n in graph_plan.nodes]
        profile = write_peer_profile(options.peer, log_dir) if options.peer else None
        env = node_environment(root, peer=options.peer, peer_profile=profile)
    except (GraphError, FileNotFoundError, OSError) as exc:
        print(f'[graph] ERROR: {exc}', file=stream)
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        return 2
    if options.bag is not None:
        options.bag.parent.mkdir(parents=True, exist_ok=True)
    progress = graph_plan.ends_when == 'plant' and options.mode == 'lockstep'
    runner = Runner(graph_plan, commands, log_dir=log_dir, env=env, cwd=root,
                    echo=tmp is not None, quiet=args.quiet, keep_going=options.keep_going, stream=stream,
                    progress_label=f'{options.scenario.stem}/{options.controller}' if progress else None)
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, runner.on_signal)
    if early:
        print('[graph] interrupted before any node started', file=stream)
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        return 130
    try:
        try:
            runner.start()
        except OSError as exc:                 # e.g. nice or ros2 not executable
            runner.say(f'[graph] ERROR: cannot start a node: {exc}')
            return 1
        runner.say(f'[graph] scenario {options.scenario.stem}, controller {options.controller}, {options.mode}, '
                   f'role {options.role}, ROS_DOMAIN_ID={env["ROS_DOMAIN_ID"]}'
                   + (f', DDS on the link to {options.peer} ({profile or "ROS_STATIC_PEERS"})' if options.peer else ''))
        status = runner.watch()
    finally:
        runner.stop()
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return status


if __name__ == '__main__':
    raise SystemExit(main())
