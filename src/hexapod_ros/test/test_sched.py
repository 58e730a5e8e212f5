"""hexapod_ros.sched: the --sched-fifo option, and entering SCHED_FIFO on every thread
(read back from /proc)."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from hexapod_ros.sched import fifo_priority, thread_policies


@pytest.mark.parametrize('argv, n', [
    (['plant_node'], 0),
    (['plant_node', '--sched-fifo', '50', '--ros-args', '-p', 'a:=1'], 50),
    (['x', '--sched-fifo', '1'], 1),
    (['x', '--sched-fifo', '99'], 99),
    (['x', '--ros-args', '-p', 'a:=1', '--sched-fifo', '50'], 0),   # inside --ros-args: not ours
])
def test_the_priority_comes_from_the_option_before_the_ros_arguments(argv, n):
    assert fifo_priority(argv) == n


@pytest.mark.parametrize('value', ['0', '100', 'high', '-3', None])
def test_a_priority_out_of_range_is_refused_naming_the_option(value):
    with pytest.raises(ValueError, match='--sched-fifo must be an integer in 1..99'):
        fifo_priority(['x', '--sched-fifo'] + ([] if value is None else [value]))


CHILD = """
import sys, threading, time
from hexapod_ros.sched import enter_fifo
go = threading.Event()
workers = [threading.Thread(target=go.wait) for _ in range(3)]
for w in workers:
    w.start()
print('before', flush=True)
sys.stdin.readline()
n = enter_fifo(int(sys.argv[1]))
late = threading.Thread(target=go.wait)
late.start()
print('entered', n, flush=True)
sys.stdin.readline()
go.set()
"""


def test_every_thread_enters_the_policy_and_a_later_one_inherits_it():
    """A child with three waiting threads: all four at the normal policy before, at FIFO 7
    after, and a thread started afterwards too."""
    child = subprocess.Popen([sys.executable, '-c', CHILD, '7'], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             text=True, env=os.environ)
    try:
        assert child.stdout.readline() == 'before\n'
        assert thread_policies(child.pid) == [(0, 0)] * 4
        child.stdin.write('\n')
        child.stdin.flush()
        line = child.stdout.readline().split()
        if not line:
            pytest.skip(f'SCHED_FIFO not permitted here: {child.communicate()[1]!r}')
        assert line == ['entered', '4']
        assert thread_policies(child.pid) == [(1, 7)] * 5
        child.stdin.write('\n')
        child.stdin.flush()
        assert child.wait(timeout=10) == 0
    finally:
        if child.poll() is None:
            child.kill()


def test_where_the_policy_is_not_permitted_it_is_refused():
    """An unprivileged child (uid 65534 without CAP_SYS_NICE, RLIMIT_RTPRIO 0) gets a
    PermissionError; run as root only (to drop to it)."""
    if os.geteuid() != 0:
        pytest.skip('needs root to start a child without the capability')
    code = ('import resource, os\nfrom hexapod_ros.sched import enter_fifo\n'
            'resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0)); os.setuid(65534)\n'
            'try:\n    enter_fifo(5)\nexcept PermissionError:\n    print("refused")\n')
    run = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=30)
    assert run.stdout.strip() == 'refused', run.stderr
