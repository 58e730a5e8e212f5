"""System tests of the graph's bring-up (hexapod_bringup.graph through scripts/graph.sh).

A malformed scenario or option stops it before any node starts (exit status 2, the file
and the field named); a node that dies early is named with its exit status and the end
of its log, and the others are ended (or, with --keep-going, left running until the
runner is stopped); a short lockstep run ends with status 0 and, without a terminal,
one progress line per 10 %.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import time

import pytest

from hexapod_testing import REPO, graph_lines

pytestmark = [pytest.mark.dds, pytest.mark.system]

GRAPH = ['bash', str(REPO / 'scripts' / 'graph.sh')]
#: a lockstep graph's nodes without a bag (markers_node: the lockstep default, hexapod_bringup.plan)
NODES = ('plant_node', 'kinematics_node', 'controller_node', 'trajectory_node', 'markers_node')


def _scenario(tmp_path, edit):
    """paper_sim.yaml with ``edit(dict)`` applied, written to tmp_path/bad.yaml."""
    import yaml

    sc = yaml.safe_load((REPO / 'config' / 'scenarios' / 'paper_sim.yaml').read_text())
    edit(sc)
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(sc))
    return path


def _alive(pid: int) -> bool:
    """The process exists and is not a zombie."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except FileNotFoundError:
        return False


def _pids(out: str) -> dict[str, int]:
    """executable -> pid from the runner's lines."""
    return {name: pid for name, (pid, _) in graph_lines(out).items()}


