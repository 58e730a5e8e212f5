"""The plant of a scenario (:class:`hexapod_kinematics.scenario.Scenario`), built the same
way everywhere.

The offline simulator and the plant node both call :func:`plant_from_scenario`, so a
lockstep graph run and a ``simulate`` run of one scenario start from the same plant, bit
for bit. This module checks the sections the plant owns (``plant``, ``disturbance``,
``seed``) and names the file and key in each error.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from hexapod_kinematics.scenario import DisturbanceSection, PlantSection, Scenario, ScenarioError, load_scenario

from .disturbance import Disturbance, make_disturbance, onset_s
from .params import PlantParams, load_profile
from .plant import HexapodPlant


def plant_params(section: PlantSection, where: str = "scenario") -> PlantParams:
    """The :class:`PlantParams` of a ``plant:`` section (profile, then overrides)."""
    try:
        params = load_profile(section.profile)
    except (ValueError, KeyError) as exc:
        raise ScenarioError(f"{where}: plant.profile: {exc}") from None
    if not section.overrides:
        return params
    names = {f.name for f in dataclasses.fields(params)}
    bad = sorted(set(section.overrides) - names)
    if bad:
        raise ScenarioError(f"{where}: plant.overrides.{bad[0]}: unknown plant parameter")
    try:
        return dataclasses.replace(params, **dict(section.overrides))
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{where}: plant.overrides: {exc}") from None


def disturbance(section: DisturbanceSection, where: str = "scenario") -> Disturbance:
    """The :class:`Disturbance` of a ``disturbance:`` section."""
    try:
        return make_disturbance(section.spec)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{where}: disturbance: {exc}") from None


def with_payload(inertia, payload_mass_kg: float):
    """``inertia`` (a :class:`hexapod_kinematics.PlatformInertia`) carrying a point mass of
    ``payload_mass_kg`` (kg) at its centre of mass: the mass grows, the principal moments
    about that point do not; ``inertia`` itself when the payload is 0."""
    if not payload_mass_kg:
        return inertia
    return dataclasses.replace(inertia, mass_kg=inertia.mass_kg + float(payload_mass_kg))


def build_plant(plant: PlantSection, dist: DisturbanceSection, seed: int, start_pose=None, *,
                geometry=None, inertia=None, where: str = "scenario") -> HexapodPlant:
    """A :class:`HexapodPlant` reset at rest at ``start_pose`` ((6,), m and rad; None: the
    neutral pose); ``plant.payload_mass_kg`` is added to the platform's mass
    (:func:`with_payload`)."""
    from hexapod_kinematics import Geometry, PlatformInertia

    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"{where}: seed: must be an integer >= 0, got {seed!r}")
    inertia = with_payload(inertia if inertia is not None else PlatformInertia(), plant.payload_mass_kg)
    result = HexapodPlant(geometry if geometry is not None else Geometry(), inertia,
                          plant_params(plant, where), disturbance(dist, where), seed=seed)
    result.reset(None if start_pose is None else np.asarray(start_pose, dtype=float))
    return result


def plant_from_scenario(scenario: Scenario, geometry=None, inertia=None) -> HexapodPlant:
    """The scenario's plant, at rest at ``initial_pose`` or else the trajectory's pose at
    t = 0."""
    start = (scenario.initial_pose if scenario.initial_pose is not None
             else scenario.trajectory.build().evaluate(0.0)[0])
    return build_plant(scenario.plant, scenario.disturbance, scenario.seed, start,
                       geometry=geometry, inertia=inertia, where=scenario.where())


def plant_from_parameters(scenario_file: str, profile: str, disturbance_name: str, seed: int,
                          geometry=None) -> tuple[HexapodPlant, DisturbanceSection]:
    """The plant node's plant and its disturbance section: the scenario file's when one is
    given, else of ``profile``, ``disturbance_name`` and ``seed`` (errors name
    ``parameters``), at rest at the neutral pose."""
    if scenario_file:
        scenario = load_scenario(scenario_file)
        return plant_from_scenario(scenario, geometry=geometry), scenario.disturbance
    section = DisturbanceSection(disturbance_name)
    return build_plant(PlantSection(profile), section, seed, geometry=geometry, where="parameters"), section


def check_plant(scenario: Scenario) -> None:
    """Check the plant's sections of ``scenario`` (ScenarioError naming file and key)."""
    plant_params(scenario.plant, scenario.where())
    disturbance(scenario.disturbance, scenario.where())


def disturbance_onset_s(section: DisturbanceSection) -> float | None:
    """Time the disturbance starts (s), or None when there is none."""
    return onset_s(make_disturbance(section.spec).spec)
