"""Build the plant of a scenario (config/scenarios/*.yaml), the same way everywhere.

The offline simulator and the plant node both call :func:`plant_from_scenario`, so a
lockstep graph run and a ``simulate`` run of one scenario start from the same plant,
bit for bit. Scenario keys used here (others belong to the trajectory and controllers):

``plant: {profile: paper|realistic, overrides: {...}}``
    the profile of config/plant.yaml, optionally with parameter overrides;
``disturbance: {kind: ..., ...}`` or a name from config/plant.yaml's ``disturbances``;
``seed``: sensor-noise seed (the ``random`` disturbance has its own ``seed`` field);
``initial_pose``: optional (6,) start pose, m and rad (default: the scenario
trajectory's pose at t = 0, or the neutral pose without a trajectory).
"""
from __future__ import annotations

import dataclasses
from typing import Any, Mapping

import numpy as np

from .disturbance import make_disturbance, onset_s
from .params import load_profile
from .plant import HexapodPlant


def plant_from_scenario(scenario: Mapping[str, Any], geometry=None, inertia=None) -> HexapodPlant:
    """A reset :class:`HexapodPlant` for ``scenario``; ValueError names a bad field."""
    from hexapod_kinematics import Geometry, PlatformInertia

    geometry = geometry if geometry is not None else Geometry()
    inertia = inertia if inertia is not None else PlatformInertia()
    plant_cfg = scenario.get('plant') or {}
    if not isinstance(plant_cfg, Mapping):
        raise ValueError('scenario.plant must be a mapping like {profile: paper}')
    unknown = set(plant_cfg) - {'profile', 'overrides'}
    if unknown:
        raise ValueError(f'scenario.plant: unknown key(s) {sorted(unknown)}')
    params = load_profile(str(plant_cfg.get('profile', 'paper')))
    overrides = dict(plant_cfg.get('overrides') or {})
    if overrides:
        names = {f.name for f in dataclasses.fields(params)}
        bad = set(overrides) - names
        if bad:
            raise ValueError(f'scenario.plant.overrides: unknown plant parameter(s) {sorted(bad)}')
        params = dataclasses.replace(params, **overrides)
    seed = scenario.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f'scenario.seed must be a non-negative integer, got {seed!r}')
    try:
        disturbance = make_disturbance(scenario.get('disturbance'))
    except (TypeError, ValueError) as exc:
        raise ValueError(f'scenario.disturbance: {exc}') from None
    plant = HexapodPlant(geometry, inertia, params, disturbance, seed=seed)
    X0 = scenario.get('initial_pose')
    if X0 is None and scenario.get('trajectory') is not None:
        from hexapod_kinematics import make_trajectory
        X0 = make_trajectory(dict(scenario['trajectory'])).evaluate(0.0)[0]
    if X0 is not None:
        X0 = np.asarray(X0, dtype=float)
        if X0.shape != (6,) or not np.all(np.isfinite(X0)):
            raise ValueError(f'scenario.initial_pose must be 6 finite numbers (m, rad), got {X0!r}')
    plant.reset(X0)
    return plant



def disturbance_onset_s(scenario: Mapping[str, Any]) -> float | None:
    """Time the scenario's disturbance starts (s), or None when there is none."""
    return onset_s(make_disturbance(scenario.get('disturbance')).spec)
