"""Whether this machine can hold the realtime graph within the kernel's real-time CPU budget.

The graph's nodes run under SCHED_FIFO. Linux lets real-time tasks use at most
``sched_rt_runtime_us`` of every ``sched_rt_period_us`` on each CPU (950 ms of 1 s by
default); past that it throttles them all for the rest of the period, ~50 ms in which
no sample is taken and no command sent (the watchdog trips, the plant holds its valves).
A machine whose graph needs about that budget throttles it every second, and no timing
figure of the tests means anything there.

:func:`measure` starts the realtime graph as the heaviest of the tests do (NCFS on
paper_sim_nominal, with a recorder, whose readers cost the real-time writers one more
send each per period), waits for the plant's clock, and samples the CPU time of its real-time
processes second by second (``/proc``). Meanwhile a probe on each CPU (pinned, so it
cannot move to another), under SCHED_FIFO 99 above every node, sleeps ``PROBE_SLEEP_S``
at a time and records how late it wakes: nothing of the graph can delay it, but the
kernel's throttling of that CPU's real-time queue holds it as well, for tens of ms.
Where the scheduler's debug file is readable (debugfs mounted, root), its
``rt_throttled`` flags are read every 0.1 s too. The tests marked ``realtime_graph`` skip,
with these figures, when a probe woke more than ``PROBE_LATE_S`` late, a throttled CPU
was seen, or the graph's mean real-time load was above ``RT_LOAD_MAX`` of the budget
(``ncpu * runtime / period``): throttling comes and goes with the load's peaks, so a
few seconds without it do not show that the next minutes will have none. They run
otherwise, and when nothing could be measured (no real-time processes: the kernel then
throttles nothing).
"""
from __future__ import annotations

import os
import pathlib
import re
import subprocess
import sys
import time
from dataclasses import dataclass

from hexapod_testing import REPO
from hexapod_tools.run_logs import watchdog_trips

#: After the plant's clock started: seconds left to settle, then the seconds sampled.
SETTLE_S = 1.0
SAMPLE_S = 8
#: The largest mean real-time load, as a fraction of the budget, that leaves room for the
#: load's peaks: from one run to the next its mean moved by 15 % here (1.66-1.91 cores)
#: and its seconds by 10 %, and the budget holds per CPU, where the load is not split
#: evenly. This machine failed graph tests after a measured run below 87 % of the budget;
#: the earlier machine ran the graph at 83 % and passed 479 of 480 realtime tests (it
#: would skip them now).
RT_LOAD_MAX = 0.8
POLL_S = 0.1
#: A wake-up of the top-priority probe this late means the real-time class was held
#: (throttled, or the whole VM stalled): the controller's reference timeout, 10x this
#: machine's worst wake-up jitter idle (1.4 ms).
PROBE_LATE_S = 0.020
#: The probes' sleep: short beside a throttled stretch (~50 ms), long enough that their
#: wake-ups do not change the load they watch (at 1 ms the graph used 0.2 cores less).
PROBE_SLEEP_S = 0.010
PROBE = r"""
import os, sys, time
try:
    os.sched_setaffinity(0, {int(sys.argv[3])})
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(99))
except OSError:
    print('none'); raise SystemExit
end = time.monotonic() + float(sys.argv[1]); late = []
t = time.monotonic()
while t < end:
    time.sleep(float(sys.argv[4]))
    t_next, t = t + float(sys.argv[4]), time.monotonic()
    late.append(t - t_next)
print(max(late), sum(x > float(sys.argv[2]) for x in late), len(late))
"""
SCHED_DEBUG = pathlib.Path('/sys/kernel/debug/sched/debug')
CLOCK_START = re.compile(r'\[plant_node\]: realtime: all participants present, starting the clock')


def rt_budget_cores() -> float:
    """CPUs' worth of time real-time tasks may use (``inf``: no limit set)."""
    runtime = int(pathlib.Path('/proc/sys/kernel/sched_rt_runtime_us').read_text())
    period = int(pathlib.Path('/proc/sys/kernel/sched_rt_period_us').read_text())
    return float('inf') if runtime < 0 else (os.cpu_count() or 1) * runtime / period


@dataclass(frozen=True)
class Capacity:
    """The realtime graph's real-time CPU use per second (cores) against the budget; ``why``
    says what could not be measured ('' when measured)."""

    per_second_cores: tuple[float, ...]
    budget_cores: float
    why: str = ''
    throttled_polls: int | None = None    # polls that found a CPU throttled (None: not readable)
    polls: int = 0
    probe: tuple[float, int, int] | None = None   # the probes: latest wake (s), wakes over PROBE_LATE_S, wakes
    trips: int = 0                                 # the measured graph's own watchdog trips

    @property
    def holds(self) -> bool:
        if self.why:
            return True
        mean = sum(self.per_second_cores) / len(self.per_second_cores)
        throttled = bool(self.throttled_polls) or bool(self.probe and self.probe[1]) or self.trips > 0
        return mean <= RT_LOAD_MAX * self.budget_cores and not throttled

    @property
    def figures(self) -> str:
        if self.why:
            return f'the real-time load was not measured ({self.why})'
        per_s = ', '.join(f'{c:.2f}' for c in self.per_second_cores)
        seen = ('' if self.probe is None else
                f'; SCHED_FIFO 99 probes, one per CPU, woke up to {1e3 * self.probe[0]:.1f} ms late, '
                f'{self.probe[1]} of {self.probe[2]} wakes over {1e3 * PROBE_LATE_S:.0f} ms')
        seen += f'; the graph\'s watchdog tripped {self.trips} time(s)'
        seen += ('' if self.throttled_polls is None else
                 f'; the kernel throttled them at {self.throttled_polls} of {self.polls} polls')
        return (f'the realtime graph\'s real-time processes used {per_s} cores in consecutive seconds, '
                f'the kernel lets them use {self.budget_cores:.2f} (sched_rt_runtime_us), the tests want at most '
                f'{RT_LOAD_MAX:.0%} of it on average{seen}')

    @property
    def reason(self) -> str:
        """Why the ``realtime_graph`` tests skip."""
        return f'this machine cannot hold the realtime graph: {self.figures} (tests/rt_capacity.py)'


