"""Tuning as a study: a controller variant's gains chosen by an optimizer over a set of
uncertain plants, run on the study engine (:mod:`hexapod_tools.study_run`).

A study file (:mod:`hexapod_tools.study`) with a ``tune:`` section is a tuning study. Its
``samples`` are the plants (the true plant's uncertain quantities drawn by the study's
sampler); its single ``controllers`` entry is the variant tuned; ``duration_s`` is the
window ``[0, duration_s]`` every run covers. The section::

    tune:
      gains:                                   # entries of the variant's law's section
        kp_v_per_m: {bounds: [20.0, 2000.0], scale: log}   # scale: log | linear (default)
        velocity_ff_gain: {bounds: [0.0, 1.5]}
      objective:
        metric: leg_error_max_m                # a run metric (study_run.METRICS), m
        percentile: 95                         # over the plants, 0-100 (100: the worst)
        saturation_weight: 10.0                # J = metric * (1 + w * saturation fraction)
        failure_penalty_m: 1.0                 # J of a failed or diverged run, m
        diverged_term: penalty                 # penalty | penalty_plus_metric (a diverged run)
      optimizer:
        method: differential_evolution         # scipy.optimize
        popsize: 3                             # members = max(5, popsize * len(gains))
        maxiter: 9                             # generations after the initial one
        seed: 0                                # the optimizer's (the plants' is the study's)
        start_from_config: true                # the config's gains one initial member

The objective of a gain set: for every plant ``j`` the run's
``J_j = metric_j (1 + saturation_weight s_j)`` with ``s_j`` the fraction of samples with a
valve input at its limit (:func:`hexapod_tools.study_run.saturation_fraction`), or
``failure_penalty_m`` when the run failed or diverged (an end stop hit or a leg error above
``divergence_bound_m``; with ``diverged_term: penalty_plus_metric`` a diverged run's
``J_j = failure_penalty_m + metric_j``, which ranks the gain sets that diverge by how far);
then ``numpy.percentile(J, percentile)`` (linear interpolation)
over the plants (:func:`objective`).

The optimizer: :func:`scipy.optimize.differential_evolution` with ``updating='deferred'``
and ``polish=False``; its ``workers`` is a map over the Dask client
(:class:`Evaluator`): each generation's members x plants run as one batch of tasks. A
log-scaled gain is searched as ``log10`` of its value. Deterministic for the seed (the
runs are deterministic). The config's gains (the variant as the scenario and
``config/controllers.yaml`` give it) are always run on the same plants too, so that the
comparison of the proposed gains with them is on the same objective.

Storage: ``DIR/runs.sqlite``, table ``evaluations`` keyed by (study hash, candidate,
sample index), one row per run as it arrives; ``--resume`` replays the optimizer (the
same candidates for the seed) and runs only the missing runs. Outputs in DIR:
``evaluations.csv`` (one row per run), ``candidates.csv`` (one row per gain set, in the
order the optimizer asked for them), ``proposed_<variant>.yaml`` (the section of
``controllers.yaml`` with the best gains found), ``summary.json``, ``report.md`` and
``figures/convergence.png``. Nothing under ``config/`` is written.
"""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import os
import pathlib
import sys
import time
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .study import Study, StudyError, _finite, _int
from .study_run import METRICS, RunStore

__all__ = ["Gain", "Tune", "parse_tune", "objective", "plant_term", "beats", "Evaluator", "TuneStore", "run_tuning",
           "METHODS", "CONFIG"]

#: The optimizers of ``tune.optimizer.method``.
METHODS = ("differential_evolution",)
#: The candidate name of the config's gains.
CONFIG = "config"
_SCALES = ("linear", "log")
_TUNE_KEYS = ("gains", "objective", "optimizer")
_OBJECTIVE_KEYS = ("metric", "percentile", "saturation_weight", "failure_penalty_m", "diverged_term")
_DIVERGED_TERMS = ("penalty", "penalty_plus_metric")
_OPTIMIZER_KEYS = ("method", "popsize", "maxiter", "seed", "start_from_config")
_EVAL_COLUMNS = (("study_hash", "TEXT NOT NULL"), ("candidate", "TEXT NOT NULL"), ("sample_index", "INTEGER NOT NULL"),
                 ("gains_json", "TEXT NOT NULL"), ("status", "TEXT NOT NULL"), ("error", "TEXT"),
                 ("values_json", "TEXT NOT NULL"), *((m, "REAL") for m in METRICS),
                 ("end_stop_hit", "INTEGER"), ("diverged", "INTEGER"), ("saturation_fraction", "REAL"),
                 ("run_wall_s", "REAL"), ("worker", "TEXT"), ("session", "INTEGER NOT NULL"),
                 ("stored_unix_s", "REAL NOT NULL"))


