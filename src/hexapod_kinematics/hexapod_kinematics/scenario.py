"""A scenario file (``config/scenarios/NAME.yaml``), parsed once into frozen dataclasses.

This module checks the file's shape and the parts this package owns (the run's
timing, the trajectory, the start pose); each other section is checked by the package
that uses it, on the typed part it receives:

* ``plant``, ``disturbance``, ``seed``: :func:`hexapod_plant.scenario.plant_from_scenario`;
* ``controllers_config``, ``controllers``: :func:`hexapod_control.scenario.controller_configs`;
* all of them at once, before anything runs: :func:`hexapod_tools.simulate.load_scenario`
  (the offline simulator and the graph's bring-up).

Every error is a :class:`ScenarioError` whose message starts with the file and the key::

    config/scenarios/bad.yaml: duration_s: must be > 0, got -1

The file::

    name: paper_sim                  # optional, default the file stem
    description: free text           # optional
    duration_s: 100.0                # > 0, s
    seed: 0                          # int >= 0, the plant's sensor noise
    control_period_s: 0.002          # optional, > 0, s
    plant: {profile: paper, overrides: {...}}   # config/plant.yaml profile (+ parameters)
    #   plant.payload_mass_kg: optional, >= 0 kg, a point mass at the platform's centre
    #   added to the true plant's platform (weight and translational inertia); the
    #   controllers keep their nominal platform
    disturbance: paper               # a name in config/plant.yaml, or {kind: ..., ...}
    trajectory: {type: paper_sim}    # hexapod_kinematics.make_trajectory spec
    initial_pose: [x, y, z, psi_x, psi_y, psi_z]   # optional, m and rad
    controllers_config: controllers.yaml   # optional; a list merges files in order
    controllers:                     # variant name -> {law, section overrides}
      ncfs: {law: ncfs}
      ncfs_paper_gains: {law: ncfs, ncfs: {switching_gain_m_s3: 1.2}}
"""
from __future__ import annotations

import copy
import dataclasses
import math
import os
import pathlib
import types
from typing import Any, Mapping

from .config import ConfigError, config_file, find_named_file, read_named_yaml

__all__ = ["Scenario", "PlantSection", "DisturbanceSection", "TrajectorySection", "ControllerVariant",
           "ScenarioError", "LAWS", "find_scenario", "load_scenario", "parse_scenario"]

#: The control laws a variant can name.
LAWS = ("ncfs", "ncfo", "pid")
_TOP_KEYS = ("name", "description", "duration_s", "seed", "control_period_s", "plant", "disturbance",
             "trajectory", "initial_pose", "controllers_config", "controllers")


class ScenarioError(ValueError):
    """A scenario is invalid; the message names the file and the key."""


def _frozen(value: Any) -> Any:
    """A read-only deep copy: mappings become MappingProxyType, lists tuples."""
    if isinstance(value, Mapping):
        return types.MappingProxyType({str(k): _frozen(v) for k, v in value.items()})
    if isinstance(value, (list, tuple)):
        return tuple(_frozen(v) for v in value)
    return value


