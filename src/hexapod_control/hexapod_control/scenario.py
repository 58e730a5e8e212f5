"""The controllers of a scenario (:class:`hexapod_kinematics.scenario.Scenario`): its
``controllers_config`` files and ``controllers`` variants as :class:`ControllerConfig`.

The offline simulator and the controller node both build a variant's configuration
here, so a lockstep graph run uses the gains a ``simulate`` run of the same variant uses.
"""
from __future__ import annotations

import copy
import math
from typing import Any, Mapping

from hexapod_kinematics.config import ConfigError, read_yaml
from hexapod_kinematics.scenario import Scenario, ScenarioError

from .mode_switch import MODES
from .params import ControllerConfig, with_nominal_hydraulics

#: The controllers.yaml sections a variant may override.
SECTIONS = ("hydraulics", "estimators", "ncfs", "ncfo", "pid")


def merge(base: Mapping, over: Mapping) -> dict:
    """``base`` with ``over``'s entries, nested mappings merged (plain dicts, deep copies)."""
    out = {k: merge({}, v) if isinstance(v, Mapping) else copy.deepcopy(v) for k, v in base.items()}
    for key, value in over.items():
        if isinstance(value, Mapping):
            out[key] = merge(out[key] if isinstance(out.get(key), Mapping) else {}, value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _layers(scenario: Scenario) -> dict:
    """The merged sections of the scenario's controllers_config files (later files win)
    over the nominal cylinder model."""
    merged: dict = with_nominal_hydraulics({})
    for path in scenario.controllers_config:
        try:
            layer = read_yaml(path) or {}
        except ConfigError as exc:
            raise scenario.error("controllers_config", str(exc)) from None
        if not isinstance(layer, Mapping):
            raise scenario.error("controllers_config", f"{path} must hold a mapping of sections")
        try:
            ControllerConfig.from_params(layer)      # each file valid on its own: errors name it
        except ValueError as exc:
            raise ScenarioError(f"{path}: {exc}") from None
        merged = merge(merged, layer)
    return merged


def controller_configs(scenario: Scenario) -> dict[str, tuple[str, ControllerConfig]]:
    """``{variant: (law, ControllerConfig)}`` for every variant of ``controllers:``.

    A variant's sections override those of the controllers_config files, entry by entry.
    ScenarioError names the file and the key (``controllers.NAME.SECTION.KEY``).
    """
    base = _layers(scenario)
    out = {}
    for name, variant in scenario.controllers.items():
        merged = dict(base)
        for section, over in variant.overrides.items():
            if section not in SECTIONS:
                raise scenario.error(f"controllers.{name}.{section}",
                                     f"unknown key (law or a controllers.yaml section: {', '.join(SECTIONS)})")
            merged[section] = merge(base.get(section) or {}, over)
        try:
            out[name] = (variant.law, ControllerConfig.from_params(merged))
        except ValueError as exc:
            raise ScenarioError(f"{scenario.where()}: controllers.{name}.{exc}") from None
    return out


def node_config(scenario: Scenario, variant: str, mode: str, period_s: float) -> ControllerConfig:
    """The controller node's configuration for a scenario: ``variant``'s sections for the
    start ``mode``; each other mode's own section from the variant named like it (so a
    switch to it runs the gains ``simulate --controller <mode>`` runs).

    ScenarioError when the scenario's period is not ``period_s`` (s), the variant is
    absent, or its law is not ``mode``.
    """
    if not math.isclose(scenario.control_period_s, period_s, rel_tol=1e-12):
        raise scenario.error("control_period_s", f"{scenario.control_period_s} s, but the node runs at {period_s} s")
    configs = controller_configs(scenario)
    if variant not in configs:
        raise scenario.error("controllers", f"no variant {variant!r} (have {sorted(configs)})")
    law, chosen = configs[variant]
    if law != mode:
        raise scenario.error(f"controllers.{variant}.law", f"is {law}, but the node's mode is {mode}")
    sections: dict[str, Any] = {sec: getattr(chosen, sec) for sec in SECTIONS}
    for other in MODES:
        if other != mode and other in configs and configs[other][0] == other:
            sections[other] = getattr(configs[other][1], other)
    return ControllerConfig(**sections)


__all__ = ["SECTIONS", "merge", "controller_configs", "node_config", "ScenarioError"]