# --------------------------------------------------------------------------- the section
@dataclasses.dataclass(frozen=True)
class Gain:
    """One decision variable: an entry of the law's section on ``[low, high]`` (its unit
    the name's suffix), searched as ``log10`` of the value when ``log``."""
    name: str
    low: float
    high: float
    log: bool = False

    def encode(self, value: float) -> float:
        """The optimizer's coordinate of ``value``."""
        return math.log10(value) if self.log else float(value)

    def decode(self, z: float) -> float:
        """The gain of the optimizer's coordinate ``z``, clipped to the bounds."""
        v = 10.0 ** float(z) if self.log else float(z)
        return float(min(max(v, self.low), self.high))

    @property
    def bounds(self) -> tuple[float, float]:
        """The optimizer's bounds of the coordinate."""
        return (self.encode(self.low), self.encode(self.high))


@dataclasses.dataclass(frozen=True)
class Tune:
    """A parsed ``tune:`` section (module docstring); ``config_gains`` are the tuned
    entries' values the variant has now (the scenario over the config files)."""
    controller: str
    section: str
    gains: tuple[Gain, ...]
    metric: str
    percentile: float
    saturation_weight: float
    failure_penalty_m: float
    diverged_term: str
    method: str
    popsize: int
    maxiter: int
    seed: int
    start_from_config: bool
    config_gains: Mapping[str, float] = dataclasses.field(default_factory=dict)

    @property
    def names(self) -> tuple[str, ...]:
        """The tuned entries' names."""
        return tuple(g.name for g in self.gains)

    @property
    def members(self) -> int:
        """The optimizer's population: ``max(5, popsize x gains)`` (scipy's)."""
        return max(5, self.popsize * len(self.gains))

    @property
    def max_candidates(self) -> int:
        """At most this many gain sets are asked for: the config's, the initial
        population and ``maxiter`` generations."""
        return 1 + self.members * (self.maxiter + 1)

    def decode(self, z: Sequence[float]) -> dict[str, float]:
        """The gains (name -> value) of the optimizer's point ``z``."""
        return {g.name: g.decode(v) for g, v in zip(self.gains, z)}

    def encode(self, gains: Mapping[str, float]) -> np.ndarray:
        """The optimizer's point of ``gains``."""
        return np.array([g.encode(gains[g.name]) for g in self.gains])

    def describe(self) -> str:
        """The objective in words."""
        diverged = ("a failed run J" if self.diverged_term == "penalty_plus_metric"
                    else "a failed or diverged run J")
        extra = (f", a diverged run J = {self.failure_penalty_m:g} m + {self.metric}"
                 if self.diverged_term == "penalty_plus_metric" else "")
        return (f"p{self.percentile:g} over the plants of J = {self.metric} x (1 + {self.saturation_weight:g} x "
                f"saturation fraction); {diverged} = {self.failure_penalty_m:g} m{extra}")

    def to_dict(self) -> dict:
        """The section's form."""
        return {"gains": {g.name: {"bounds": [g.low, g.high], "scale": "log" if g.log else "linear"}
                          for g in self.gains},
                "objective": {"metric": self.metric, "percentile": self.percentile,
                              "saturation_weight": self.saturation_weight,
                              "failure_penalty_m": self.failure_penalty_m,
                              "diverged_term": self.diverged_term},
                "optimizer": {"method": self.method, "popsize": self.popsize, "maxiter": self.maxiter,
                              "seed": self.seed, "start_from_config": self.start_from_config}}


def _mapping(where: str, key: str, value: Any, known: Sequence[str]) -> dict:
    if not isinstance(value, Mapping):
        raise StudyError(f"{where}: {key}: must be a mapping, got {value!r}")
    unknown = sorted(str(k) for k in value if k not in known)
    if unknown:
        raise StudyError(f"{where}: {key}.{unknown[0]}: unknown key (known: {', '.join(known)})")
    return dict(value)


