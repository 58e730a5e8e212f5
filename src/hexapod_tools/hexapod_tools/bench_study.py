"""Study engine benchmark: ``python -m hexapod_tools.bench_study [--runs N] [--duration S]``.

Prints ONE JSON line: the runs of a small study (``--runs`` runs of ``--duration`` s of
paper_sim_nominal, NCFS and PID, the smoke study's uncertain plant) through Dask
distributed on an embedded LocalCluster of 1 and of 2 worker processes
(``runs_per_s_1_worker``, ``runs_per_s_2_workers``, ``scaling`` = 2 workers over 1), beside
the same runs called directly in this process (``bare_run_s``, per run); the engine's
cost per task ``overhead_per_task_ms`` = wall per task on 1 worker minus the bare run.
The cluster's start-up is timed apart (``startup_s_*``); the workers are warmed (kernels
loaded, one run) before the timed runs, as this process is.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time


def _study(n_runs: int, duration_s: float):
    from .study import parse_study
    from .study_run import task_specs
    controllers = ["ncfs", "pid"]
    if n_runs % len(controllers):
        raise ValueError(f"--runs must be a multiple of {len(controllers)}, got {n_runs}")
    data = {"name": "bench", "scenario": "paper_sim_nominal", "controllers": controllers, "duration_s": duration_s,
            "samples": n_runs // len(controllers), "seed": 0, "sampler": "lhs", "divergence_bound_m": 0.01,
            "uncertain": {"plant.bulk_modulus_pa": {"uniform": [483.0e6, 897.0e6]},
                          "plant.payload_mass_kg": {"uniform": [0.0, 500.0]},
                          "command_delay_s": {"uniform": [0.0, 1.0e-3]}}}
    return task_specs(parse_study(data))


def run(n_runs: int = 8, duration_s: float = 1.0) -> dict:
    import dask
    import distributed

    from .study_run import close_client, execute, run_task, start_client
    specs = _study(n_runs, duration_s)
    warm = [next(s for s in specs if s["controller"] == c) for c in ("ncfs", "pid")]
    for spec in warm:                                    # warm: each law's kernels loaded
        run_task(spec)
    t0 = time.perf_counter()
    for spec in specs:
        assert run_task(spec)["status"] == "ok"
    bare_run_s = (time.perf_counter() - t0) / n_runs

    per_workers = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        client = start_client(workers)
        client.wait_for_workers(workers)
        startup_s = time.perf_counter() - t0
        try:
            # warm every worker the same way, through tasks (the executor thread the runs use)
            addresses = list(client.scheduler_info()["workers"])
            client.gather([client.submit(run_task, spec, workers=[a], pure=False, allow_other_workers=False)
                           for a in addresses for spec in warm])
            rows = []
            t0 = time.perf_counter()
            execute(client, specs, rows.append, retries=0)
            wall_s = time.perf_counter() - t0
        finally:
            close_client(client)
        assert len(rows) == n_runs and all(r["status"] == "ok" for r in rows)
        per_workers[workers] = {"startup_s": startup_s, "wall_s": wall_s}
    w1, w2 = per_workers[1]["wall_s"], per_workers[2]["wall_s"]
    return {
        "benchmark": "study",
        "runs": n_runs,
        "duration_s": duration_s,
        "bare_run_s": round(bare_run_s, 4),
        "runs_per_s_1_worker": round(n_runs / w1, 3),
        "runs_per_s_2_workers": round(n_runs / w2, 3),
        "overhead_per_task_ms": round(1e3 * (w1 / n_runs - bare_run_s), 2),
        "scaling": round(w1 / w2, 3),
        "startup_s_1_worker": round(per_workers[1]["startup_s"], 3),
        "startup_s_2_workers": round(per_workers[2]["startup_s"], 3),
        "cpus": os.cpu_count(),
        "dask": dask.__version__,
        "distributed": distributed.__version__,
        "python": platform.python_version(),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hexapod_tools.bench_study", description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=8, help="runs per configuration (a multiple of 2; default 8)")
    ap.add_argument("--duration", type=float, default=1.0, help="simulated seconds per run (default 1)")
    args = ap.parse_args(argv)
    print(json.dumps(run(args.runs, args.duration)))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
