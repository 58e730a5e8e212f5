"""Run a robustness study (:mod:`hexapod_tools.study`) on Dask distributed, store each run in SQLite.

``study STUDY.yaml|NAME [--workers N | --address tcp://HOST:PORT] [--out DIR] [--resume | --fresh]
[--retries N] [--no-figures] [--quiet]``. No rclpy import: runs without ROS sourced.

* Engine: an embedded ``LocalCluster(n_workers=N, threads_per_worker=1, processes=True)``,
  or the scheduler at ``--address`` (``dask scheduler`` / ``dask worker``, docs/DESIGN.md).
  One task per (sample index, controller); a worker that dies has its task run again
  elsewhere (``retries``); a run that raises inside the simulation is caught in the task and
  comes back as a failed run with its error text (never retried).
* Storage: ``DIR/runs.sqlite`` (default ``DIR = results/studies/<name>``), table ``runs``
  keyed by (study hash, sample index, controller); the driver writes each run as it
  arrives. Runs of another hash (a changed study, scenario or config file) stay apart.
* ``--resume`` runs only what is missing for this hash; without it a hash with stored
  runs is refused (``--fresh`` deletes them first). Ctrl-C (SIGINT) cancels what is
  queued, closes the cluster and keeps what finished.
* Outputs in DIR: ``runs.csv``, ``summary.json``, ``report.md``, ``figures/``.
* A study with a ``tune:`` section is a tuning study: :func:`hexapod_tools.tuning.run_tuning`
  runs it with the same options.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import pathlib
import signal
import socket
import sqlite3
import sys
import time
import traceback
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from .study import Study, StudyError, load_study

__all__ = ["METRICS", "saturation_fraction", "run_task", "task_specs", "RunStore", "execute", "run_study",
           "summarize", "main"]

#: The per-run metrics (m), stored as columns; ``*_before_m``/``*_after_m`` split at the
#: disturbance's onset (NULL without one or when the run ends before it).
METRICS = ("leg_error_max_m", "leg_error_rms_m", "leg_error_max_before_m", "leg_error_rms_before_m",
           "leg_error_max_after_m", "leg_error_rms_after_m")
_COLUMNS = (("study_hash", "TEXT NOT NULL"), ("sample_index", "INTEGER NOT NULL"), ("controller", "TEXT NOT NULL"),
            ("status", "TEXT NOT NULL"), ("error", "TEXT"), ("values_json", "TEXT NOT NULL"),
            *((m, "REAL") for m in METRICS), ("end_stop_hit", "INTEGER"), ("diverged", "INTEGER"),
            ("run_wall_s", "REAL"), ("worker", "TEXT"), ("session", "INTEGER NOT NULL"),
            ("stored_unix_s", "REAL NOT NULL"))
_MAX_ERROR_CHARS = 2000
#: How often execute looks for a completed task or a stop (s).
_POLL_S = 0.05


# --------------------------------------------------------------------------- the task
def _portable(scenario_dict: dict) -> dict:
    """``scenario_dict`` with its controllers_config files inside config/ named relative to
    it, so that a worker on another machine reads them from its own config directory."""
    from hexapod_kinematics.config import config_dir
    base = config_dir().resolve()
    names = []
    for p in scenario_dict["controllers_config"]:
        path = pathlib.Path(p).resolve()
        names.append(str(path.relative_to(base)) if path.is_relative_to(base) else str(p))
    return dict(scenario_dict, controllers_config=names)


def task_specs(study: Study, pending: Iterable[tuple[int, str]] | None = None) -> list[dict]:
    """The task inputs (plain, picklable mappings: the sample's scenario as its file's form)
    of the runs ``pending`` ((sample index, controller) pairs; default every run)."""
    pending = [(i, c) for i in range(study.n_samples) for c in study.controllers] if pending is None else pending
    specs = []
    for i, c in pending:
        sc, delay_s = study.run_inputs(i)
        specs.append({"study_hash": study.digest, "sample_index": int(i), "controller": c,
                      "scenario": _portable(sc.to_dict()), "command_delay_s": delay_s,
                      "duration_s": study.duration_s,
                      "divergence_bound_m": study.divergence_bound_m, "values": study.values(i)})
    return specs


def run_metrics(record, stroke_m: float, divergence_bound_m: float) -> dict[str, Any]:
    """The stored metrics of one run's record (:data:`METRICS`, ``end_stop_hit``,
    ``diverged``: an end stop hit or the leg error above ``divergence_bound_m``)."""
    from .results import end_stop_hit, leg_error_metrics
    leg = leg_error_metrics(record)
    out: dict[str, Any] = {"leg_error_max_m": leg["max_abs"], "leg_error_rms_m": leg["rms"]}
    for side in ("before", "after"):
        ent = leg[side]
        out[f"leg_error_max_{side}_m"] = None if ent is None else ent["max_abs"]
        out[f"leg_error_rms_{side}_m"] = None if ent is None else ent["rms"]
    hit = end_stop_hit(record, stroke_m)
    out["end_stop_hit"] = hit
    out["diverged"] = bool(hit or leg["max_abs"] > divergence_bound_m)
    return out


def saturation_fraction(record, u_max_v: float) -> float:
    """The fraction of the run's samples with any leg's valve input at its limit
    (``|u| >= 0.999 u_max_v``)."""
    u = np.abs(np.asarray(record.valve_input))
    return float(np.mean(np.any(u >= 0.999 * u_max_v, axis=1))) if u.size else 0.0


def _row_head(spec: Mapping[str, Any]) -> dict[str, Any]:
    """The keys a task's row copies from its spec (``candidate`` of a tuning study too)."""
    return {k: spec[k] for k in ("study_hash", "sample_index", "controller", "candidate") if k in spec}


