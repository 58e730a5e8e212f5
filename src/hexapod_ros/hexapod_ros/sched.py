"""SCHED_FIFO for a node process once it is ready (Linux; no rclpy).

A realtime node gets ``--sched-fifo N`` on its command line (before ``--ros-args``) and
enters the policy itself, on every thread it has, after its start-up (imports, compiled
kernels, node and DDS participant built), just before it spins. Started under
``chrt -f N`` instead, its whole start-up would run at that priority, and a node
restarted into a running graph (1-3 s of CPU on this machine kind) would starve every
process of the normal policy meanwhile: the recorder, a test's listener, an operator's
``ros2 topic echo``.
"""
from __future__ import annotations

import os

#: The option naming the priority (1..99), outside the ``--ros-args`` section.
OPTION = '--sched-fifo'


def fifo_priority(argv) -> int:
    """The priority after ``--sched-fifo`` in ``argv`` before any ``--ros-args`` (0: none);
    ``ValueError`` naming the option when it is not an integer in 1..99."""
    args = list(argv)
    if '--ros-args' in args:
        args = args[:args.index('--ros-args')]
    if OPTION not in args:
        return 0
    i = args.index(OPTION)
    value = args[i + 1] if i + 1 < len(args) else ''
    try:
        n = int(value)
    except ValueError:
        n = 0
    lo, hi = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
    if not lo <= n <= hi:
        raise ValueError(f'{OPTION} must be an integer in {lo}..{hi}, got {value!r}')
    return n


def enter_fifo(priority: int) -> int:
    """Put every thread of this process under SCHED_FIFO at ``priority``; returns how many.
    Threads created later inherit it. ``PermissionError`` where the policy is not permitted
    (no CAP_SYS_NICE, no rtprio limit); a thread that ended meanwhile is skipped."""
    param = os.sched_param(priority)
    n = 0
    for tid in sorted(int(t) for t in os.listdir('/proc/self/task')):
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
        except ProcessLookupError:
            continue
        n += 1
    return n


def thread_policies(pid: int | str = 'self') -> list[tuple[int, int]]:
    """``(policy, rt_priority)`` of each thread of process ``pid`` from ``/proc`` (policy
    0: the normal one, 1: SCHED_FIFO; fields 41 and 40 of ``stat``)."""
    out = []
    for tid in sorted(os.listdir(f'/proc/{pid}/task'), key=int):
        try:
            with open(f'/proc/{pid}/task/{tid}/stat') as f:
                fields = f.read().rsplit(')', 1)[1].split()
        except FileNotFoundError:     # the thread ended meanwhile
            continue
        out.append((int(fields[38]), int(fields[37])))
    return out