def _wait_for(cond, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return
        time.sleep(0.2)
    raise AssertionError(f'timed out waiting for {what}')


@pytest.mark.parametrize('case, edit, needle', [
    ('unknown key', lambda sc: sc.update(warp_drive=1), 'warp_drive: unknown key'),
    ('wrong type', lambda sc: sc.update(seed='zero'), "seed: must be an integer >= 0, got 'zero'"),
    ('negative duration', lambda sc: sc.update(duration_s=-5.0), 'duration_s: must be > 0, got -5.0'),
    ('unknown controller', lambda sc: sc['controllers'].update(lqr={'law': 'lqr'}),
     "controllers.lqr.law: must be one of ncfs, ncfo, pid, got 'lqr'"),
])
def test_malformed_scenario_fails_before_any_node(case, edit, needle, ros_env, tmp_path):
    path = _scenario(tmp_path, edit)
    logs = tmp_path / 'logs'
    run = subprocess.run([*GRAPH, '--scenario', str(path), '--duration', '1', '--log-dir', str(logs)],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, run.stderr
    assert f'[graph] ERROR: {path}: {needle}' in run.stderr, run.stderr
    assert not logs.exists() and _pids(run.stderr) == {}, f'a node was started ({case}):\n{run.stderr}'


@pytest.mark.parametrize('args, needle', [
    (['--scenario', '/nonexistent/missing.yaml'], "/nonexistent/missing.yaml: no such file"),
    (['--rt-priority', '2'], '--rt-priority must be auto, off or 3..99, got 2'),
    (['--peer', 'host-b'], "--peer must be the other side's IPv4 address, got 'host-b'"),
    (['--peer', '127.0.0.1'], "--peer must be the unicast address of another machine, got '127.0.0.1'"),
])
def test_missing_scenario_or_bad_option_fails_before_any_node(args, needle, ros_env, tmp_path):
    logs = tmp_path / 'logs'
    run = subprocess.run([*GRAPH, *args, '--log-dir', str(logs)], env=ros_env, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 2 and f'[graph] ERROR: {needle}' in run.stderr, run.stderr
    assert not logs.exists() and _pids(run.stderr) == {}


def _start_graph(args, env, tmp_path):
    out = tmp_path / 'graph.out'
    proc = subprocess.Popen([*GRAPH, *args], env=env, stdout=open(out, 'w'), stderr=subprocess.STDOUT,
                            start_new_session=True)
    return proc, out


def _end(proc) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


@pytest.mark.parametrize('keep_going', [False, True], ids=['ends_the_rest', 'keep_going'])
def test_a_killed_node_is_reported(keep_going, ros_env, tmp_path):
    logs = tmp_path / 'logs'
    proc, out = _start_graph(['--mode', 'lockstep', '--log-dir', str(logs)]
                             + (['--keep-going'] if keep_going else []), ros_env, tmp_path)
    try:
        # the lockstep loop running: every node up and matched
        _wait_for(lambda: (logs / 'plant_node.log').exists()
                  and 'publishing step 0' in (logs / 'plant_node.log').read_text(), 120, 'step 0')
        pids = _pids(out.read_text())
        assert set(pids) == set(NODES), out.read_text()
        os.kill(pids['kinematics_node'], signal.SIGKILL)
        if keep_going:
            _wait_for(lambda: 'the other nodes keep running' in out.read_text(), 30, 'the report')
            time.sleep(1.0)
            assert proc.poll() is None, out.read_text()
            assert all(_alive(pids[n]) for n in NODES if n != 'kinematics_node'), out.read_text()
            os.killpg(proc.pid, signal.SIGINT)           # as a terminal's Ctrl-C
        proc.wait(timeout=60)
    finally:
        _end(proc)
    text = out.read_text()
    assert proc.returncode == 1, text
    assert '[graph] ERROR: kinematics_node exited early with status -9 (killed by SIGKILL)' in text, text
    tail = [ln for ln in text.splitlines() if ln.startswith('[graph]   | ')]
    assert tail and all('[kinematics_node]' in ln for ln in tail if '] [' in ln), text
    assert 'ready' in '\n'.join(tail), text      # the log's last lines, its start-up among them
    left = [n for n in NODES if _alive(pids[n])]
    assert left == [], f'still running after the runner ended: {left}\n{text}'


def test_a_node_exiting_with_a_reason_is_reported(ros_env, tmp_path):
    # valid for the scenario check, but the controller has no 'pid' variant to start with
    path = _scenario(tmp_path, lambda sc: sc.update(controllers={'ncfs': {'law': 'ncfs'}}))
    proc, out = _start_graph(['--mode', 'lockstep', '--scenario', str(path), '--controller', 'pid',
                              '--duration', '1', '--log-dir', str(tmp_path / 'logs')], ros_env, tmp_path)
    try:
        proc.wait(timeout=120)
    finally:
        _end(proc)
    text = out.read_text()
    pids = _pids(text)
    assert proc.returncode == 1, text
    assert '[graph] ERROR: controller_node exited early with status 1; the last ' in text, text
    assert re.search(r"^\[graph\]   \| .*controllers: no variant 'pid' \(have \['ncfs'\]\)", text, re.M), text
    assert [n for n in NODES if _alive(pids[n])] == [], text


@pytest.mark.parametrize('quiet', [False, True], ids=['progress', 'quiet'])
def test_short_lockstep_run_shows_progress(quiet, ros_env, tmp_path):
    # no --log-dir: the nodes' lines come on the runner's stderr, the plant's progress lines as progress
    run = subprocess.run([*GRAPH, '--mode', 'lockstep', '--role', 'all', '--duration', '1']
                         + (['--quiet'] if quiet else []), env=ros_env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-4000:]
    assert '[graph] run finished' in run.stderr
    assert '[plant_node]: lockstep: all participants present, publishing step 0' in run.stderr
    assert 'progress: t =' not in run.stderr
    lines = [ln for ln in run.stderr.splitlines() if ln.startswith('paper_sim/ncfs: ')]
    if quiet:
        assert lines == [], run.stderr[-4000:]
        return
    assert [int(ln.split()[1]) for ln in lines] == list(range(10, 101, 10)), run.stderr[-4000:]
    assert lines[-1].startswith('paper_sim/ncfs: 100 % (1.0 of 1.0 sim s, ') and 'sim s per wall s' in lines[-1]


def test_a_printed_command_line_starts_its_node(ros_env, tmp_path):
    """The line printed for a node, pasted into a shell, starts that node (quoted lists,
    the environment the runner gave it)."""
    proc, out = _start_graph(['--mode', 'lockstep', '--log-dir', str(tmp_path / 'logs')], ros_env, tmp_path)
    try:
        _wait_for(lambda: set(graph_lines(out.read_text())) == set(NODES), 60, 'the five command lines')
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=30)
    finally:
        _end(proc)
    line = graph_lines(out.read_text())['kinematics_node'][1]
    assert "['" in line or '"' in line, line          # its list parameters are quoted
    pasted = subprocess.Popen(['bash', '-c', f'source {REPO}/scripts/env.sh; exec {line}'], env=ros_env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              start_new_session=True)
    try:
        _wait_for(lambda: pasted.poll() is not None or 'ready' in _read_nonblocking(pasted), 60, 'ready')
        assert pasted.poll() is None, _read_nonblocking(pasted)
        os.killpg(pasted.pid, signal.SIGINT)
        assert pasted.wait(timeout=30) == 0, _read_nonblocking(pasted)
    finally:
        _end(pasted)


_READ: dict[int, str] = {}


def _read_nonblocking(p) -> str:
    """What ``p`` wrote so far (its stdout pipe read without blocking)."""
    import fcntl
    fd = p.stdout.fileno()
    fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) | os.O_NONBLOCK)
    try:
        _READ[p.pid] = _READ.get(p.pid, '') + (p.stdout.read() or '')
    except (BlockingIOError, TypeError):
        pass
    return _READ.get(p.pid, '')


