"""Dask distributed against Ray on the study's task; prints ONE JSON line (engine -> figures).

Not in ``scripts/bench.sh``'s list and Ray is not a project dependency: this measures the
choice written in docs/DESIGN.md (Robustness studies: Engine choice; the lines of its
runs in docs/bench/engines.json). The task is the one
``hexapod_tools.bench_study`` times (``run_task`` on the same study: ``--runs`` runs of
``--duration`` s of paper_sim_nominal, NCFS and PID, the smoke study's uncertain plant),
and the figures have its definitions, per engine, with 1 and 2 single-threaded worker
processes on this machine:

* ``bare_run_s``: the same runs called in this process (warm), per run, measured just
  before the engine's phase; ``overhead_per_task_ms`` = wall per task on 1 worker minus
  that; ``runs_per_s_1_worker``/``_2_workers`` and ``scaling`` (2 over 1), the workers
  warmed first (each ran both controllers once). The timed tasks are ``run_task`` timed
  inside the worker (``task_s_1_worker``, per run), so that
  ``engine_gap_per_task_ms`` = wall per task on 1 worker minus the task's own time in
  the same window: the engine's cost without the drift of a shared machine between the
  bare phase and the engine's (submitted and collected by one loop for both engines,
  the one of ``study_run.execute``).
* ``init_s_*``: ``start_client`` + ``wait_for_workers`` (Dask, as bench_study's
  ``startup_s``) or ``ray.init`` returning; ``startup_s_*``: from the same start until a
  first (trivial) task has returned to the driver.
* ``processes_*``/``rss_mb_*``: the processes the engine started under this one (and
  their resident memory, shared pages counted in each) once the workers are warm;
  ``process_names_2_workers``.
* ``worker_death`` (2 workers, ``--death-runs`` runs of ``--death-duration`` s, retries
  2): when the first result arrives, SIGKILL the OS process of another worker that is
  running a task. Each task logs its starts and ends to files (per process), so the
  figures are counted, not taken from the engine: ``rows_once`` (the driver got exactly
  one row per task, all ``ok``), ``executions`` and ``retries`` (task starts, and starts
  beyond one per task), ``completed_in_task_max`` (the most times one task ran to its
  end) and ``tasks_completed_twice`` (tasks that ran to their end more than once: a
  result lost with the worker that held it, run again), ``killed_task_executions``,
  ``killed_task_done_s`` (kill to the killed task's row at the driver),
  ``replacement_task_s`` (kill to the first task start in a process that did not exist
  at the kill: a new worker; None if none ran a task in the trial), ``wall_s`` of the
  trial.

Usage (``--engines dask,ray`` in that order by default; an engine that does not import is
skipped with a message on stderr and ``{"skipped": ...}`` in the line; one that fails,
e.g. a Ray node that times out starting on a loaded machine, is ``{"error": ...}``)::

    python scripts/compare_engines.py [--engines dask,ray] [--runs 8] [--duration 1]
                                      [--death-runs 16] [--death-duration 3] [--task run|sleep]

Ray is not in the project's venv. A separate venv for it, from the project's Python, with
the project's pins for everything they cover::

    /work/main/.venv/bin/python -m venv /tmp/rayvenv     # any CPython 3.11 venv
    /tmp/rayvenv/bin/pip install -c constraints.txt numpy scipy numba pyyaml dask distributed
    /tmp/rayvenv/bin/pip install -c constraints.txt ray==2.61.0
    /tmp/rayvenv/bin/python scripts/compare_engines.py

The script puts ``src/*`` on ``sys.path`` and on ``PYTHONPATH`` (for the workers) itself;
no ROS is needed (the offline simulator).
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import pathlib
import platform
import signal
import sys
import tempfile
import threading
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
_PKGS = ("hexapod_tools", "hexapod_control", "hexapod_plant", "hexapod_kinematics")


def _paths() -> None:
    """The project's packages importable here and in the workers (which inherit the env)."""
    paths = [str(ROOT / "src" / p) for p in _PKGS]
    for p in reversed(paths):
        if p not in sys.path:
            sys.path.insert(0, p)
    old = os.environ.get("PYTHONPATH", "")
    os.environ["PYTHONPATH"] = os.pathsep.join(paths + ([old] if old else []))
    os.environ.setdefault("HEXAPOD_CONFIG_DIR", str(ROOT / "config"))


# --------------------------------------------------------------------------- tasks
def _ping() -> int:
    return os.getpid()


def _sleep_task(spec) -> dict:
    """A trivial stand-in for ``run_task`` (``--task sleep``: the script's own test): 20 ms."""
    time.sleep(0.02)
    return {"sample_index": spec["sample_index"], "controller": spec["controller"], "status": "ok",
            "worker": f"{platform.node()}:{os.getpid()}"}


