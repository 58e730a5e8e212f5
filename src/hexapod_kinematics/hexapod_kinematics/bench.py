"""Benchmark: warm-started forward kinematics vs ``scipy.optimize.root``.

Run ``python -m hexapod_kinematics.bench [--n N] [--seed S]``; prints ONE JSON line.

Workloads (both solvers get exactly the same problems and warm starts):

* ``random``: ``N`` random reachable poses (box |x|, |y|, |z - 1.6| <= 0.15 m,
  angles <= 10 deg, all legs inside the stroke). Each warm start is the true pose
  moved back by one 2 ms control period at a random rate of up to 0.1 m/s and
  0.1 rad/s per axis (2-3 times the fastest reference of the paper), i.e. what the
  previous FK solution would be at 500 Hz.
* ``paper_sim``: the reference (42) sampled at 500 Hz for 16 s (``--traj-s``); warm start = the
  previous solution (FK) / the previous true pose (scipy; same values up to 1e-12).

Solvers:

* ours, stateless: :func:`hexapod_kinematics.kinematics.forward_kinematics`,
  ``tol_m = 1e-12`` on ``max |IK(X) - q|`` (both workloads).
* ours, stateful: :class:`hexapod_kinematics.kinematics.ForwardKinematicsSolver` (same
  tolerance, keeps its LU factorization between solves), on ``paper_sim`` only: the
  ``random`` problems are unrelated to each other, so there is nothing to carry over.
* reference: ``scipy.optimize.root(method='hybr')`` (MINPACK hybrj) with the same
  residual ``IK(X) - q`` and the same analytic Jacobian (the public compiled
  :func:`inverse_kinematics` and :func:`leg_jacobian`). Its only stopping test is
  the relative step ``xtol``; ``tol=1e-12`` is used (``|dX| <= 1e-12 |X|``, about
  1.6e-12 m on ``z``), and the achieved leg-length residual is reported so the
  comparison can be checked.

Timing: ``time.perf_counter_ns`` around each solve (Python call included), after a
warm-up; the results are checked after each timed loop, so only the solves run in it;
garbage collection left on (its pauses belong in a p99).

Target (``headline``, ``target``, ``target_met``): the stateful solver on ``paper_sim``
(the 500 Hz estimation use), median <= 5 us and median speedup over scipy >= 30x, with
no failure. The random workload and the stateless solver are reported beside it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

import numpy as np

from .geometry import Geometry
from .kinematics import (
    ForwardKinematicsSolver,
    forward_kinematics,
    inverse_kinematics,
    leg_jacobian,
    sample_reachable_poses,
)
from .trajectories import make_trajectory

TARGET_MEDIAN_US = 5.0
TARGET_SPEEDUP = 30.0
DT_S = 0.002
SCIPY_SETTINGS = {
    "call": "scipy.optimize.root(fun, x0, jac=jac, method='hybr', tol=1e-12)",
    "fun": "inverse_kinematics(geom, X) - q (the compiled IK kernel through the public function)",
    "jac": "leg_jacobian(geom, X) (analytic, the same J as ours)",
    "x0": "the same warm start as ours",
    "stopping": "MINPACK hybrj xtol=1e-12 (relative step |dX| <= 1e-12 |X|, ~1.6e-12 m on z); "
                "its achieved max |IK(X) - q| is reported",
}


def _percentiles(ns):
    a = np.asarray(ns, dtype=float) / 1000.0
    return float(np.median(a)), float(np.percentile(a, 99))


def _run_ours(geom, qs, guesses, truths):
    times, results = [], []
    for q, g in zip(qs, guesses):
        t0 = time.perf_counter_ns()
        r = forward_kinematics(geom, q, g)
        t1 = time.perf_counter_ns()
        times.append(t1 - t0)
        results.append(r)
    # Checked after the timed loop (for scipy too), so only solves run inside it.
    iters = [r.iterations for r in results]
    fails = int(sum(not r.success for r in results))
    worst = max((float(np.abs(r.pose - X).max()) for r, X in zip(results, truths) if r.success), default=0.0)
    return times, iters, fails, worst


def _run_scipy(geom, qs, guesses, truths, root):
    times, sols = [], []
    for q, g in zip(qs, guesses):
        fun = lambda Y, q=q: inverse_kinematics(geom, Y) - q  # noqa: E731
        jac = lambda Y: leg_jacobian(geom, Y)  # noqa: E731
        t0 = time.perf_counter_ns()
        sol = root(fun, g, jac=jac, method="hybr", tol=1e-12)
        t1 = time.perf_counter_ns()
        times.append(t1 - t0)
        sols.append(sol)
    worst_res = max(float(np.abs(inverse_kinematics(geom, sol.x) - q).max()) for sol, q in zip(sols, qs))
    fails = int(sum(bool(not sol.success or np.abs(sol.x - X).max() > 1e-9) for sol, X in zip(sols, truths)))
    return times, worst_res, fails, [sol.nfev for sol in sols]


def run(n: int = 5000, seed: int = 2011, traj_s: float = 16.0) -> dict:
    """Run both workloads and return the result dict (see module docstring).

    Parameters
    ----------
    n : int
        Number of random poses.
    seed : int
        Seed of the pose/rate generator.
    traj_s : float
        Duration of the paper_sim workload (s), sampled at 500 Hz.

    Returns
    -------
    dict
        JSON-serializable; times in microseconds.
    """
    from scipy.optimize import root

    load0 = os.getloadavg()[0]  # other processes on the cores inflate wall times
    geom = Geometry()
    rng = np.random.default_rng(seed)
    truths = sample_reachable_poses(geom, n, rng)
    rates = rng.uniform(-0.1, 0.1, (n, 6))
    guesses = truths - rates * DT_S
    qs = np.array([inverse_kinematics(geom, X) for X in truths])

    # Warm-up (imports, caches, branch predictors) on a slice, not measured.
    _run_ours(geom, qs[:200], guesses[:200], truths[:200])
    _run_scipy(geom, qs[:50], guesses[:50], truths[:50], root)

    t_ours, iters, fails, worst = _run_ours(geom, qs, guesses, truths)
    t_sp, sp_res, sp_fails, nfev = _run_scipy(geom, qs, guesses, truths, root)
    med, p99 = _percentiles(t_ours)
    smed, sp99 = _percentiles(t_sp)

    # Trajectory workload: paper reference (42) at 500 Hz, previous solution as guess.
    tr = make_trajectory({"type": "paper_sim"})
    ts = np.arange(1, int(round(traj_s / DT_S)) + 1) * DT_S
    traj_truth = np.array([tr.evaluate(t)[0] for t in ts])
    traj_q = np.array([inverse_kinematics(geom, X) for X in traj_truth])
    def track(solve):
        """solve(q, guess) along the trajectory, the previous solution as the guess:
        times (ns), iterations, failures (checked after the timed loop)."""
        prev = tr.evaluate(0.0)[0]
        times, results = [], []
        for q, X in zip(traj_q, traj_truth):
            t0 = time.perf_counter_ns()
            r = solve(q, prev)
            t1 = time.perf_counter_ns()
            times.append(t1 - t0)
            results.append(r)
            prev = r.pose if r.success else X
        fails = int(sum(bool(not r.success or np.abs(r.pose - X).max() > 1e-9)
                        for r, X in zip(results, traj_truth)))
        return times, [r.iterations for r in results], fails

    t_traj, it_traj, traj_fail = track(lambda q, guess: forward_kinematics(geom, q, guess))
    tmed, tp99 = _percentiles(t_traj)

    # Same trajectory, stateful solver (warm-up on the first 200 samples, then reset).
    solver = ForwardKinematicsSolver(geom, tol_m=1e-12)
    prev = tr.evaluate(0.0)[0]
    for q, X in zip(traj_q[:200], traj_truth[:200]):
        prev = solver.solve(q, prev).pose
    solver.reset()
    t_st, it_st, st_fail = track(solver.solve)
    smed_st, sp99_st = _percentiles(t_st)
    traj_prev = np.vstack([tr.evaluate(0.0)[0], traj_truth[:-1]])
    t_sp_traj, _, _, _ = _run_scipy(geom, traj_q, traj_prev, traj_truth, root)
    stmed, stp99 = _percentiles(t_sp_traj)

    speedup = smed / med

    def met(ours_med, scipy_med, fails):
        return bool(ours_med <= TARGET_MEDIAN_US and scipy_med / ours_med >= TARGET_SPEEDUP
                    and fails == 0)

    return {
        "bench": "hexapod_kinematics.forward_kinematics warm start",
        "n_solves": n,
        "warm_start": "true pose minus 2 ms x uniform rate (|v| <= 0.1 m/s, 0.1 rad/s per axis)",
        "fk_tol_m": 1e-12,
        "fk_median_us": round(med, 2),
        "fk_p99_us": round(p99, 2),
        "fk_mean_iterations": round(float(np.mean(iters)), 3),
        "fk_max_iterations": int(np.max(iters)),
        "fk_failures": fails,
        "fk_max_pose_error": worst,
        "scipy_method": "root(method='hybr', jac=analytic, tol=1e-12 [MINPACK xtol, relative step])",
        "scipy_settings": SCIPY_SETTINGS,
        "scipy_median_us": round(smed, 2),
        "scipy_p99_us": round(sp99, 2),
        "scipy_mean_nfev": round(float(np.mean(nfev)), 2),
        "scipy_max_residual_m": sp_res,
        "scipy_failures_or_off_by_1e-9": sp_fails,
        "speedup_median": round(speedup, 2),
        "paper_sim_500hz": {
            "n_solves": len(ts),
            "fk_median_us": round(tmed, 2),
            "fk_p99_us": round(tp99, 2),
            "fk_mean_iterations": round(float(np.mean(it_traj)), 3),
            "fk_failures_or_off_by_1e-9": traj_fail,
            "scipy_median_us": round(stmed, 2),
            "scipy_p99_us": round(stp99, 2),
            "speedup_median": round(stmed / tmed, 2),
            "target_met": met(tmed, stmed, traj_fail),
            "stateful_solver": {
                "solver": "ForwardKinematicsSolver(geom, tol_m=1e-12).solve(q, previous solution)",
                "fk_median_us": round(smed_st, 2),
                "fk_p99_us": round(sp99_st, 2),
                "fk_mean_iterations": round(float(np.mean(it_st)), 3),
                "fk_failures_or_off_by_1e-9": st_fail,
                "scipy_median_us": round(stmed, 2),
                "speedup_median": round(stmed / smed_st, 2),
                "target_met": met(smed_st, stmed, st_fail),
            },
        },
        "headline": {
            "measure": "paper_sim_500hz, stateful ForwardKinematicsSolver.solve (previous solution as guess)",
            "fk_median_us": round(smed_st, 2),
            "fk_median_us_target_max": TARGET_MEDIAN_US,
            "speedup_median": round(stmed / smed_st, 2),
            "speedup_median_target_min": TARGET_SPEEDUP,
            "baseline": "scipy.optimize.root on the same problems, same run (scipy_settings)",
            "target_met": met(smed_st, stmed, st_fail),
        },
        "random_target_met": met(med, smed, fails),
        "target": {"fk_median_us_max": TARGET_MEDIAN_US, "speedup_min": TARGET_SPEEDUP},
        "target_met_note": "target_met: the headline (stateful solver on paper_sim_500hz); "
                           "random_target_met: stateless forward_kinematics on the random workload; "
                           "paper_sim_500hz has its own for the stateless and stateful solvers",
        "target_met": met(smed_st, stmed, st_fail),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpus": os.cpu_count(),
        "loadavg_1min_before_after": [round(load0, 2), round(os.getloadavg()[0], 2)],
        "seed": seed,
    }


def main(argv=None) -> int:
    """Entry point: print one JSON line; exit status 0 (the JSON says if the target is met)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=5000, help="random poses (default 5000)")
    ap.add_argument("--seed", type=int, default=2011)
    ap.add_argument("--traj-s", type=float, default=16.0, help="paper_sim workload length (s)")
    args = ap.parse_args(argv)
    if args.n < 1:
        ap.error("--n must be >= 1")
    if not args.traj_s >= DT_S:
        ap.error("--traj-s must be >= 0.002")
    result = run(args.n, args.seed, args.traj_s)
    print(json.dumps(result, allow_nan=False, default=lambda o: None if (isinstance(o, float) and not math.isfinite(o)) else str(o)))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
