"""The node ``main()`` skeleton shared by every console script.

Jazzy's ``rclpy.init()`` is not a context manager (that arrived in Kilted), so this is
the try/finally form of ros2/examples' minimal nodes: init, build, spin, and on
SIGINT, SIGTERM or an external shutdown (ExternalShutdownException) destroy the node and
shut down cleanly. The first SIGINT/SIGTERM only ends the spin loop
(:class:`hexapod_ros.stop.StopSignal`; rclpy's own handlers are off, they would shut the
context down at once): the node's ``run_end`` (:class:`hexapod_ros.run_end.RunEnd`),
if it has one, then finishes with the context valid (its published counts, its last
samples acknowledged); a second signal abandons it.

The executor is rclpy.experimental.EventsExecutor: measured on this machine kind it
keeps a 500 Hz timer tighter than SingleThreadedExecutor (scripts/bench.sh graph).

Before spinning, the objects alive after start-up are frozen out of the garbage
collector (:func:`freeze_startup_objects`): a node holds ~30-45 thousand of them
(rclpy, numpy, scipy, the message modules), and a full collection walking them all took
4-8 ms here, triggered every second or so by the messages a 500 Hz node allocates: in
the plant that is 3-4 missed periods (the controller's watchdog, at 3 periods, tripped
on "no fresh leg_state for 7.1 ms" about once a second in loaded runs), in the
reference path a stale reference.  Frozen, a full collection walks only what was
allocated since (0.3 ms measured with 5000 new containers).
"""
from __future__ import annotations

import gc
import os
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from hexapod_ros.run_end import INTERRUPT_ACK_TIMEOUT_S
from hexapod_ros.sched import enter_fifo, fifo_priority
from hexapod_ros.stop import StopSignal


def make_executor(kind: str = 'events'):
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if kind == 'single':
        return SingleThreadedExecutor()
    raise ValueError(f'executor {kind!r}: must be events or single')


def spin_until_shutdown(ex, context=None, stop: StopSignal | None = None) -> None:
    """Spin until the context shuts down, or ``stop`` has a signal.

    ``EventsExecutor.spin()`` of rclpy 7.1 does not return when a signal shuts the
    context down (it keeps a core busy instead; seen here with SIGINT and SIGTERM),
    while ``spin_once`` does raise ExternalShutdownException then; so loop on it.
    The timeout only bounds how long a shutdown goes unnoticed, not the latency of
    callbacks, which run as soon as their events arrive.
    """
    while rclpy.ok(context=context) and (stop is None or stop.signum is None):
        try:
            ex.spin_once(timeout_sec=0.1)
        except ExternalShutdownException:
            raise
        except Exception:
            # A callback that was already running when a signal shut the context down
            # fails to publish ("publisher's context is invalid"): that is the shutdown,
            # not an error. Anything raised while the context is alive is a real bug.
            if rclpy.ok(context=context):
                raise
            return


def freeze_startup_objects() -> int:
    """Collect once, then move every object still alive into the collector's permanent
    generation (``gc.freeze``), so later collections do not walk them; returns how many
    were frozen.  Call after the node is built, before it starts its loop."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def process_age_s() -> float:
    """Seconds since this process started (Linux /proc; 10 ms resolution), NaN elsewhere."""
    try:
        with open('/proc/self/stat') as f:
            start_ticks = float(f.read().rsplit(')', 1)[1].split()[19])
        with open('/proc/uptime') as f:
            uptime_s = float(f.read().split()[0])
        return uptime_s - start_ticks / os.sysconf('SC_CLK_TCK')
    except (OSError, ValueError, IndexError):
        return float('nan')


def _compiled_kernels():
    """Compiled signatures per kernel (``hexapod_kinematics.jit.compiled_signatures``) if this
    process uses the compiled kernels, else None; read without importing them."""
    jit = sys.modules.get('hexapod_kinematics.jit')
    return None if jit is None else jit.compiled_signatures()


def run(node_factory, args=None, executor: str = 'events', warm_up=None, spin=None,
        build_errors: tuple = (ValueError,), error_code: int = 1) -> int:
    """Init rclpy, run ``warm_up()``, build the node with ``node_factory()``, spin until shut down.

    ``warm_up`` (the node's packages' ``warmup.warm_up``) compiles or loads and runs the
    compiled kernels once, so none is compiled inside the node's loop; the node logs
    ``ready`` with its start-up time before it spins, and with ``--sched-fifo N`` among the
    arguments enters SCHED_FIFO at N then (:mod:`hexapod_ros.sched`; refused: a warning,
    the normal policy); after a SIGINT/SIGTERM it calls the
    node's ``run_end.finish()`` if it has one (waiting at most ``INTERRUPT_ACK_TIMEOUT_S``
    for its readers). ``spin(executor, node, stop)``, when given, replaces the spin and the
    run end (the recorder drains its queues instead). Returns the process exit code: 0 on
    a clean stop, ``error_code`` if the executor name is unknown or the node could not be
    built (one of ``build_errors``; its error is printed, not a traceback: bad parameters
    are a user error).
    """
    argv = args if args is not None else sys.argv
    try:
        fifo = fifo_priority(argv)
    except ValueError as exc:
        print(f'[hexapod] cannot start: {exc}', file=sys.stderr)
        return 1
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # rcl's parse errors are RCLError, not a ValueError subclass
        print(f'[hexapod] cannot start: invalid ROS arguments ({exc}); '
              'check the --ros-args part of the command line', file=sys.stderr)
        return 1
    stop = StopSignal()
    stop.install()
    node = None
    kernels_at_start = None
    code = 0
    try:
        try:
            ex = make_executor(executor)
        except ValueError as exc:
            print(f'[hexapod] cannot start: HEXAPOD_EXECUTOR: {exc}', file=sys.stderr)
            return error_code
        t0 = time.perf_counter()
        if warm_up is not None:
            warm_up()
        kernels_s = time.perf_counter() - t0
        try:
            node = node_factory()
        except build_errors as exc:
            print(f'[hexapod] cannot start: {exc}', file=sys.stderr)
            return error_code
        ex.add_node(node)
        freeze_startup_objects()
        kernels_at_start = _compiled_kernels()
        node.get_logger().info(f'ready: {process_age_s():.2f} s after process start '
                               f'(compiled kernels {kernels_s:.2f} s)')
        if fifo:
            try:
                node.get_logger().info(f'SCHED_FIFO {fifo} on its {enter_fifo(fifo)} threads')
            except PermissionError as exc:
                node.get_logger().warning(f'SCHED_FIFO {fifo} refused ({exc}): the normal policy')
        if spin is not None:
            spin(ex, node, stop)
        else:
            spin_until_shutdown(ex, stop=stop)
            run_end = getattr(node, 'run_end', None)
            if run_end is not None and stop.signum is not None and rclpy.ok():
                run_end.finish(INTERRUPT_ACK_TIMEOUT_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None and kernels_at_start is not None:
            late = {k: n for k, n in _compiled_kernels().items() if n != kernels_at_start.get(k, 0)}
            if late:   # a kernel compiled or loaded inside the loop: a gap in it
                node.get_logger().warning(f'kernels compiled after start-up (missing from warm_up): {late}')
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code
