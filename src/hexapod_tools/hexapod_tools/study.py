"""A robustness study file (``config/studies/NAME.yaml``), parsed once into frozen dataclasses.

A study runs one base scenario many times, each run with the true plant's uncertain
quantities drawn from ranges or grids, while the controllers keep their nominal models
(config/controllers.yaml); :mod:`hexapod_tools.study_run` runs it.

Every error is a :class:`StudyError` whose message starts with the file and the key::

    config/studies/bad.yaml: uncertain.plant.colour: unknown plant parameter ...

The file::

    name: smoke                      # optional, default the file stem
    description: free text           # optional
    scenario: paper_sim_nominal      # a config/scenarios name or a path
    controllers: [ncfs, pid]         # variants of the scenario's controllers
    duration_s: 2.0                  # > 0, s (overrides the scenario's)
    samples: 4                       # draws of the uniform quantities (int >= 1)
    seed: 0                          # int >= 0: the sampler's; the runs keep the scenario's
    sampler: lhs                     # lhs | sobol (scipy.stats.qmc; sobol: samples a power of 2)
    divergence_bound_m: 0.01         # > 0, m: a run with a leg error above it has diverged
    uncertain:                       # quantity -> {uniform: [low, high]} | {grid: [v, ...]}
      plant.bulk_modulus_pa: {uniform: [483.0e6, 897.0e6]}
      plant.payload_mass_kg: {uniform: [0.0, 500.0]}
      disturbance.amplitude_n: {grid: [0.0, 2500.0, 5000.0]}
      command_delay_s: {uniform: [0.0, 1.0e-3]}

Quantities: ``plant.<name>`` a float parameter of :class:`hexapod_plant.params.PlantParams`
(put into the scenario's ``plant.overrides``) or ``plant.payload_mass_kg`` (the
scenario's payload); ``disturbance.<name>`` a float field of the scenario's disturbance
that its kind uses (``amplitude_n`` of ``paper``, ...); ``command_delay_s`` the
sample-to-command delay of :func:`hexapod_tools.simulate.run_scenario`, below the
control period, not compensated by the controllers.

The samples: ``samples`` points of the uniform quantities (a scrambled design of
``sampler`` seeded with ``seed``), crossed with every combination of the grids (the grid
outermost): ``samples * prod(len(grid))`` samples, index ``i`` = ``grid_index * samples +
draw``. Every sample's plant is checked when the file is parsed, before any run.

A ``tune:`` section makes the file a tuning study: its samples are the plants every
candidate gain set is run on (:mod:`hexapod_tools.tuning` describes the section).
"""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import os
import pathlib
import types
from typing import Any, Mapping

import numpy as np

from hexapod_kinematics.scenario import Scenario, ScenarioError

__all__ = ["Study", "Quantity", "StudyError", "SAMPLERS", "load_study", "parse_study"]

#: The samplers of ``sampler:`` (scipy.stats.qmc).
SAMPLERS = ("lhs", "sobol")
_TOP_KEYS = ("name", "description", "scenario", "controllers", "duration_s", "samples", "seed", "sampler",
             "divergence_bound_m", "uncertain", "tune")
#: The DisturbanceSpec fields each disturbance kind uses (a study varies only those).
_DISTURBANCE_FIELDS = {"paper": ("onset_s", "amplitude_n", "omega_rad_s"),
                       "payload_step": ("mass_kg", "t0_s", "ramp_s"),
                       "random": ("std_n", "bandwidth_hz")}
_DELAY = "command_delay_s"
_PAYLOAD = "payload_mass_kg"


class StudyError(ValueError):
    """A study is invalid; the message names the file and the key."""


@dataclasses.dataclass(frozen=True)
class Quantity:
    """One uncertain quantity: ``uniform`` on ``[low, high]`` or a ``grid`` of values.

    ``name`` is the study file's key (``plant.bulk_modulus_pa``, ``disturbance.amplitude_n``,
    ``command_delay_s``); its unit is the name's suffix.
    """
    name: str
    kind: str
    low: float
    high: float
    values: tuple[float, ...] = ()

    @property
    def section(self) -> str:
        """``plant``, ``disturbance`` or ``command_delay_s``."""
        return self.name.split(".", 1)[0]

    @property
    def field(self) -> str:
        """The parameter's name within its section (the name itself for the delay)."""
        return self.name.split(".", 1)[-1]