def run_task(spec: Mapping[str, Any]) -> dict[str, Any]:
    """Run one (sample, controller) of a study on a worker; the row to store.

    A run that raises (a non-finite state, a kinematic failure, ...) is a row with
    ``status = 'failed'`` and the error's text, not an exception: the engine retries only
    lost workers. The row also has ``saturation_fraction`` (:func:`saturation_fraction`;
    not a column of ``runs``, the tuning's ``evaluations`` table keeps it).
    """
    from hexapod_kinematics.scenario import parse_scenario
    from hexapod_plant.scenario import plant_params

    from .simulate import run_scenario
    row: dict[str, Any] = _row_head(spec)
    row["values_json"] = json.dumps(spec["values"], sort_keys=True)
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    try:
        sc = parse_scenario(spec["scenario"])
        record, wall_s = run_scenario(sc, spec["controller"], duration_s=spec["duration_s"],
                                      command_delay_s=spec["command_delay_s"])
        params = plant_params(sc.plant, sc.where())
        row.update(run_metrics(record, params.stroke_m, spec["divergence_bound_m"]))
        row["saturation_fraction"] = saturation_fraction(record, params.u_max)
        row.update(status="ok", error=None, run_wall_s=wall_s)
    except Exception as exc:  # noqa: BLE001 - any failure of the run is a result
        text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
        row.update(status="failed", error=text[-_MAX_ERROR_CHARS:], run_wall_s=None)
    return row