def _timed_task(spec, task):
    """``task(spec)``'s row with ``task_s``: its wall time inside the worker."""
    t0 = time.perf_counter()
    row = task(spec)
    row["task_s"] = time.perf_counter() - t0
    return row


def _key(spec) -> str:
    return f"{spec['sample_index']}-{spec['controller']}"


def _logged_task(spec, log_dir, task):
    """``task(spec)`` with a line ``start KEY T`` before and ``done KEY T`` after, in this
    process's own log file (appends of one process: no interleaving)."""
    path = os.path.join(log_dir, f"{os.getpid()}.log")
    with open(path, "a") as fh:
        fh.write(f"start {_key(spec)} {time.time():.6f}\n")
    row = task(spec)
    with open(path, "a") as fh:
        fh.write(f"done {_key(spec)} {time.time():.6f}\n")
    return row


def _read_logs(log_dir):
    """[(event, key, t, pid)] of every task log in ``log_dir``."""
    out = []
    for path in glob.glob(os.path.join(log_dir, "*.log")):
        pid = int(os.path.basename(path).split(".")[0])
        with open(path) as fh:
            for line in fh:
                parts = line.split()
                if len(parts) == 3:
                    out.append((parts[0], parts[1], float(parts[2]), pid))
    return out


def _failed_row(spec, exc) -> dict:
    """The row of a task the engine gave up on (as study_run.execute writes it)."""
    return {"sample_index": spec["sample_index"], "controller": spec["controller"], "status": "failed",
            "worker": "engine:0", "error": f"engine: {type(exc).__name__}: {exc}"[:2000]}


def _busy_pids(log_dir) -> dict[int, str]:
    """pid -> key of the processes whose last logged event is a start (running a task)."""
    last: dict[int, tuple[float, str, str]] = {}
    for ev, key, t, pid in _read_logs(log_dir):
        if pid not in last or t >= last[pid][0]:
            last[pid] = (t, ev, key)
    return {pid: key for pid, (t, ev, key) in last.items() if ev == "start"}


def _tree(pid: int):
    import psutil
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.Error:
        return []


def _names(procs) -> dict[str, int]:
    """name -> count of ``procs`` (what the engine runs beside the workers)."""
    import psutil
    out: dict[str, int] = {}
    for p in procs:
        try:
            n = p.name()
        except psutil.Error:
            continue
        out[n] = out.get(n, 0) + 1
    return dict(sorted(out.items()))


def _tree_rss_mb(procs) -> float:
    import psutil
    total = 0
    for p in procs:
        try:
            total += p.memory_info().rss
        except psutil.Error:
            pass
    return total / 2**20


# --------------------------------------------------------------------------- engines
class DaskEngine:
    name = "dask"

    @staticmethod
    def versions() -> dict:
        import dask
        import distributed
        return {"dask": dask.__version__, "distributed": distributed.__version__}

    def start(self, workers: int) -> None:
        from hexapod_tools.study_run import start_client
        self.client = start_client(workers)
        self.client.wait_for_workers(workers)
        self.workers = workers

    def ping(self) -> int:
        return self.client.submit(_ping, pure=False).result()

    def warm(self, warm_specs, task) -> list[int]:
        """Each worker runs each warm spec once (pinned to it, as bench_study)."""
        addresses = list(self.client.scheduler_info()["workers"])
        rows = self.client.gather([self.client.submit(task, s, workers=[a], pure=False, allow_other_workers=False)
                                   for a in addresses for s in warm_specs])
        return sorted({int(r["worker"].rsplit(":", 1)[1]) for r in rows})

    def execute(self, specs, on_result, retries: int, fn=None, args=()) -> None:
        """As study_run.execute (one task per spec, rows in order of completion)."""
        from dask.distributed import as_completed
        if fn is None:
            from hexapod_tools.study_run import execute
            return execute(self.client, specs, on_result, retries=retries)
        futures = {self.client.submit(fn, s, *args, key=f"task-{_key(s)}", pure=False, retries=retries): s
                   for s in specs}
        for fut in as_completed(futures):
            try:
                row = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker after the retries
                row = _failed_row(futures[fut], exc)
            on_result(row)

    def close(self) -> None:
        from hexapod_tools.study_run import close_client
        client = getattr(self, "client", None)
        self.client = None
        if client is not None:
            close_client(client)