def _rt_pids(domain: str) -> list[int]:
    """The SCHED_FIFO/RR processes started with ``ROS_DOMAIN_ID=domain``."""
    out = []
    for d in pathlib.Path('/proc').iterdir():
        if not d.name.isdigit():
            continue
        try:
            if f'ROS_DOMAIN_ID={domain}'.encode() not in (d / 'environ').read_bytes().split(b'\0'):
                continue
            if os.sched_getscheduler(int(d.name)) in (os.SCHED_FIFO, os.SCHED_RR):
                out.append(int(d.name))
        except OSError:
            continue
    return out


def throttled_cpus() -> int | None:
    """How many CPUs' real-time queues the kernel throttles now (None: no debug file)."""
    try:
        text = SCHED_DEBUG.read_text()
    except OSError:
        return None
    return sum(1 for line in text.splitlines() if line.strip().startswith('.rt_throttled') and
               line.split(':')[1].strip() != '0')


def _cpu_ticks(pids: list[int]) -> int:
    total = 0
    for pid in pids:
        try:
            fields = pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        total += int(fields[11]) + int(fields[12])     # utime, stime
    return total


def measure(env: dict[str, str], log_dir: pathlib.Path) -> Capacity:
    """Run the realtime graph in ``env`` (its own ROS_DOMAIN_ID) and measure it."""
    from hexapod_bringup.graph import end_session

    budget = rt_budget_cores()
    log_dir.mkdir(parents=True, exist_ok=True)
    # with a recorder, as the heaviest gated tests run it (the bag test, the split's host):
    # each of its readers is one more send per period for the real-time writers
    proc = subprocess.Popen(['bash', str(REPO / 'scripts' / 'graph.sh'), '--mode', 'realtime', '--scenario',
                             'paper_sim_nominal', '--controller', 'ncfs', '--quiet', '--log-dir', str(log_dir),
                             '--bag', str(log_dir / 'bag')],
                            env=env, start_new_session=True, stdout=open(log_dir / 'graph.out', 'w'),
                            stderr=subprocess.STDOUT)
    try:
        plant_log = log_dir / 'plant_node.log'
        deadline = time.monotonic() + 120.0
        while not (plant_log.exists() and CLOCK_START.search(plant_log.read_text())):
            if proc.poll() is not None or time.monotonic() > deadline:
                return Capacity((), budget, 'the graph did not start its clock')
            time.sleep(0.2)
        time.sleep(SETTLE_S)
        pids = _rt_pids(env['ROS_DOMAIN_ID'])
        if not pids:
            return Capacity((), budget, 'no real-time processes')
        tick = os.sysconf('SC_CLK_TCK')
        probes = [subprocess.Popen([sys.executable, '-c', PROBE, str(SAMPLE_S), str(PROBE_LATE_S), str(cpu),
                                    str(PROBE_SLEEP_S)],
                                   stdout=subprocess.PIPE, text=True) for cpu in sorted(os.sched_getaffinity(0))]
        per_second, throttled, polls = [], (0 if throttled_cpus() is not None else None), 0
        t0, c0 = time.monotonic(), _cpu_ticks(pids)
        for _ in range(SAMPLE_S):
            end = t0 + 1.0
            while time.monotonic() < end:
                time.sleep(min(POLL_S, max(0.0, end - time.monotonic())))
                if throttled is not None:
                    polls += 1
                    throttled += bool(throttled_cpus())
            t1, c1 = time.monotonic(), _cpu_ticks(pids)
            per_second.append((c1 - c0) / tick / (t1 - t0))
            t0, c0 = t1, c1
        found = [p.communicate(timeout=30)[0].split() for p in probes]
        found = [(float(w[0]), int(w[1]), int(w[2])) for w in found if len(w) == 3]
        seen = (max(f[0] for f in found), sum(f[1] for f in found), sum(f[2] for f in found)) if found else None
        ctrl_log = log_dir / 'controller_node.log'
        trips = len(watchdog_trips(ctrl_log.read_text())) if ctrl_log.exists() else 0
        return Capacity(tuple(per_second), budget, throttled_polls=throttled, polls=polls, probe=seen, trips=trips)
    finally:
        end_session(proc)