@dataclasses.dataclass(frozen=True)
class Study:
    """A parsed study; see the module docstring for the file's keys and units."""
    name: str
    scenario: Scenario
    controllers: tuple[str, ...]
    duration_s: float
    samples: int
    seed: int
    sampler: str
    divergence_bound_m: float
    quantities: tuple[Quantity, ...]
    points: np.ndarray = dataclasses.field(repr=False, compare=False)
    digest: str = ""
    description: str = ""
    path: pathlib.Path | None = None
    tune: Any = None                   # a hexapod_tools.tuning.Tune for a tuning study, else None

    @property
    def n_samples(self) -> int:
        """Samples of the study (rows of :attr:`points`)."""
        return int(self.points.shape[0])

    @property
    def n_runs(self) -> int:
        """Runs of the study: every sample with every controller."""
        return self.n_samples * len(self.controllers)

    def where(self) -> str:
        """What error messages name: the file, or ``study NAME`` without one."""
        return str(self.path) if self.path is not None else f"study {self.name}"

    def values(self, index: int) -> dict[str, float]:
        """The uncertain quantities of sample ``index``, by name."""
        return {q.name: float(v) for q, v in zip(self.quantities, self.points[index])}

    def run_inputs(self, index: int) -> tuple[Scenario, float]:
        """``(scenario, command_delay_s)`` of sample ``index``: the base scenario with that
        sample's true plant, and the delay to run it with (s)."""
        return apply_values(self.scenario, self.values(index))

    def to_dict(self) -> dict:
        """The file's form (plain dicts and lists), with the base scenario as its name."""
        unc = {q.name: ({"uniform": [q.low, q.high]} if q.kind == "uniform" else {"grid": list(q.values)})
               for q in self.quantities}
        return {"name": self.name, "description": self.description,
                "scenario": str(self.scenario.path) if self.scenario.path else self.scenario.name,
                "controllers": list(self.controllers), "duration_s": self.duration_s, "samples": self.samples,
                "seed": self.seed, "sampler": self.sampler, "divergence_bound_m": self.divergence_bound_m,
                "uncertain": unc, **({"tune": self.tune.to_dict()} if self.tune is not None else {})}


def _resolved_disturbance(scenario: Scenario) -> dict:
    """The scenario's disturbance as a DisturbanceSpec mapping (a name is looked up)."""
    from hexapod_plant.disturbance import make_disturbance
    return dataclasses.asdict(make_disturbance(scenario.disturbance.spec).spec)


def apply_values(scenario: Scenario, values: Mapping[str, float]) -> tuple[Scenario, float]:
    """``(scenario, command_delay_s)``: ``scenario`` with ``values`` (quantity name -> value)
    in its plant and disturbance sections, and the delay among them (s, 0 without)."""
    plant = scenario.plant
    overrides = dict(plant.overrides)
    payload = plant.payload_mass_kg
    dist = None
    delay_s = 0.0
    for name, v in values.items():
        section, _, field = name.partition(".")
        if section == _DELAY:
            delay_s = float(v)
        elif section == "plant" and field == _PAYLOAD:
            payload = float(v)
        elif section == "plant":
            overrides[field] = float(v)
        else:
            dist = _resolved_disturbance(scenario) if dist is None else dist
            dist[field] = float(v)
    out = dataclasses.replace(scenario, plant=dataclasses.replace(plant, overrides=types.MappingProxyType(overrides),
                                                                  payload_mass_kg=payload))
    if dist is not None:
        out = dataclasses.replace(out, disturbance=dataclasses.replace(
            scenario.disturbance, spec=types.MappingProxyType(dist)))
    return out, delay_s


def load_study(name_or_path: str | os.PathLike) -> Study:
    """Read, parse and check a study file (a path, or a name in ``config/studies/``)."""
    from hexapod_kinematics.config import ConfigError, read_named_yaml
    try:
        path, data = read_named_yaml(name_or_path, "studies", "study")
    except ConfigError as exc:
        raise StudyError(str(exc)) from None
    return parse_study(data, path)