# --------------------------------------------------------------------------- storage
class RunStore:
    """``runs.sqlite``: the table ``runs`` keyed by (study_hash, sample_index, controller),
    ``studies`` (hash -> the study's form) and ``sessions`` (one row per invocation)."""

    def __init__(self, path: str | os.PathLike):
        self.path = pathlib.Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.db = sqlite3.connect(str(self.path))
        cols = ", ".join(f"{n} {t}" for n, t in _COLUMNS)
        self.db.executescript(f"""
            CREATE TABLE IF NOT EXISTS runs ({cols}, PRIMARY KEY (study_hash, sample_index, controller));
            CREATE TABLE IF NOT EXISTS studies (study_hash TEXT PRIMARY KEY, name TEXT NOT NULL,
                                                study_json TEXT NOT NULL);
            CREATE TABLE IF NOT EXISTS sessions (session INTEGER PRIMARY KEY AUTOINCREMENT,
                                                 study_hash TEXT NOT NULL, started_unix_s REAL NOT NULL);
        """)
        self.db.commit()

    def register(self, study: Study) -> int:
        """Record the study under its hash; a new session's number."""
        self.db.execute("INSERT OR IGNORE INTO studies VALUES (?, ?, ?)",
                        (study.digest, study.name, json.dumps(study.to_dict(), sort_keys=True)))
        cur = self.db.execute("INSERT INTO sessions (study_hash, started_unix_s) VALUES (?, ?)",
                              (study.digest, time.time()))
        self.db.commit()
        return int(cur.lastrowid)

    def done(self, study_hash: str) -> set[tuple[int, str]]:
        """The (sample index, controller) pairs stored for ``study_hash``."""
        rows = self.db.execute("SELECT sample_index, controller FROM runs WHERE study_hash = ?", (study_hash,))
        return {(int(i), str(c)) for i, c in rows}

    def delete(self, study_hash: str) -> int:
        """Delete the runs of ``study_hash``; how many there were."""
        n = self.db.execute("DELETE FROM runs WHERE study_hash = ?", (study_hash,)).rowcount
        self.db.commit()
        return int(n)

    def store(self, row: Mapping[str, Any], session: int) -> None:
        """Write one run at once (committed: a crash of the driver loses nothing stored)."""
        self._insert("runs", _COLUMNS, row, session)

    def rows(self, study_hash: str) -> list[dict[str, Any]]:
        """The stored runs of ``study_hash``, by sample index then controller."""
        return self._select("SELECT * FROM runs WHERE study_hash = ? ORDER BY sample_index, controller",
                            (study_hash,))

    def _insert(self, table: str, columns, row: Mapping[str, Any], session: int) -> dict[str, Any]:
        """One row of ``table`` (its ``columns``: (name, type) pairs) from ``row``, the missing
        columns NULL, the flags as 0/1, with ``session`` and the time; committed; the row."""
        full = {n: None for n, _ in columns}
        full.update({k: v for k, v in row.items() if k in full})
        full.update(session=session, stored_unix_s=time.time())
        for k in ("end_stop_hit", "diverged"):
            full[k] = None if full[k] is None else int(bool(full[k]))
        names = [n for n, _ in columns]
        self.db.execute(f"INSERT INTO {table} ({', '.join(names)}) VALUES ({', '.join('?' * len(names))})",
                        [full[n] for n in names])
        self.db.commit()
        return full

    def _select(self, sql: str, args: tuple) -> list[dict[str, Any]]:
        """The rows of a query as dicts by column name."""
        cur = self.db.execute(sql, args)
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur]

    def close(self) -> None:
        self.db.close()


# --------------------------------------------------------------------------- the engine
def start_client(workers: int = 2, address: str | None = None):
    """A dask ``Client``: of the scheduler at ``address``, else of an embedded
    ``LocalCluster`` of ``workers`` single-threaded worker processes (no dashboard)."""
    import logging

    from dask.distributed import Client, LocalCluster
    if address:
        return Client(address)
    cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    return Client(cluster)


def close_client(client) -> None:
    """Close the client and the embedded cluster it owns (a remote scheduler stays up)."""
    cluster = getattr(client, "cluster", None)
    client.close()
    if cluster is not None:
        cluster.close()


def execute(client, specs: list[dict], on_result: Callable[[dict], None], *, retries: int = 2,
            stop: Callable[[], bool] | None = None) -> None:
    """Submit one task per spec and call ``on_result(row)`` as each completes (in order of
    completion). A task whose worker died more than ``retries`` times gives a failed row.
    A spec's ``task_key`` names its task (default from its study hash, sample and controller).
    ``stop()`` true (looked at every ``_POLL_S``): KeyboardInterrupt, the queued tasks dropped."""
    from dask.distributed import as_completed
    futures = {}
    for spec in specs:
        key = spec.get("task_key") or f"study-{spec['study_hash']}-{spec['sample_index']}-{spec['controller']}"
        futures[client.submit(run_task, spec, key=key, pure=False, retries=retries)] = spec
    try:
        done = as_completed(futures)
        while not done.is_empty():
            if stop is not None and stop():
                raise KeyboardInterrupt
            batch = done.next_batch(block=False)
            if not batch:
                time.sleep(_POLL_S)
            for fut in batch:
                spec = futures[fut]
                try:
                    row = fut.result()
                except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker after the retries
                    row = _row_head(spec)
                    row.update(values_json=json.dumps(spec["values"], sort_keys=True), status="failed",
                               error=f"engine: {type(exc).__name__}: {exc}"[:_MAX_ERROR_CHARS])
                on_result(row)
    finally:                                         # on an interrupt: drop what is queued
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)


# --------------------------------------------------------------------------- outputs
def _num(v) -> float:
    return float("nan") if v is None else float(v)


