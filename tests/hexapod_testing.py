"""Process helpers for the system tests (importable: pytest.ini puts tests/ on sys.path)."""
from __future__ import annotations

import pathlib
import re
import signal
import subprocess
import sys
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
PYTHON = sys.executable


def installed_executable(package: str, name: str) -> pathlib.Path:
    """Path of a console script as `ros2 run` would find it: install/PKG/lib/PKG/NAME."""
    exe = REPO / 'install' / package / 'lib' / package / name
    if not exe.exists():
        raise FileNotFoundError(f'{exe} not built: run scripts/setup.sh')
    return exe


def start_process(args: list[str], env: dict[str, str], log_path: pathlib.Path) -> subprocess.Popen:
    """Start a child with its output in a log file (read it when a test fails)."""
    log = open(log_path, 'w')
    return subprocess.Popen(args, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def stop_process(proc: subprocess.Popen, timeout_s: float = 10.0) -> int:
    """SIGINT, then SIGKILL after the timeout; return the exit code."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def spin_until(ex, cond, timeout_s: float, what: str, step_s: float = 0.01) -> None:
    """Spin ``ex`` until ``cond()`` is true; AssertionError naming ``what`` after the timeout."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return
        ex.spin_once(timeout_sec=step_s)
    raise AssertionError(f'timed out waiting for {what}')


def spin_for(ex, seconds: float, until=None, step_s: float = 0.01) -> None:
    """Spin ``ex`` for ``seconds``, or less once ``until()`` is true (no error either way)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end and not (until is not None and until()):
        ex.spin_once(timeout_sec=step_s)


STEP_TOPICS = ['/hexapod/setpoint', '/hexapod/leg_reference', '/hexapod/leg_state',
               '/hexapod/plant/truth', '/hexapod/valve_command', '/hexapod/controller/status']


def bag_sequences(bag) -> dict[str, list[int]]:
    """The ``sequence`` of every message on each per-step topic of a bag, in bag order."""
    from rosbags.highlevel import AnyReader

    from hexapod_ros.typestore import hexapod_typestore

    out = {t: [] for t in STEP_TOPICS}
    with AnyReader([bag], default_typestore=hexapod_typestore()) as reader:
        conns = [c for c in reader.connections if c.topic in out]
        for conn, _, raw in reader.messages(connections=conns):
            out[conn.topic].append(int(reader.deserialize(raw, conn.msgtype).sequence))
    return out


def run_graph(args: list[str], env: dict[str, str], log_dir: pathlib.Path,
              timeout_s: float = 600.0) -> tuple[subprocess.CompletedProcess, str]:
    """Run ``scripts/graph.sh ARGS --log-dir LOG_DIR`` to its end; returns the completed
    process and the tail of every node's log (for assertion messages)."""
    run = subprocess.run(['bash', str(REPO / 'scripts' / 'graph.sh'), *args, '--log-dir', str(log_dir)],
                         env=env, capture_output=True, text=True, timeout=timeout_s)
    logs = '\n'.join(f'--- {p.name}\n{p.read_text()[-3000:]}' for p in sorted(log_dir.glob('*.log')))
    return run, logs


def graph_lines(out: str) -> dict[str, tuple[int, str]]:
    """executable -> (pid, the command line) from the runner's '[graph] NAME (pid N): LINE'."""
    return {m[1]: (int(m[2]), m[3]) for m in re.finditer(r'^\[graph\] (\w+) \(pid (\d+)\): (.*)$', out, re.M)}


def sine_leg_reference(geom, t_s: float):
    """A LegReference at ``t_s`` (s) of a smooth pose motion about the neutral pose: each
    axis a 0.5 Hz sine of 20-30 mm (rad) with its own phase; exact leg derivatives."""
    import numpy as np

    import hexapod_kinematics as hk
    from hexapod_control import LegReference

    w, ph = 2 * np.pi * 0.5, np.arange(6)
    A = np.array([0.02, 0.02, 0.03, 0.02, 0.02, 0.02])
    X = geom.neutral_pose + A * np.sin(w * t_s + ph)
    q, qd, qdd, qddd = hk.leg_derivatives(geom, X, A * w * np.cos(w * t_s + ph),
                                          -A * w * w * np.sin(w * t_s + ph), -A * w ** 3 * np.cos(w * t_s + ph))
    return LegReference(q - geom.q0_m, qd, qdd, qddd)


#: The controller's period (s) and the realtime tests' bounds, from what the design holds
#: (docs/REALTIME.md, "What the realtime tests assert"): the plant's clock keeps 500 Hz,
#: a sample lost to a stall is caught up, not stepped, so the controller's step rate is
#: within 2 % of it; away from the safe state the realtime loop is the lockstep loop
#: delayed by the transport, which the delay compensation takes back, so its error is
#: that of the lockstep run over the same steps within a factor of 5.
PERIOD_S = 0.002
RATE_TOLERANCE = 0.02
ERROR_VS_LOCKSTEP_MAX = 5.0
#: After a safe state the controller re-enters along a path that closes the gap at
#: 0.02 m/s and matches the reference's velocity (at most 0.113 m/s on the paper's
#: trajectories) within 0.5 m/s^2 and 50 m/s^3: 5.81 x 0.113 / 0.5 = 1.3 s
#: (hexapod_control.reentry); then the law settles on its sliding surface (lambda =
#: 20 1/s: 0.2 s). Samples closer than this after a safe one are not the loop's own.
SETTLE_S = 2.0


def settled(sequences, safe, settle_s: float = SETTLE_S, period_s: float = PERIOD_S,
            gaps_may_hide_safe: bool = True):
    """Mask of the samples at least ``settle_s`` after every safe-state sample and, unless
    ``gaps_may_hide_safe`` is false, every gap in ``sequences`` (a safe episode the
    listener may not have received).

    Parameters
    ----------
    sequences : (n,) ints, increasing
        The steps' sequences (the LegState each answered).
    safe : (n,) bools
        Whether each step was the safe output.
    gaps_may_hide_safe : bool
        False when the controller's own count of safe steps over the window shows the
        listener received every one (then a gap is only a status it dropped).
    """
    import numpy as np

    seq = np.asarray(sequences, dtype=np.int64)
    far_back = -(1 << 40)
    bad = np.where(np.asarray(safe, dtype=bool), seq, far_back)       # the last bad step at each
    if gaps_may_hide_safe:
        bad[1:] = np.maximum(bad[1:], np.where(np.diff(seq) > 1, seq[1:] - 1, far_back))   # a missed one
    last_bad = np.maximum.accumulate(bad)
    return seq - last_bad >= round(settle_s / period_s)


def error_vs_lockstep(sequences, error_m, offline) -> tuple[float, float, float]:
    """``(realtime max, lockstep max, ratio)``: the largest |leg error| (m) of the realtime
    steps ``sequences`` (their rows ``error_m``, (n, 6)) against the offline run's (the
    lockstep graph's, to 1e-9 m) over the same steps."""
    import numpy as np

    seq = np.asarray(sequences, dtype=np.int64)
    offline_err = np.abs(offline.stroke_measured_m - offline.stroke_desired_m)
    rows = np.rint((seq * PERIOD_S - offline.t_s[0]) / PERIOD_S).astype(np.int64)
    if rows.max() >= len(offline_err):
        raise ValueError(f'the offline run ends before step {int(seq.max())}')
    rt, lk = float(np.abs(np.asarray(error_m)).max()), float(offline_err[rows].max())
    return rt, lk, rt / lk