def _finite(where: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise StudyError(f"{where}: {key}: must be a finite number, got {value!r}")
    return float(value)


def _int(where: str, key: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise StudyError(f"{where}: {key}: must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _quantity(where: str, scenario: Scenario, name: Any, spec: Any) -> Quantity:
    """A checked :class:`Quantity` of ``uncertain.<name>``."""
    from hexapod_plant.params import PlantParams
    key = f"uncertain.{name}"
    if not isinstance(name, str):
        raise StudyError(f"{where}: {key}: the name must be a string")
    section, _, field = name.partition(".")
    if section == _DELAY and not field:
        pass
    elif section == "plant" and field:
        floats = sorted(f.name for f in dataclasses.fields(PlantParams) if isinstance(f.default, float))
        if field != _PAYLOAD and field not in floats:
            raise StudyError(f"{where}: {key}: unknown plant parameter (float ones: {_PAYLOAD}, "
                             f"{', '.join(floats)})")
    elif section == "disturbance" and field:
        kind = _resolved_disturbance(scenario)["kind"]
        used = _DISTURBANCE_FIELDS.get(kind, ())
        if field not in used:
            raise StudyError(f"{where}: {key}: the scenario's disturbance ({kind}) has no such field "
                             f"(its fields: {', '.join(used) or 'none'})")
    else:
        raise StudyError(f"{where}: {key}: unknown quantity (plant.<parameter>, disturbance.<field> "
                         f"or {_DELAY})")
    if not isinstance(spec, Mapping) or len(spec) != 1 or next(iter(spec)) not in ("uniform", "grid"):
        raise StudyError(f"{where}: {key}: must be {{uniform: [low, high]}} or {{grid: [value, ...]}}, got {spec!r}")
    kind, vals = next(iter(spec.items()))
    if not isinstance(vals, (list, tuple)) or not vals:
        raise StudyError(f"{where}: {key}.{kind}: must be a non-empty list of numbers, got {vals!r}")
    vals = tuple(_finite(where, f"{key}.{kind}", v) for v in vals)
    if kind == "uniform" and (len(vals) != 2 or not vals[0] < vals[1]):
        raise StudyError(f"{where}: {key}.uniform: must be [low, high] with low < high, got {list(vals)}")
    if kind == "grid" and len(set(vals)) != len(vals):
        raise StudyError(f"{where}: {key}.grid: values must be distinct, got {list(vals)}")
    if field == _PAYLOAD and min(vals) < 0.0:
        raise StudyError(f"{where}: {key}.{kind}: a payload must be >= 0 kg, got {list(vals)}")
    if kind == "uniform":
        return Quantity(name, kind, vals[0], vals[1])
    return Quantity(name, kind, min(vals), max(vals), vals)


def _points(quantities: tuple[Quantity, ...], samples: int, sampler: str, seed: int) -> np.ndarray:
    """The samples (rows) of the quantities (columns): the uniform draws crossed with the
    grids, the grid outermost (module docstring)."""
    from scipy.stats import qmc
    uni = [i for i, q in enumerate(quantities) if q.kind == "uniform"]
    grids = [i for i, q in enumerate(quantities) if q.kind == "grid"]
    if uni:
        engine = (qmc.LatinHypercube(d=len(uni), rng=seed) if sampler == "lhs"
                  else qmc.Sobol(d=len(uni), scramble=True, rng=seed))
        unit = engine.random(samples)
        draws = qmc.scale(unit, [quantities[i].low for i in uni], [quantities[i].high for i in uni])
    else:
        draws = np.zeros((samples, 0))
    combos = [()]
    for i in grids:
        combos = [c + (v,) for c in combos for v in quantities[i].values]
    out = np.empty((len(combos) * samples, len(quantities)))
    for g, combo in enumerate(combos):
        rows = slice(g * samples, (g + 1) * samples)
        for col, i in enumerate(uni):
            out[rows, i] = draws[:, col]
        for v, i in zip(combo, grids):
            out[rows, i] = v
    out.setflags(write=False)
    return out


def _digest(data: Mapping, scenario: Scenario) -> str:
    """The study's hash: its file's content, the base scenario's and the config files both
    read (plant profiles, controller gains); a change to any gives a new hash."""
    from hexapod_plant.params import default_config_path
    h = hashlib.sha256()
    h.update(json.dumps(data, sort_keys=True, default=str).encode())
    h.update(json.dumps(scenario.to_dict(), sort_keys=True, default=str).encode())
    for f in (*scenario.controllers_config, pathlib.Path(default_config_path())):
        h.update(pathlib.Path(f).read_bytes())
    return h.hexdigest()[:16]


def parse_study(data: Any, path: str | os.PathLike | None = None) -> Study:
    """The :class:`Study` of a study file's mapping (``path`` names it in errors); the base
    scenario and every sample's plant are checked here."""
    from hexapod_plant.scenario import check_plant

    from .simulate import load_scenario
    path = pathlib.Path(path) if path is not None else None
    where = str(path) if path is not None else "study"
    if not isinstance(data, Mapping):
        raise StudyError(f"{where}: the top level must be a mapping, got {type(data).__name__}")
    data = copy.deepcopy(dict(data))
    unknown = sorted(str(k) for k in data if k not in _TOP_KEYS)
    if unknown:
        raise StudyError(f"{where}: {unknown[0]}: unknown key (known: {', '.join(_TOP_KEYS)})")
    for key in ("scenario", "controllers", "duration_s", "seed", "divergence_bound_m", "uncertain"):
        if key not in data:
            raise StudyError(f"{where}: {key}: missing required field")
    name = data.get("name", path.stem if path is not None else "")
    if not isinstance(name, str) or not name or "/" in name:
        raise StudyError(f"{where}: name: must be a non-empty string without '/', got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise StudyError(f"{where}: description: must be a string")

    ref = data["scenario"]
    if not isinstance(ref, str) or not ref:
        raise StudyError(f"{where}: scenario: must be a scenario name or path, got {ref!r}")
    if path is not None and ref.endswith((".yaml", ".yml")) and not pathlib.Path(ref).is_absolute():
        near = path.parent / ref                     # a relative path: beside the study file first
        ref = str(near) if near.is_file() else ref
    try:
        scenario = load_scenario(ref)
    except ScenarioError as exc:
        raise StudyError(f"{where}: scenario: {exc}") from None

    ctls = data["controllers"]
    if isinstance(ctls, str):
        ctls = [ctls]
    if not isinstance(ctls, (list, tuple)) or not ctls or not all(isinstance(c, str) for c in ctls):
        raise StudyError(f"{where}: controllers: must be a non-empty list of variant names, got {ctls!r}")
    for c in ctls:
        if c not in scenario.controllers:
            raise StudyError(f"{where}: controllers: {c!r} is not a variant of scenario {scenario.name} "
                             f"(have {sorted(scenario.controllers)})")
    if len(set(ctls)) != len(ctls):
        raise StudyError(f"{where}: controllers: names must be distinct, got {list(ctls)}")

    duration_s = _finite(where, "duration_s", data["duration_s"])
    if not duration_s > 0.0:
        raise StudyError(f"{where}: duration_s: must be > 0, got {data['duration_s']!r}")
    bound_m = _finite(where, "divergence_bound_m", data["divergence_bound_m"])
    if not bound_m > 0.0:
        raise StudyError(f"{where}: divergence_bound_m: must be > 0, got {data['divergence_bound_m']!r}")
    seed = _int(where, "seed", data["seed"], 0)
    sampler = data.get("sampler", "lhs")
    if sampler not in SAMPLERS:
        raise StudyError(f"{where}: sampler: must be one of {', '.join(SAMPLERS)}, got {sampler!r}")

    unc = data["uncertain"]
    if not isinstance(unc, Mapping) or not unc:
        raise StudyError(f"{where}: uncertain: must be a non-empty mapping of quantity -> "
                         "{uniform: [low, high]} | {grid: [...]}")
    quantities = tuple(_quantity(where, scenario, n, s) for n, s in unc.items())
    has_uniform = any(q.kind == "uniform" for q in quantities)
    if "samples" not in data and has_uniform:
        raise StudyError(f"{where}: samples: missing required field (the draws of the uniform quantities)")
    samples = _int(where, "samples", data.get("samples", 1), 1)
    if not has_uniform and samples != 1:
        raise StudyError(f"{where}: samples: must be 1 (or absent) when every quantity is a grid, got {samples}")
    if sampler == "sobol" and samples & (samples - 1):
        raise StudyError(f"{where}: samples: sobol needs a power of 2 (balance), got {samples}")

    for q in quantities:                           # the delay: below the period
        if q.name == _DELAY and not (q.low >= 0.0 and q.high < scenario.control_period_s):
            raise StudyError(f"{where}: uncertain.{_DELAY}: must lie in [0, control_period_s = "
                             f"{scenario.control_period_s}) s, got [{q.low}, {q.high}]")
    points = _points(quantities, samples, sampler, seed)
    for i, row in enumerate(points):                # every sample's plant, before any run
        values = {q.name: float(v) for q, v in zip(quantities, row)}
        try:
            check_plant(apply_values(scenario, values)[0])
        except ScenarioError as exc:
            detail = str(exc).split(": ", 1)[-1]
            raise StudyError(f"{where}: uncertain: sample {i} {values}: {detail}") from None

    tune = None
    if "tune" in data:
        from .tuning import parse_tune
        tune = parse_tune(where, data["tune"], scenario, tuple(ctls))

    return Study(name=name, scenario=scenario, controllers=tuple(ctls), duration_s=duration_s, samples=samples,
                 seed=seed, sampler=sampler, divergence_bound_m=bound_m, quantities=quantities, points=points,
                 digest=_digest(data, scenario), description=description, path=path, tune=tune)