def summarize(study: Study, rows: list[dict]) -> dict[str, Any]:
    """``summary.json``: per controller, ``runs``, ``failures``, ``fraction_diverged`` (of
    the runs that finished) and each metric's ``median``, ``p95``, ``max`` (None where no
    run has it)."""
    out: dict[str, Any] = {"study": study.name, "study_hash": study.digest, "scenario": study.scenario.name,
                           "duration_s": study.duration_s, "samples": study.n_samples,
                           "runs_expected": study.n_runs, "runs_stored": len(rows),
                           "divergence_bound_m": study.divergence_bound_m,
                           "quantities": {q.name: ([q.low, q.high] if q.kind == "uniform" else list(q.values))
                                          for q in study.quantities},
                           "controllers": {}}
    for c in study.controllers:
        mine = [r for r in rows if r["controller"] == c]
        ok = [r for r in mine if r["status"] == "ok"]
        ent: dict[str, Any] = {"runs": len(mine), "failures": len(mine) - len(ok),
                               "fraction_diverged": (sum(bool(r["diverged"]) for r in ok) / len(ok)) if ok else None,
                               "end_stop_hits": sum(bool(r["end_stop_hit"]) for r in ok)}
        for m in METRICS:
            vals = np.array([r[m] for r in ok if r[m] is not None], dtype=float)
            ent[m] = (None if vals.size == 0 else
                      {"median": float(np.median(vals)), "p95": float(np.percentile(vals, 95)),
                       "max": float(np.max(vals))})
        out["controllers"][c] = ent
    return out


def _headline_metric(rows: list[dict]) -> str:
    """The metric the figures show: the max leg error after the onset when the runs have
    one, else over the whole run."""
    return "leg_error_max_after_m" if any(r["leg_error_max_after_m"] is not None for r in rows) else "leg_error_max_m"


def write_csv(study: Study, rows: list[dict], path: pathlib.Path) -> None:
    """The runs table with one column per uncertain quantity."""
    names = [q.name for q in study.quantities]
    cols = [n for n, _ in _COLUMNS if n != "values_json"]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols[:3] + names + cols[3:])
        for r in rows:
            vals = json.loads(r["values_json"])
            w.writerow([r[c] for c in cols[:3]] + [vals.get(n) for n in names] + [r[c] for c in cols[3:]])