class RayEngine:
    name = "ray"

    @staticmethod
    def versions() -> dict:
        import ray
        return {"ray": ray.__version__}

    def start(self, workers: int) -> None:
        import logging

        import ray
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, logging_level=logging.ERROR,
                 object_store_memory=200 * 2**20, configure_logging=True)
        self.ray = ray
        self.workers = workers

    def ping(self) -> int:
        return self.ray.get(self.ray.remote(num_cpus=1)(_ping).remote())

    def warm(self, warm_specs, task) -> list[int]:
        """``workers`` concurrent tasks, each running every warm spec: concurrent tasks of
        1 CPU each on ``workers`` CPUs are in distinct worker processes (checked)."""
        def warm_all(specs):
            return [task(s) for s in specs]
        remote = self.ray.remote(num_cpus=1)(warm_all)
        for _ in range(5):
            rows = [r for rs in self.ray.get([remote.remote(warm_specs) for _ in range(self.workers)]) for r in rs]
            pids = sorted({int(r["worker"].rsplit(":", 1)[1]) for r in rows})
            if len(pids) == self.workers:
                return pids
        raise RuntimeError(f"ray: warm tasks ran in {pids}, not in {self.workers} processes")

    def execute(self, specs, on_result, retries: int, fn=None, args=()) -> None:
        """The same driver loop on Ray: one task per spec (``max_retries`` = retries: a
        task whose worker died is run again), rows in order of completion (``ray.wait``)."""
        if fn is None:
            from hexapod_tools.study_run import run_task
            fn = run_task
        remote = self.ray.remote(num_cpus=1, max_retries=retries)(fn)
        refs = {remote.remote(s, *args): s for s in specs}
        pending = list(refs)
        while pending:
            done, pending = self.ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    row = self.ray.get(ref)
                except Exception as exc:  # noqa: BLE001 - e.g. WorkerCrashedError after the retries
                    row = _failed_row(refs[ref], exc)
                on_result(row)

    def close(self) -> None:
        import ray
        ray.shutdown()                           # also after an init that failed half-way


ENGINES = {"dask": DaskEngine, "ray": RayEngine}


# --------------------------------------------------------------------------- measurement
def _study(n_runs: int, duration_s: float):
    from hexapod_tools.bench_study import _study as study
    return study(n_runs, duration_s)


def _bare(specs, task) -> float:
    t0 = time.perf_counter()
    for s in specs:
        assert task(s)["status"] == "ok"
    return (time.perf_counter() - t0) / len(specs)


def _death_trial(engine, specs, task, warm_specs) -> dict:
    """2 warm workers, ``specs`` with retries 2; SIGKILL a busy other worker at the first row."""
    try:
        engine.start(2)
        known = set(engine.warm(warm_specs, task))
        log_dir = tempfile.mkdtemp(prefix=f"engines-{engine.name}-")
        rows, kill = [], {}

        def on_result(row):
            rows.append((time.time(), row))
            if kill:
                return
            mine = int(row["worker"].rsplit(":", 1)[1])
            busy = {p: k for p, k in _busy_pids(log_dir).items() if p != mine}
            if busy:
                victim, key = next(iter(busy.items()))
                os.kill(victim, signal.SIGKILL)
                kill.update(pid=victim, key=key, t=time.time(),
                            pids_before={p for *_, p in _read_logs(log_dir)} | known)

        t0 = time.perf_counter()
        engine.execute(specs, on_result, retries=2, fn=_logged_task, args=(log_dir, task))
        wall_s = time.perf_counter() - t0
    finally:
        engine.close()
    logs = _read_logs(log_dir)
    keys = [_key(s) for s in specs]
    got = [_key(r) for _, r in rows]
    starts = {k: sum(1 for ev, kk, *_ in logs if ev == "start" and kk == k) for k in keys}
    dones = {k: sum(1 for ev, kk, *_ in logs if ev == "done" and kk == k) for k in keys}
    out = {"runs": len(specs), "killed": bool(kill),
           "rows_once": sorted(got) == sorted(keys) and all(r["status"] == "ok" for _, r in rows),
           "executions": sum(starts.values()), "retries": sum(starts.values()) - len(keys),
           "completed_in_task_max": max(dones.values()),
           "tasks_completed_twice": sum(1 for n in dones.values() if n > 1), "wall_s": round(wall_s, 3)}
    if kill:
        t_row = [t for t, r in rows if _key(r) == kill["key"]]
        new = [t for ev, _, t, pid in logs if ev == "start" and pid not in kill["pids_before"] and t > kill["t"]]
        out.update(killed_task_done_s=round(t_row[0] - kill["t"], 3) if t_row else None,
                   replacement_task_s=round(min(new) - kill["t"], 3) if new else None,
                   killed_task_executions=starts[kill["key"]])
    return out