def parse_tune(where: str, data: Any, scenario, controllers: tuple[str, ...]) -> Tune:
    """The :class:`Tune` of a study's ``tune:`` section; ``where`` (the file) and the key
    start every :class:`StudyError`. ``controllers`` are the study's: exactly one, the
    variant tuned."""
    from hexapod_control.scenario import controller_configs
    sec = _mapping(where, "tune", data, _TUNE_KEYS)
    if len(controllers) != 1:
        raise StudyError(f"{where}: controllers: a tuning study tunes one variant, got {list(controllers)}")
    variant = controllers[0]
    law, cfg = controller_configs(scenario)[variant]
    section = law
    current = dataclasses.asdict(getattr(cfg, section))
    floats = sorted(k for k, v in current.items() if isinstance(v, float))

    raw = sec.get("gains")
    if not isinstance(raw, Mapping) or not raw:
        raise StudyError(f"{where}: tune.gains: must be a non-empty mapping of {section} entry -> "
                         "{bounds: [low, high], scale: log|linear}")
    gains = []
    for name, spec in raw.items():
        key = f"tune.gains.{name}"
        if name not in floats:
            raise StudyError(f"{where}: {key}: unknown gain of {section} (its float entries: {', '.join(floats)})")
        spec = _mapping(where, key, spec, ("bounds", "scale"))
        b = spec.get("bounds")
        if not isinstance(b, (list, tuple)) or len(b) != 2:
            raise StudyError(f"{where}: {key}.bounds: must be [low, high], got {b!r}")
        lo, hi = (_finite(where, f"{key}.bounds", v) for v in b)
        if not lo < hi:
            raise StudyError(f"{where}: {key}.bounds: must be [low, high] with low < high, got {list(b)}")
        scale = spec.get("scale", "linear")
        if scale not in _SCALES:
            raise StudyError(f"{where}: {key}.scale: must be one of {', '.join(_SCALES)}, got {scale!r}")
        if scale == "log" and not lo > 0.0:
            raise StudyError(f"{where}: {key}.bounds: a log scale needs low > 0, got {list(b)}")
        gains.append(Gain(str(name), lo, hi, scale == "log"))

    obj = _mapping(where, "tune.objective", sec.get("objective", {}), _OBJECTIVE_KEYS)
    metric = obj.get("metric", "leg_error_max_m")
    if metric not in METRICS:
        raise StudyError(f"{where}: tune.objective.metric: must be one of {', '.join(METRICS)}, got {metric!r}")
    pct = _finite(where, "tune.objective.percentile", obj.get("percentile", 95.0))
    if not 0.0 <= pct <= 100.0:
        raise StudyError(f"{where}: tune.objective.percentile: must lie in [0, 100], got {pct:g}")
    w = _finite(where, "tune.objective.saturation_weight", obj.get("saturation_weight", 10.0))
    if w < 0.0:
        raise StudyError(f"{where}: tune.objective.saturation_weight: must be >= 0, got {w:g}")
    pen = _finite(where, "tune.objective.failure_penalty_m", obj.get("failure_penalty_m", 1.0))
    if not pen > 0.0:
        raise StudyError(f"{where}: tune.objective.failure_penalty_m: must be > 0, got {pen:g}")

    diverged_term = obj.get("diverged_term", "penalty")
    if diverged_term not in _DIVERGED_TERMS:
        raise StudyError(f"{where}: tune.objective.diverged_term: must be one of {', '.join(_DIVERGED_TERMS)}, "
                         f"got {diverged_term!r}")

    opt = _mapping(where, "tune.optimizer", sec.get("optimizer", {}), _OPTIMIZER_KEYS)
    method = opt.get("method", METHODS[0])
    if method not in METHODS:
        raise StudyError(f"{where}: tune.optimizer.method: must be one of {', '.join(METHODS)}, got {method!r}")
    popsize = _int(where, "tune.optimizer.popsize", opt.get("popsize", 5), 1)
    maxiter = _int(where, "tune.optimizer.maxiter", opt.get("maxiter", 10), 0)
    if "seed" not in opt:
        raise StudyError(f"{where}: tune.optimizer.seed: missing required field")
    seed = _int(where, "tune.optimizer.seed", opt["seed"], 0)
    start = opt.get("start_from_config", True)
    if not isinstance(start, bool):
        raise StudyError(f"{where}: tune.optimizer.start_from_config: must be true or false, got {start!r}")
    config_gains = {g.name: float(current[g.name]) for g in gains}
    if start:
        for g in gains:
            if not g.low <= config_gains[g.name] <= g.high:
                raise StudyError(f"{where}: tune.gains.{g.name}.bounds: the config's value {config_gains[g.name]:g} "
                                 f"lies outside {[g.low, g.high]} (start_from_config needs it inside)")
    return Tune(controller=variant, section=section, gains=tuple(gains), metric=metric, percentile=pct,
                saturation_weight=w, failure_penalty_m=pen, diverged_term=diverged_term, method=method,
                popsize=popsize, maxiter=maxiter,
                seed=seed, start_from_config=start, config_gains=config_gains)