def write_figures(study: Study, rows: list[dict], fig_dir: pathlib.Path) -> list[pathlib.Path]:
    """``errors.png`` (the controllers' error distributions side by side) and
    ``scatter.png`` (the max error against each uncertain quantity)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig_dir.mkdir(parents=True, exist_ok=True)
    metric = _headline_metric(rows)
    ok = [r for r in rows if r["status"] == "ok" and r[metric] is not None]
    label = "max leg error" + (" after the onset" if metric.endswith("after_m") else "") + " (mm)"
    paths = []
    fig, ax = plt.subplots(figsize=(1.6 + 1.6 * len(study.controllers), 4.0))
    data = [[1e3 * r[metric] for r in ok if r["controller"] == c] or [math.nan] for c in study.controllers]
    ax.boxplot(data, whis=(0, 100))
    ax.set_xticks(range(1, len(study.controllers) + 1), study.controllers)
    for k, d in enumerate(data, start=1):
        ax.plot(np.full(len(d), k) + np.linspace(-0.15, 0.15, len(d)), d, ".", alpha=0.4, ms=3)
    ax.set_yscale("log")
    ax.set_ylabel(label)
    ax.axhline(1e3 * study.divergence_bound_m, color="r", lw=0.8, ls="--", label="divergence bound")
    ax.legend(fontsize=8)
    ax.set_title(f"{study.name}: {study.n_samples} samples")
    fig.tight_layout()
    paths.append(fig_dir / "errors.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    nq = len(study.quantities)
    fig, axes = plt.subplots(1, nq, figsize=(3.4 * nq, 3.4), squeeze=False, sharey=True)
    for ax, q in zip(axes[0], study.quantities):
        for c in study.controllers:
            mine = [r for r in ok if r["controller"] == c]
            x = [json.loads(r["values_json"])[q.name] for r in mine]
            ax.plot(x, [1e3 * r[metric] for r in mine], ".", ms=4, alpha=0.7, label=c)
        ax.set_xlabel(q.name)
        ax.set_yscale("log")
    axes[0][0].set_ylabel(label)
    axes[0][-1].legend(fontsize=8)
    fig.tight_layout()
    paths.append(fig_dir / "scatter.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def _sensitivity(study: Study, rows: list[dict]) -> dict[str, dict[str, float | None]]:
    """Spearman rank correlation of the headline metric with each quantity, per controller."""
    from scipy.stats import spearmanr
    metric = _headline_metric(rows)
    out: dict[str, dict[str, float | None]] = {}
    for c in study.controllers:
        ok = [r for r in rows if r["controller"] == c and r["status"] == "ok" and r[metric] is not None]
        y = [r[metric] for r in ok]
        out[c] = {}
        for q in study.quantities:
            x = [json.loads(r["values_json"])[q.name] for r in ok]
            rho = spearmanr(x, y).statistic if len(ok) > 2 and len(set(x)) > 1 and len(set(y)) > 1 else None
            out[c][q.name] = None if rho is None or not math.isfinite(rho) else float(rho)
    return out


def write_report(study: Study, summary: dict, rows: list[dict], figures: list[pathlib.Path],
                 path: pathlib.Path) -> None:
    """``report.md``: the summary table, the rank correlations, the failures, the figures."""
    def mm(ent, key):
        return "-" if ent is None else f"{1e3 * ent[key]:.4g}"
    lines = [f"# Study {study.name}", "", study.description.strip() or "", "",
             f"Scenario `{study.scenario.name}`, {study.duration_s:g} s per run, {study.n_samples} samples "
             f"({study.sampler}, seed {study.seed}) x {len(study.controllers)} controllers; "
             f"study hash `{study.digest}`; {len(rows)} of {study.n_runs} runs stored. "
             f"Diverged: an end stop hit or a leg error above {1e3 * study.divergence_bound_m:g} mm.", "",
             "Uncertain quantities of the true plant (the controllers keep their nominal models):", ""]
    for q in study.quantities:
        lines.append(f"* `{q.name}`: " + (f"uniform on [{q.low:g}, {q.high:g}]" if q.kind == "uniform"
                                           else f"grid {list(q.values)}"))
    lines += ["", "Leg error (mm): median / p95 / max over the runs", "",
              "| controller | runs | failed | diverged | max before | max after | rms before | rms after | max overall |",
              "|---|---|---|---|---|---|---|---|---|"]
    for c, ent in summary["controllers"].items():
        cells = []
        for m in ("leg_error_max_before_m", "leg_error_max_after_m", "leg_error_rms_before_m",
                  "leg_error_rms_after_m", "leg_error_max_m"):
            e = ent[m]
            cells.append("-" if e is None else f"{mm(e, 'median')} / {mm(e, 'p95')} / {mm(e, 'max')}")
        fd = ent["fraction_diverged"]
        lines.append(f"| {c} | {ent['runs']} | {ent['failures']} | {'-' if fd is None else f'{100 * fd:.3g} %'} | "
                     + " | ".join(cells) + " |")
    sens = _sensitivity(study, rows)
    lines += ["", f"Spearman rank correlation of `{_headline_metric(rows)}` with each quantity:", "",
              "| controller | " + " | ".join(f"`{q.name}`" for q in study.quantities) + " |",
              "|---|" + "---|" * len(study.quantities)]
    for c, by_q in sens.items():
        lines.append(f"| {c} | " + " | ".join("-" if v is None else f"{v:+.2f}" for v in by_q.values()) + " |")
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        lines += ["", f"Failed runs ({len(failed)}):", ""]
        lines += [f"* sample {r['sample_index']}, {r['controller']}: {r['error'].splitlines()[-1]}" for r in failed[:20]]
    if figures:
        lines += [""] + [f"![{p.stem}](figures/{p.name})" for p in figures]
    path.write_text("\n".join(lines) + "\n")


def write_outputs(study: Study, store: RunStore, out_dir: pathlib.Path, figures: bool = True) -> dict:
    """runs.csv, summary.json, the figures and report.md of the stored runs; the summary."""
    rows = store.rows(study.digest)
    write_csv(study, rows, out_dir / "runs.csv")
    summary = summarize(study, rows)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    figs = write_figures(study, rows, out_dir / "figures") if figures and rows else []
    write_report(study, summary, rows, figs, out_dir / "report.md")
    return summary


# --------------------------------------------------------------------------- driver
def run_study(study: Study, out_dir: str | os.PathLike, *, workers: int = 2, address: str | None = None,
              resume: bool = False, fresh: bool = False, retries: int = 2, figures: bool = True,
              quiet: bool = False) -> int:
    """Run what is missing of ``study``, store each run as it arrives, write the outputs.

    Returns the exit status: 0 when every run is stored, 130 after Ctrl-C (what finished
    is stored; ``--resume`` completes it), 2 when stored runs are found without
    ``resume``/``fresh``.
    """
    from .progress import Progress
    out = pathlib.Path(out_dir)
    store = RunStore(out / "runs.sqlite")
    try:
        if fresh:
            store.delete(study.digest)
        done = store.done(study.digest)
        if done and not resume:
            print(f"study: {len(done)} runs of {study.name} (hash {study.digest}) are stored in {store.path}: "
                  "--resume completes them, --fresh starts over", file=sys.stderr)
            return 2
        pending = [(i, c) for i in range(study.n_samples) for c in study.controllers if (i, c) not in done]
        session = store.register(study)
        status = 0
        if pending:
            counts = {"ran": 0, "failed": 0}
            label = f"study {study.name}"
            bar = Progress(len(pending), f"{label} ({len(done)} stored before)", quiet=quiet, unit="runs",
                           decimals=0)

            def on_result(row):
                store.store(row, session)
                counts["ran"] += 1
                if row["status"] != "ok":
                    counts["failed"] += 1
                    bar.set_label(f"{label} ({counts['failed']} failed)")
                    bar.write(f"study: sample {row['sample_index']} {row['controller']} failed: "
                              f"{(row['error'] or '').splitlines()[-1]}")
                bar.update(counts["ran"])

            t0 = time.perf_counter()
            # Ctrl-C is noted, and execute stops at its next look: a KeyboardInterrupt raised
            # inside the engine's client can be lost (seen: the study ran on to status 0)
            interrupts: list[int] = []
            previous = signal.signal(signal.SIGINT, lambda signum, _frame: interrupts.append(signum))
            client = start_client(workers, address)
            try:
                execute(client, task_specs(study, pending), on_result, retries=retries, stop=lambda: bool(interrupts))
            except KeyboardInterrupt:
                status = 130
                bar.write(f"study: interrupted; {counts['ran']} runs stored this time, "
                          f"{len(pending) - counts['ran']} left (--resume completes them)")
            finally:
                signal.signal(signal.SIGINT, previous)
                bar.close()
                close_client(client)
            if not quiet:
                print(f"study {study.name}: ran {counts['ran']} of {len(pending)} missing runs "
                      f"({counts['failed']} failed) in {time.perf_counter() - t0:.1f} s; {len(done)} stored before",
                      file=sys.stderr)
        summary = write_outputs(study, store, out, figures=figures)
        if not quiet:
            for c, ent in summary["controllers"].items():
                fd, m = ent["fraction_diverged"], ent["leg_error_max_m"]
                fd_text = "-" if fd is None else f"{100 * fd:.3g} %"
                m_text = "-" if m is None else f"{1e3 * m['median']:.4g} mm"
                print(f"{c:>8}: {ent['runs']} runs, {ent['failures']} failed, diverged {fd_text}, "
                      f"max leg error median {m_text}")
            print(f"wrote {out}")
        return status
    finally:
        store.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="study", description=__doc__.split("\n\n")[0])
    ap.add_argument("study", help="study YAML path or name in config/studies/")
    ap.add_argument("--workers", type=int, default=2, help="worker processes of the embedded cluster (default 2)")
    ap.add_argument("--address", default=None,
                    help="connect to this dask scheduler (tcp://HOST:PORT) instead of starting a cluster")
    ap.add_argument("--out", default=None, help="output directory (default results/studies/<name>)")
    ap.add_argument("--resume", action="store_true", help="run only the runs missing for this study's hash")
    ap.add_argument("--fresh", action="store_true", help="delete this study's stored runs first")
    ap.add_argument("--retries", type=int, default=2, help="re-runs of a task whose worker died (default 2)")
    ap.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    ap.add_argument("--quiet", action="store_true", help="no progress or summary lines")
    args = ap.parse_args(argv)
    if args.workers < 1 or args.retries < 0:
        print("study: --workers must be >= 1 and --retries >= 0", file=sys.stderr)
        return 2
    if args.resume and args.fresh:
        print("study: --resume and --fresh exclude each other", file=sys.stderr)
        return 2
    try:
        study = load_study(args.study)
    except StudyError as exc:
        print(f"study: invalid study: {exc}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out) if args.out else pathlib.Path("results") / "studies" / study.name
    if study.tune is not None:
        from .tuning import run_tuning
        return run_tuning(study, out, workers=args.workers, address=args.address, resume=args.resume,
                          fresh=args.fresh, retries=args.retries, figures=not args.no_figures, quiet=args.quiet)
    return run_study(study, out, workers=args.workers, address=args.address, resume=args.resume,
                     fresh=args.fresh, retries=args.retries, figures=not args.no_figures, quiet=args.quiet)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