def measure(name: str, n_runs: int, duration_s: float, death_runs: int, death_duration_s: float,
            task=None) -> dict:
    """The figures of one engine (the module docstring); ``task`` (default ``run_task``)
    is for a test with a trivial task."""
    if task is None:
        from hexapod_tools.study_run import run_task as task
    engine = ENGINES[name]()
    specs = _study(n_runs, duration_s)
    warm = [next(s for s in specs if s["controller"] == c) for c in ("ncfs", "pid")]
    for s in warm:
        task(s)
    bare_run_s = _bare(specs, task)
    me = os.getpid()
    res: dict = {**engine.versions(), "bare_run_s": round(bare_run_s, 4)}
    per = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        try:
            engine.start(workers)
            init_s = time.perf_counter() - t0
            engine.ping()
            startup_s = time.perf_counter() - t0
            engine.warm(warm, task)
            procs = _tree(me)
            rss_mb = _tree_rss_mb(procs)
            names = _names(procs)
            rows = []
            t0 = time.perf_counter()
            engine.execute(specs, rows.append, retries=0, fn=_timed_task, args=(task,))
            wall_s = time.perf_counter() - t0
        finally:
            engine.close()
        assert len(rows) == n_runs and all(r["status"] == "ok" for r in rows), rows
        per[workers] = wall_s
        if workers == 1:
            res["task_s_1_worker"] = round(sum(r["task_s"] for r in rows) / n_runs, 4)
        sfx = "1_worker" if workers == 1 else f"{workers}_workers"
        res.update({f"init_s_{sfx}": round(init_s, 3), f"startup_s_{sfx}": round(startup_s, 3),
                    f"runs_per_s_{sfx}": round(n_runs / wall_s, 3), f"processes_{sfx}": len(procs),
                    f"rss_mb_{sfx}": round(rss_mb, 1)})
        if workers == 2:
            res["process_names_2_workers"] = names
    res["overhead_per_task_ms"] = round(1e3 * (per[1] / n_runs - bare_run_s), 2)
    res["engine_gap_per_task_ms"] = round(1e3 * (per[1] / n_runs - res["task_s_1_worker"]), 2)
    res["scaling"] = round(per[1] / per[2], 3)
    res["worker_death"] = _death_trial(engine, _study(death_runs, death_duration_s), task, warm)
    return res


def _load() -> list[float]:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


def run(engines, n_runs=8, duration_s=1.0, death_runs=16, death_duration_s=3.0, task=None) -> dict:
    _paths()
    out: dict = {"benchmark": "engines", "task": "run_task" if task is None else task.__name__, "runs": n_runs, "duration_s": duration_s, "death_runs": death_runs,
                 "death_duration_s": death_duration_s, "cpus": os.cpu_count(), "load_before": _load(),
                 "python": platform.python_version()}
    for name in engines:
        try:
            ENGINES[name].versions()
        except ImportError as exc:
            msg = f"not importable in {sys.executable}: {exc}"
            print(f"compare_engines: skipping {name}: {msg}", file=sys.stderr)
            out[name] = {"skipped": msg}
            continue
        try:
            out[name] = measure(name, n_runs, duration_s, death_runs, death_duration_s, task=task)
        except Exception as exc:  # noqa: BLE001 - e.g. Ray's node timing out at start-up: a result
            msg = f"{type(exc).__name__}: {exc}"[:2000]
            print(f"compare_engines: {name} failed: {msg}", file=sys.stderr)
            out[name] = {**ENGINES[name].versions(), "error": msg}
    out["load_after"] = _load()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="compare_engines.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--engines", default="dask,ray", help="comma-separated, measured in this order (dask,ray)")
    ap.add_argument("--runs", type=int, default=8, help="timed runs per configuration (a multiple of 2; default 8)")
    ap.add_argument("--duration", type=float, default=1.0, help="simulated seconds per timed run (default 1)")
    ap.add_argument("--death-runs", type=int, default=16, help="runs of the worker-death trial (default 16)")
    ap.add_argument("--death-duration", type=float, default=3.0, help="simulated seconds per trial run (default 3)")
    ap.add_argument("--task", choices=("run", "sleep"), default="run",
                    help="run: the study's run_task (default); sleep: a 20 ms stand-in (tests the script)")
    args = ap.parse_args(argv)
    names = [e.strip() for e in args.engines.split(",") if e.strip()]
    unknown = [e for e in names if e not in ENGINES]
    if unknown:
        ap.error(f"unknown engine(s) {unknown}: {sorted(ENGINES)}")
    task = _sleep_task if args.task == "sleep" else None
    # the engines' own messages (Ray's raylet prints a dead worker's notice on stdout) go
    # to stderr, so that stdout is the one JSON line
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        result = run(names, args.runs, args.duration, args.death_runs, args.death_duration, task=task)
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    threading.current_thread().name = "compare_engines"
    sys.exit(main())