#: Ctrl-C to the end of the graph, every node included (issue 15: 3 s in every phase); each
#: node waits at most hexapod_ros.run_end.INTERRUPT_ACK_TIMEOUT_S (0.5 s) for its readers;
#: a timing bound, so the test runs in the realtime phase, alone.
CTRL_C_BOUND_S = 3.0


@pytest.mark.realtime
@pytest.mark.parametrize('phase', ['checking', 'starting', 'gates', 'running'])
def test_ctrl_c_ends_the_graph_in_every_phase(phase, ros_env, tmp_path):
    """A terminal's Ctrl-C (SIGINT to the process group) while the scenario is checked,
    while the nodes start, while they wait at the start gates, or while the loop runs:
    status 130 within CTRL_C_BOUND_S, no node left."""
    logs = tmp_path / 'logs'
    # the target side alone waits at its gates for a host that never comes
    role = ['--role', 'target'] if phase == 'gates' else []
    proc, out = _start_graph(['--mode', 'lockstep', '--log-dir', str(logs)] + role, ros_env, tmp_path)
    plant_log = logs / 'plant_node.log'
    try:
        if phase == 'checking':
            time.sleep(0.3)
        elif phase == 'starting':
            _wait_for(lambda: graph_lines(out.read_text()), 60, 'the first node')
        elif phase == 'gates':
            _wait_for(lambda: plant_log.exists() and 'start gate waiting' in plant_log.read_text(), 60, 'the gate')
            time.sleep(1.0)
        else:
            _wait_for(lambda: plant_log.exists() and 'publishing step 0' in plant_log.read_text(), 60, 'step 0')
        pids = _pids(out.read_text())
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=30)
        took_s = time.monotonic() - t0
    finally:
        _end(proc)
    text = out.read_text()
    print(f'{phase}: {len(pids)} node(s) started, the graph ended {took_s:.2f} s after Ctrl-C')
    # 130: the runner's own exit; -SIGINT: the Ctrl-C came while the interpreter was still
    # compiling the runner (no .pyc where PYTHONDONTWRITEBYTECODE is set), before any of its
    # code ran, and it ended as an unhandled KeyboardInterrupt does: a shell shows 130 for both
    assert proc.returncode in (130, -signal.SIGINT), text
    assert took_s < CTRL_C_BOUND_S, text
    assert 'killing' not in text, text
    assert [n for n, pid in _pids(text).items() if _alive(pid)] == [], text