# --------------------------------------------------------------------------- the objective
def plant_term(tune: Tune, row: Mapping[str, Any]) -> float:
    """``J`` of one run's row (m): the metric times ``1 + saturation_weight x saturation
    fraction``, or ``failure_penalty_m`` for a failed, diverged or metric-less run
    (``failure_penalty_m`` + the metric for a diverged one with ``penalty_plus_metric``)."""
    v = row.get(tune.metric)
    if row.get("status") != "ok" or v is None or not math.isfinite(float(v)):
        return tune.failure_penalty_m
    if row.get("diverged"):
        return tune.failure_penalty_m + (float(v) if tune.diverged_term == "penalty_plus_metric" else 0.0)
    sat = row.get("saturation_fraction") or 0.0
    return float(v) * (1.0 + tune.saturation_weight * float(sat))


def objective(tune: Tune, rows: Sequence[Mapping[str, Any]]) -> float:
    """The objective (m) of a gain set from its runs' rows, one per plant:
    ``numpy.percentile`` of :func:`plant_term` at ``tune.percentile`` (linear)."""
    if not rows:
        raise ValueError("objective: no runs")
    return float(np.percentile([plant_term(tune, r) for r in rows], tune.percentile))


def beats(objective_m: float, config_m: float, rtol: float = 1e-9) -> bool:
    """Whether an objective beats the config's: lower by more than ``rtol`` of it (below
    that, the config's gains re-encoded by the optimizer, a few ulps apart)."""
    return objective_m < config_m * (1.0 - rtol)