def _thawed(value: Any) -> Any:
    """The plain dict/list form of :func:`_frozen`'s result (YAML- and JSON-ready)."""
    if isinstance(value, Mapping):
        return {k: _thawed(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [_thawed(v) for v in value]
    return value


@dataclasses.dataclass(frozen=True)
class PlantSection:
    """``plant:``: the config/plant.yaml profile and parameter overrides (checked by
    hexapod_plant), and ``payload_mass_kg`` (kg, >= 0, checked here): a point mass at the
    platform's centre of mass carried by the true plant only."""
    profile: str = "paper"
    overrides: Mapping[str, Any] = dataclasses.field(default_factory=lambda: _frozen({}))
    payload_mass_kg: float = 0.0


@dataclasses.dataclass(frozen=True)
class DisturbanceSection:
    """``disturbance:``: a name of config/plant.yaml's ``disturbances`` or a mapping
    ``{kind: ..., ...}`` (checked by hexapod_plant)."""
    spec: str | Mapping[str, Any] = "none"


@dataclasses.dataclass(frozen=True)
class TrajectorySection:
    """``trajectory:``: a :func:`hexapod_kinematics.make_trajectory` spec, checked here."""
    spec: Mapping[str, Any]

    def as_dict(self) -> dict:
        """The spec as a plain dict (make_trajectory's input)."""
        return _thawed(self.spec)

    def build(self):
        """The :class:`hexapod_kinematics.Trajectory` of this spec."""
        from .trajectories import make_trajectory
        return make_trajectory(self.as_dict())


@dataclasses.dataclass(frozen=True)
class ControllerVariant:
    """One entry of ``controllers:``: its law and the controllers.yaml sections it
    overrides (checked by hexapod_control)."""
    name: str
    law: str
    overrides: Mapping[str, Mapping[str, Any]]


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A parsed scenario; see the module docstring for the file's keys and units."""
    name: str
    duration_s: float
    seed: int
    trajectory: TrajectorySection
    control_period_s: float = 0.002
    plant: PlantSection = PlantSection()
    disturbance: DisturbanceSection = DisturbanceSection()
    initial_pose: tuple[float, ...] | None = None
    controllers_config: tuple[pathlib.Path, ...] = ()
    controllers: Mapping[str, ControllerVariant] = dataclasses.field(default_factory=lambda: _frozen({}))
    description: str = ""
    path: pathlib.Path | None = None

    def where(self) -> str:
        """What error messages name: the file, or ``scenario NAME`` without one."""
        return str(self.path) if self.path is not None else f"scenario {self.name}"

    def error(self, key: str, message: str) -> ScenarioError:
        """A ScenarioError ``<file>: <key>: <message>``."""
        return ScenarioError(f"{self.where()}: {key}: {message}")

    def variant(self, name: str) -> ControllerVariant:
        """The variant ``name`` of ``controllers:``; ScenarioError listing them if absent."""
        if name not in self.controllers:
            raise self.error("controllers", f"no variant {name!r} (have {sorted(self.controllers)})")
        return self.controllers[name]

    def to_dict(self) -> dict:
        """The file's form (plain dicts and lists): to edit and parse again."""
        plant: dict[str, Any] = {"profile": self.plant.profile, "overrides": _thawed(self.plant.overrides)}
        if self.plant.payload_mass_kg:
            plant["payload_mass_kg"] = self.plant.payload_mass_kg
        out: dict[str, Any] = {"name": self.name, "duration_s": self.duration_s, "seed": self.seed,
                               "control_period_s": self.control_period_s,
                               "plant": plant,
                               "disturbance": _thawed(self.disturbance.spec),
                               "trajectory": _thawed(self.trajectory.spec),
                               "controllers_config": [str(p) for p in self.controllers_config],
                               "controllers": {n: dict(_thawed(v.overrides), law=v.law)
                                               for n, v in self.controllers.items()}}
        if self.initial_pose is not None:
            out["initial_pose"] = list(self.initial_pose)
        if self.description:
            out["description"] = self.description
        return out


def find_scenario(name_or_path: str | os.PathLike) -> pathlib.Path:
    """A scenario file: ``name_or_path`` when it exists, else ``config/scenarios/NAME.yaml``."""
    try:
        return find_named_file(name_or_path, "scenarios", "scenario")
    except ConfigError as exc:
        raise ScenarioError(str(exc)) from None


def load_scenario(name_or_path: str | os.PathLike) -> Scenario:
    """Read and parse a scenario file (a path, or a name in ``config/scenarios/``)."""
    try:
        path, data = read_named_yaml(name_or_path, "scenarios", "scenario")
    except ConfigError as exc:
        raise ScenarioError(str(exc)) from None
    return parse_scenario(data, path)


def _number(where: str, data: Mapping, key: str, *, default: float | None = None) -> float:
    if key not in data:
        if default is None:
            raise ScenarioError(f"{where}: {key}: missing required field")
        return default
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise ScenarioError(f"{where}: {key}: must be a finite number, got {value!r}")
    if not float(value) > 0.0:
        raise ScenarioError(f"{where}: {key}: must be > 0, got {value!r}")
    return float(value)


def parse_scenario(data: Any, path: str | os.PathLike | None = None) -> Scenario:
    """The :class:`Scenario` of a scenario file's mapping (``path`` names it in errors)."""
    path = pathlib.Path(path) if path is not None else None
    name = path.stem if path is not None else "<unnamed>"
    where = str(path) if path is not None else "scenario"
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{where}: the top level must be a mapping, got {type(data).__name__}")
    data = copy.deepcopy(dict(data))
    unknown = sorted(str(k) for k in data if k not in _TOP_KEYS)
    if unknown:
        raise ScenarioError(f"{where}: {unknown[0]}: unknown key (known: {', '.join(_TOP_KEYS)})")
    name = data.get("name", name)
    if not isinstance(name, str) or not name:
        raise ScenarioError(f"{where}: name: must be a non-empty string, got {name!r}")
    if path is None:
        where = f"scenario {name}"
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError(f"{where}: description: must be a string")
    duration_s = _number(where, data, "duration_s")
    period_s = _number(where, data, "control_period_s", default=0.002)
    if "seed" not in data:
        raise ScenarioError(f"{where}: seed: missing required field")
    seed = data["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"{where}: seed: must be an integer >= 0, got {seed!r}")

    plant = data.get("plant", {"profile": "paper"})
    if not isinstance(plant, Mapping) or "profile" not in plant:
        raise ScenarioError(f"{where}: plant: must be a mapping with 'profile', got {plant!r}")
    extra = sorted(set(plant) - {"profile", "overrides", "payload_mass_kg"})
    if extra:
        raise ScenarioError(f"{where}: plant.{extra[0]}: unknown key (profile, overrides, payload_mass_kg)")
    if not isinstance(plant["profile"], str):
        raise ScenarioError(f"{where}: plant.profile: must be a profile name, got {plant['profile']!r}")
    overrides = plant.get("overrides") or {}
    if not isinstance(overrides, Mapping):
        raise ScenarioError(f"{where}: plant.overrides: must be a mapping of plant parameters")
    payload = plant.get("payload_mass_kg", 0.0)
    if (isinstance(payload, bool) or not isinstance(payload, (int, float)) or not math.isfinite(payload)
            or payload < 0.0):
        raise ScenarioError(f"{where}: plant.payload_mass_kg: must be a finite number >= 0 (kg), got {payload!r}")

    disturbance = data.get("disturbance", "none")
    if not isinstance(disturbance, (str, Mapping)):
        raise ScenarioError(f"{where}: disturbance: must be a name or a mapping, got {disturbance!r}")

    trajectory = data.get("trajectory")
    if not isinstance(trajectory, Mapping):
        raise ScenarioError(f"{where}: trajectory: missing or not a mapping")
    from .trajectories import make_trajectory
    try:
        make_trajectory(dict(trajectory))
    except (ValueError, TypeError, KeyError) as exc:
        raise ScenarioError(f"{where}: trajectory: {exc}") from None

    initial_pose = data.get("initial_pose")
    if initial_pose is not None:
        ok = (isinstance(initial_pose, (list, tuple)) and len(initial_pose) == 6
              and all(not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
                      for v in initial_pose))
        if not ok:
            raise ScenarioError(f"{where}: initial_pose: must be 6 finite numbers (m, rad), got {initial_pose!r}")
        initial_pose = tuple(float(v) for v in initial_pose)

    names = data.get("controllers_config", "controllers.yaml")
    if isinstance(names, str):
        names = [names]
    if not isinstance(names, (list, tuple)) or not names or not all(isinstance(n, str) for n in names):
        raise ScenarioError(f"{where}: controllers_config: must be a file name or a non-empty list of them, "
                            f"got {names!r}")
    files = tuple(config_file(n) for n in names)
    for f in files:
        if not f.is_file():
            raise ScenarioError(f"{where}: controllers_config: no such file {f}")

    controllers = data.get("controllers")
    if not isinstance(controllers, Mapping) or not controllers:
        raise ScenarioError(f"{where}: controllers: must be a non-empty mapping of variant name -> "
                            "{law, section overrides}")
    variants = {}
    for vname, var in controllers.items():
        key = f"controllers.{vname}"
        if not isinstance(var, Mapping):
            raise ScenarioError(f"{where}: {key}: must be a mapping")
        law = var.get("law", vname if vname in LAWS else None)
        if law not in LAWS:
            raise ScenarioError(f"{where}: {key}.law: must be one of {', '.join(LAWS)}, got {law!r}")
        sections = {k: v for k, v in var.items() if k != "law"}
        for section, over in sections.items():
            if not isinstance(over, Mapping):
                raise ScenarioError(f"{where}: {key}.{section}: must be a mapping of overrides")
        variants[str(vname)] = ControllerVariant(str(vname), law, _frozen(sections))

    return Scenario(name=name, duration_s=duration_s, seed=seed, control_period_s=period_s,
                    trajectory=TrajectorySection(_frozen(trajectory)),
                    plant=PlantSection(plant["profile"], _frozen(overrides), float(payload)),
                    disturbance=DisturbanceSection(_frozen(disturbance)),
                    initial_pose=initial_pose, controllers_config=files,
                    controllers=types.MappingProxyType(variants), description=description, path=path)