# --------------------------------------------------------------------------- storage
def _candidate_id(gains: Mapping[str, float] | None) -> str:
    """The candidate name of a gain set (:data:`CONFIG` for the config's): a hash of its
    exact values."""
    if gains is None:
        return CONFIG
    text = json.dumps({k: float(v) for k, v in gains.items()}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class TuneStore(RunStore):
    """``runs.sqlite`` of a tuning study: :class:`~hexapod_tools.study_run.RunStore`'s
    tables and ``evaluations`` keyed by (study_hash, candidate, sample_index)."""

    def __init__(self, path: str | os.PathLike):
        super().__init__(path)
        cols = ", ".join(f"{n} {t}" for n, t in _EVAL_COLUMNS)
        self.db.execute(f"CREATE TABLE IF NOT EXISTS evaluations ({cols}, "
                        "PRIMARY KEY (study_hash, candidate, sample_index))")
        self.db.commit()

    def evaluations(self, study_hash: str) -> dict[tuple[str, int], dict[str, Any]]:
        """The stored runs of ``study_hash`` by (candidate, sample index)."""
        rows = self._select("SELECT * FROM evaluations WHERE study_hash = ?", (study_hash,))
        return {(r["candidate"], int(r["sample_index"])): r for r in rows}

    def delete(self, study_hash: str) -> int:
        """Delete the runs and evaluations of ``study_hash``; how many there were."""
        n = self.db.execute("DELETE FROM evaluations WHERE study_hash = ?", (study_hash,)).rowcount
        self.db.commit()
        return int(n) + super().delete(study_hash)

    def store_evaluation(self, row: Mapping[str, Any], session: int) -> dict[str, Any]:
        """Write one run of a candidate at once (committed); the stored row."""
        return self._insert("evaluations", _EVAL_COLUMNS, row, session)


# --------------------------------------------------------------------------- the engine
class Evaluator:
    """Runs gain sets on the study's plants through the Dask client, each run stored as it
    arrives; the ``workers`` map of the optimizer.

    Parameters
    ----------
    study : Study
        A tuning study.
    client : dask.distributed.Client
        Where the runs go (:func:`hexapod_tools.study_run.start_client`).
    store : TuneStore
        Where the runs are kept; those already in it are not run again.
    session : int
        The session number rows are stored under.
    retries : int
        Re-runs of a task whose worker died.
    on_run : callable, optional
        Called with each new stored row.
    """

    def __init__(self, study: Study, client, store, session: int, *, retries: int = 2,
                 on_run: Callable[[dict], None] | None = None):
        from .study_run import task_specs
        self.study, self.tune = study, study.tune
        self.client, self.store, self.session, self.retries = client, store, session, retries
        self.on_run = on_run
        self.rows = store.evaluations(study.digest)
        self.stored_before = len(self.rows)
        self.ran = 0
        self.order: list[str] = []                       # candidates in the order asked for
        self.gains: dict[str, dict[str, float]] = {}
        self._base = task_specs(study, [(i, self.tune.controller) for i in range(study.n_samples)])

    def _specs(self, cand: str, gains: Mapping[str, float] | None) -> list[dict]:
        """The task specs of the plants ``cand`` still misses (its gains as overrides of
        the variant's section; none for the config's)."""
        out = []
        for base in self._base:
            i = base["sample_index"]
            if (cand, i) in self.rows:
                continue
            spec = copy.deepcopy(base)
            if gains is not None:
                variant = spec["scenario"]["controllers"][self.tune.controller]
                section = dict(variant.get(self.tune.section) or {})
                section.update({k: float(v) for k, v in gains.items()})
                variant[self.tune.section] = section
            spec.update(candidate=cand, gains_json=json.dumps(dict(gains or self.tune.config_gains), sort_keys=True),
                        task_key=f"tune-{self.study.digest}-{cand}-{i}")
            out.append(spec)
        return out

    def run(self, gain_sets: Sequence[Mapping[str, float] | None]) -> list[str]:
        """Run every plant of each gain set (``None``: the config's) that is not stored,
        all in one batch; their candidate names."""
        from .study_run import execute
        cands, specs = [], []
        for gains in gain_sets:
            cand = _candidate_id(gains)
            cands.append(cand)
            if cand not in self.gains:
                self.order.append(cand)
                self.gains[cand] = dict(gains if gains is not None else self.tune.config_gains)
                specs += self._specs(cand, gains)
        by_key = {s["task_key"]: s for s in specs}

        def on_result(row):
            spec = by_key[f"tune-{self.study.digest}-{row['candidate']}-{row['sample_index']}"]
            row = dict(row, gains_json=spec["gains_json"])
            self.rows[(row["candidate"], int(row["sample_index"]))] = self.store.store_evaluation(row, self.session)
            self.ran += 1
            if self.on_run is not None:
                self.on_run(row)

        if specs:
            execute(self.client, specs, on_result, retries=self.retries)
        return cands

    def candidate_rows(self, cand: str) -> list[dict]:
        """The stored runs of ``cand``, by sample index."""
        return [self.rows[(cand, i)] for i in range(self.study.n_samples) if (cand, i) in self.rows]

    def objective_of(self, cand: str) -> float:
        """The objective (m) of a candidate whose plants have all run."""
        return objective(self.tune, self.candidate_rows(cand))

    def __call__(self, z: Sequence[float]) -> float:
        """The objective (m) at the optimizer's point ``z`` (its runs done here if missing)."""
        return self.objective_of(self.run([self.tune.decode(z)])[0])

    def map(self, func: Callable, points) -> list[float]:
        """The optimizer's ``workers``: the runs of all ``points`` in one batch, then
        ``func`` (the optimizer's wrapper of :meth:`__call__`) on each, from the store."""
        points = [np.asarray(p, dtype=float) for p in points]
        self.run([self.tune.decode(p) for p in points])
        return [func(p) for p in points]


def optimize(evaluator: Evaluator) -> Any:
    """Run the tuning's optimizer with ``evaluator``; scipy's result."""
    from scipy.optimize import differential_evolution
    tune = evaluator.tune
    x0 = tune.encode(tune.config_gains) if tune.start_from_config else None
    return differential_evolution(evaluator, [g.bounds for g in tune.gains], popsize=tune.popsize,
                                  maxiter=tune.maxiter, rng=tune.seed, init="latinhypercube", x0=x0,
                                  updating="deferred", workers=evaluator.map, polish=False)


# --------------------------------------------------------------------------- outputs
def _controllers_section(study: Study, gains: Mapping[str, float]) -> dict:
    """The law's section of the scenario's controllers_config files (later files win),
    with ``gains`` in place of its entries."""
    from hexapod_control.scenario import merge
    from hexapod_kinematics.config import read_yaml
    section: dict = {}
    for path in study.scenario.controllers_config:
        section = merge(section, (read_yaml(path) or {}).get(study.tune.section) or {})
    section.update({k: float(v) for k, v in gains.items()})
    return section


def write_proposed(study: Study, gains: Mapping[str, float], objective_m: float, config_objective_m: float,
                   path: pathlib.Path) -> None:
    """``proposed_<variant>.yaml``: the law's section as in ``controllers.yaml`` with the
    proposed gains, headed by a comment with the study and both objectives."""
    import yaml
    tune = study.tune
    head = [f"# Proposed {tune.section} gains of the tuning study {study.name} (hash {study.digest}).",
            f"# Objective: {tune.describe()}, over {study.n_samples} plants of {study.scenario.name}, "
            f"[0, {study.duration_s:g}] s.",
            f"# Proposed {1e3 * objective_m:.6g} mm; the config's gains {1e3 * config_objective_m:.6g} mm.",
            f"# To use them: copy this section over the {tune.section} section of config/controllers.yaml."]
    body = yaml.safe_dump({tune.section: _controllers_section(study, gains)}, sort_keys=False)
    path.write_text("\n".join(head) + "\n" + body)


def _candidate_table(evaluator: Evaluator) -> list[dict]:
    """One entry per candidate in the order asked for: number, name, gains, objective
    (None while a plant is missing), failures, diverged runs, max saturation."""
    out = []
    for k, cand in enumerate(evaluator.order):
        rows = evaluator.candidate_rows(cand)
        complete = len(rows) == evaluator.study.n_samples
        out.append({"number": k, "candidate": cand, "gains": evaluator.gains[cand],
                    "objective_m": evaluator.objective_of(cand) if complete else None,
                    "runs": len(rows), "failed": sum(r["status"] != "ok" for r in rows),
                    "diverged": sum(bool(r["diverged"]) for r in rows if r["status"] == "ok"),
                    "saturation_max": max((r["saturation_fraction"] or 0.0 for r in rows), default=None)})
    return out


def _write_tables(evaluator: Evaluator, table: list[dict], out: pathlib.Path) -> None:
    """``candidates.csv`` and ``evaluations.csv``."""
    import csv
    study, tune = evaluator.study, evaluator.tune
    with open(out / "candidates.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["number", "candidate", *tune.names, "objective_m", "runs", "failed", "diverged",
                    "saturation_max"])
        for e in table:
            w.writerow([e["number"], e["candidate"], *(e["gains"][n] for n in tune.names), e["objective_m"],
                        e["runs"], e["failed"], e["diverged"], e["saturation_max"]])
    qnames = [q.name for q in study.quantities]
    cols = [n for n, _ in _EVAL_COLUMNS if n not in ("study_hash", "gains_json", "values_json")]
    with open(out / "evaluations.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["number", *tune.names, *qnames, *cols, "J_m"])
        for e in table:
            for r in evaluator.candidate_rows(e["candidate"]):
                vals = json.loads(r["values_json"])
                w.writerow([e["number"], *(e["gains"][n] for n in tune.names), *(vals.get(n) for n in qnames),
                            *(r[c] for c in cols), plant_term(tune, r)])


def _write_convergence(table: list[dict], config_m: float | None, path: pathlib.Path) -> None:
    """``convergence.png``: each candidate's objective and the best so far."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    path.parent.mkdir(parents=True, exist_ok=True)
    pts = [(e["number"], 1e3 * e["objective_m"]) for e in table if e["objective_m"] is not None]
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    if pts:
        x, y = zip(*pts)
        ax.plot(x, y, ".", ms=4, alpha=0.6, label="candidate")
        ax.plot(x, np.minimum.accumulate(y), "-", lw=1.2, label="best so far")
    if config_m is not None:
        ax.axhline(1e3 * config_m, color="r", ls="--", lw=0.8, label="config's gains")
    ax.set_yscale("log")
    ax.set_xlabel("candidate (order asked for)")
    ax.set_ylabel("objective (mm)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def comparison_lines(study: Study, config_m: float, proposed_m: float, proposed: Mapping[str, float],
                     proposed_file: str, proposed_is_config: bool = False) -> list[str]:
    """The printed comparison: both gain sets and their objectives on the same plants,
    and whether the proposed gains beat the config's."""
    tune = study.tune

    def gains_text(g):
        return ", ".join(f"{k} = {v:.6g}" for k, v in g.items())
    verdict = "beat" if beats(proposed_m, config_m) else "do not beat"
    change = 100.0 * (proposed_m - config_m) / config_m
    return [f"tuning study {study.name}: {tune.section} gains of variant {tune.controller} on {study.n_samples} "
            f"plants of {study.scenario.name}, [0, {study.duration_s:g}] s",
            f"objective: {tune.describe()}",
            f"config   gains (config/controllers.yaml): objective {1e3 * config_m:.6g} mm; "
            f"{gains_text(tune.config_gains)}",
            f"proposed gains ({proposed_file}): objective {1e3 * proposed_m:.6g} mm; {gains_text(proposed)}",
            f"the proposed gains {verdict} the config's gains ({change:+.3g} % on the objective)"
            + ("; no candidate beat them, the proposal is the config's" if proposed_is_config else "")]


def write_tuning_outputs(evaluator: Evaluator, out: pathlib.Path, *, figures: bool = True,
                         optimizer_message: str = "") -> dict:
    """The tables, the proposed gains file (when the config's and some other candidate's
    runs are complete), summary.json and report.md; the summary."""
    study, tune = evaluator.study, evaluator.tune
    table = _candidate_table(evaluator)
    _write_tables(evaluator, table, out)
    cfg = next((e for e in table if e["candidate"] == CONFIG), None)
    config_m = cfg["objective_m"] if cfg else None
    found = [e for e in table if e["candidate"] != CONFIG and e["objective_m"] is not None]
    best = min(found, key=lambda e: (e["objective_m"], e["number"])) if found else None
    if best is not None and config_m is not None and not beats(best["objective_m"], config_m):
        best = cfg                                   # nothing found beats them: propose the config's
    proposed_file = f"proposed_{tune.controller}.yaml"
    summary: dict[str, Any] = {"study": study.name, "study_hash": study.digest, "scenario": study.scenario.name,
                               "duration_s": study.duration_s, "plants": study.n_samples,
                               "controller": tune.controller, "section": tune.section, "tune": tune.to_dict(),
                               "objective": tune.describe(), "candidates": len(table),
                               "runs_stored": len(evaluator.rows), "optimizer_message": optimizer_message,
                               "config": None if cfg is None else {"gains": tune.config_gains, "objective_m": config_m},
                               "proposed": None if best is None else {"gains": best["gains"],
                                                                      "objective_m": best["objective_m"],
                                                                      "number": best["number"],
                                                                      "candidate": best["candidate"],
                                                                      "file": proposed_file}}
    lines = []
    if best is not None and config_m is not None:
        write_proposed(study, best["gains"], best["objective_m"], config_m, out / proposed_file)
        lines = comparison_lines(study, config_m, best["objective_m"], best["gains"], proposed_file,
                                 best["candidate"] == CONFIG)
        summary["proposed_beats_config"] = beats(best["objective_m"], config_m)
    summary["comparison"] = lines
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    figs = []
    if figures and table:
        figs.append(out / "figures" / "convergence.png")
        _write_convergence(table, config_m, figs[-1])
    _write_tuning_report(evaluator, summary, table, figs, out / "report.md")
    return summary


def _write_tuning_report(evaluator: Evaluator, summary: dict, table: list[dict], figures: list[pathlib.Path],
                         path: pathlib.Path) -> None:
    """``report.md``: the set-up, the comparison, the per-plant terms of both gain sets."""
    study, tune = evaluator.study, evaluator.tune
    lines = [f"# Tuning study {study.name}", "", study.description.strip(), "",
             f"Variant `{tune.controller}` ({tune.section} section), scenario `{study.scenario.name}`, "
             f"[0, {study.duration_s:g}] s per run, {study.n_samples} plants ({study.sampler}, seed {study.seed}); "
             f"{tune.method} (popsize {tune.popsize}, maxiter {tune.maxiter}, seed {tune.seed}); "
             f"{len(table)} candidates, {len(evaluator.rows)} runs stored; study hash `{study.digest}`.", "",
             f"Objective: {tune.describe()}. Diverged: an end stop hit or a leg error above "
             f"{1e3 * study.divergence_bound_m:g} mm.", "", "Decision variables:", ""]
    for g in tune.gains:
        lines.append(f"* `{g.name}` on [{g.low:g}, {g.high:g}]" + (" (log10)" if g.log else ""))
    lines += ["", "Plants (the true plant's uncertain quantities; the controller keeps its nominal model):", ""]
    for q in study.quantities:
        lines.append(f"* `{q.name}`: " + (f"uniform on [{q.low:g}, {q.high:g}]" if q.kind == "uniform"
                                           else f"grid {list(q.values)}"))
    lines += ["", "## Comparison", ""]
    if summary["comparison"]:
        lines += ["```", *summary["comparison"], "```", ""]
        names = [e for e in ("config", "proposed") if summary[e] is not None]
        lines += ["| gains | objective (mm) | " + " | ".join(f"`{n}`" for n in tune.names) + " |",
                  "|---|---|" + "---|" * len(tune.names)]
        for n in names:
            ent = summary[n]
            lines.append(f"| {n} | {1e3 * ent['objective_m']:.6g} | "
                         + " | ".join(f"{ent['gains'][k]:.6g}" for k in tune.names) + " |")
        best_cand = summary["proposed"]["candidate"]
        lines += ["", "Per plant, J (mm):", "", "| plant | " + " | ".join(f"`{q.name}`" for q in study.quantities)
                  + " | config | proposed |", "|---|" + "---|" * (len(study.quantities) + 2)]
        cfg_rows, best_rows = evaluator.candidate_rows(CONFIG), evaluator.candidate_rows(best_cand)
        for rc, rb in zip(cfg_rows, best_rows):
            vals = json.loads(rc["values_json"])
            lines.append(f"| {rc['sample_index']} | " + " | ".join(f"{vals[q.name]:.4g}" for q in study.quantities)
                         + f" | {1e3 * plant_term(tune, rc):.4g} | {1e3 * plant_term(tune, rb):.4g} |")
    else:
        lines.append("Incomplete: the config's gains or every candidate miss runs (`--resume` completes them).")
    failed = [r for r in evaluator.rows.values() if r["status"] != "ok"]
    if failed:
        lines += ["", f"Failed runs ({len(failed)}):", ""]
        lines += [f"* candidate {r['candidate']}, plant {r['sample_index']}: {(r['error'] or '').splitlines()[-1]}"
                  for r in failed[:20]]
    if figures:
        lines += [""] + [f"![{p.stem}](figures/{p.name})" for p in figures]
    path.write_text("\n".join(lines) + "\n")


# --------------------------------------------------------------------------- driver
def run_tuning(study: Study, out_dir: str | os.PathLike, *, workers: int = 2, address: str | None = None,
               resume: bool = False, fresh: bool = False, retries: int = 2, figures: bool = True,
               quiet: bool = False) -> int:
    """Run the tuning study ``study``: the config's gains, then the optimizer, every run
    stored as it arrives; write the outputs and print the comparison.

    Returns the exit status: 0 when the optimizer finished, 130 after Ctrl-C (what finished
    is stored; ``--resume`` replays the optimizer and runs the rest), 2 when stored runs are
    found without ``resume``/``fresh``.
    """
    from .progress import Progress
    from .study_run import close_client, start_client
    if study.tune is None:
        raise StudyError(f"{study.where()}: tune: missing (not a tuning study)")
    out = pathlib.Path(out_dir)
    store = TuneStore(out / "runs.sqlite")
    try:
        if fresh:
            store.delete(study.digest)
        stored = len(store.evaluations(study.digest))
        if stored and not resume:
            print(f"tune: {stored} runs of {study.name} (hash {study.digest}) are stored in {store.path}: "
                  "--resume completes them, --fresh starts over", file=sys.stderr)
            return 2
        session = store.register(study)
        tune = study.tune
        total = tune.max_candidates * study.n_samples
        label = f"tune {study.name}"
        bar = Progress(total, f"{label} ({stored} stored before)", quiet=quiet, unit="runs", decimals=0)
        status, message = 0, ""
        t0 = time.perf_counter()
        client = start_client(workers, address)
        evaluator = None
        try:
            def on_run(row):
                if row["status"] != "ok":
                    bar.write(f"tune: candidate {row['candidate']} plant {row['sample_index']} failed: "
                              f"{(row['error'] or '').splitlines()[-1]}")
                bar.update(evaluator.ran + evaluator.stored_before)

            evaluator = Evaluator(study, client, store, session, retries=retries, on_run=on_run)
            evaluator.run([None])                       # the config's gains, on the same plants
            res = optimize(evaluator)
            message = str(res.message)
        except KeyboardInterrupt:
            status = 130
            bar.write(f"tune: interrupted; {0 if evaluator is None else evaluator.ran} runs stored this time "
                      "(--resume replays the optimizer and runs the rest)")
        finally:
            bar.close()
            close_client(client)
        if evaluator is None:
            return status
        if not quiet:
            print(f"tune {study.name}: ran {evaluator.ran} runs of {len(evaluator.order)} candidates in "
                  f"{time.perf_counter() - t0:.1f} s; {evaluator.stored_before} stored before", file=sys.stderr)
        summary = write_tuning_outputs(evaluator, out, figures=figures, optimizer_message=message)
        if not quiet:
            print("\n".join(summary["comparison"] or ["tune: incomplete, no comparison"]))
            print(f"wrote {out}")
        return status
    finally:
        store.close()
