"""The controller dataclasses as flat ROS-style parameters and back (pure Python).

The node declares one parameter per field of the sections of
:class:`~hexapod_control.params.ControllerConfig`, named ``section.field`` (nested
dataclasses: ``ncfs.adaptation.theta_min``), with the values of
``config/controllers.yaml`` as defaults.  Fields are found by introspection, so a field
added to a params dataclass becomes a parameter without touching the node.

* :func:`flatten` gives ``{name: value}`` with ROS parameter types (float, bool, str,
  list of float); ``None`` for an optional field that is not given (the only ones are
  vectors, so the node declares them as double arrays without a value).
* :func:`build_section` rebuilds the frozen dataclass of a section from such values;
  its ValueError names the parameter (``ncfs.lambda_1_s must be > 0, got 0.0``).
* :func:`parameter_range` is the descriptor range of a gain (rcl refuses values outside
  it with a reason naming the parameter); the dataclass checks the finer conditions
  (strict positivity, bounds ordering).  A default outside the nominal range widens
  the range, so a tuned ``controllers.yaml`` is never refused at start.
"""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .hydraulics import HydraulicConstants
from .params import EstimatorParams, PIDParams, SlidingModeParams

SECTIONS = {'hydraulics': HydraulicConstants, 'estimators': EstimatorParams,
            'ncfs': SlidingModeParams, 'ncfo': SlidingModeParams, 'pid': PIDParams}
#: Sections whose parameters can change at run time (gains); the others are read-only
#: (the controller's model and the estimator bandwidths fix its filters at start).
DYNAMIC_SECTIONS = ('ncfs', 'ncfo', 'pid')

#: Nominal (min, max) per field name, inclusive; SI units as in the names.
RANGES = {
    'lambda_1_s': (0.0, 1000.0),
    'boundary_layer_m_s2': (0.0, 1.0e4),
    'switching_gain_m_s3': (0.0, 1.0e4),
    'u_max_v': (0.0, 10.0),
    'dp_floor_pa': (0.0, 1.0e7),
    'measured_velocity_weight': (0.0, 1.0),
    'start_time_s': (0.0, 1.0e6),
    'kp_v_per_m': (0.0, 1.0e6),
    'ki_v_per_m_s': (0.0, 1.0e7),
    'kd_v_s_per_m': (0.0, 1.0e4),
    'derivative_tau_s': (0.0, 10.0),
    'back_calculation_gain_1_s': (0.0, 1.0e5),
    'velocity_ff_gain': (0.0, 10.0),
    'nominal_velocity_gain_m_s_per_v': (0.0, 10.0),
}
CHOICES = {
    'derivative_on': ('measurement', 'error'),
    'anti_windup': ('conditional', 'back_calculation'),
}


def _ros_value(value: Any):
    if value is None:      # an optional vector not given (e.g. adaptation.theta_before_start)
        return None
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, str):
        return value
    if isinstance(value, np.ndarray) or isinstance(value, (list, tuple)):
        return [float(v) for v in np.asarray(value, float).reshape(-1)]
    if isinstance(value, (int, float, np.integer, np.floating)):
        return float(value)
    raise TypeError(f'no ROS parameter type for {type(value).__name__}')


def flatten(obj, prefix: str = '') -> dict[str, Any]:
    """``{'field': value, 'nested.field': value}`` of a params dataclass instance."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        if not f.init:
            continue
        value = getattr(obj, f.name)
        name = f'{prefix}{f.name}'
        if dataclasses.is_dataclass(value):
            out.update(flatten(value, name + '.'))
        else:
            out[name] = _ros_value(value)
    return out


def unflatten(flat: dict[str, Any]) -> dict[str, Any]:
    """``{'a.b': 1}`` -> ``{'a': {'b': 1}}``."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        d = out
        *parents, leaf = key.split('.')
        for p in parents:
            d = d.setdefault(p, {})
        d[leaf] = list(value) if isinstance(value, (list, tuple, np.ndarray)) else value
    return out


def build_section(section: str, flat: dict[str, Any]):
    """The frozen dataclass of ``section`` from its flat values (keys without the
    section prefix).  Raises ValueError starting with ``section.parameter``."""
    cls = SECTIONS.get(section)
    if cls is None:
        raise ValueError(f'{section}: unknown controller section, have {", ".join(SECTIONS)}')
    try:
        return cls.from_params(unflatten(flat))
    except ValueError as exc:
        raise ValueError(f'{section}.{exc}') from None


def parameter_range(field: str, default) -> tuple[float, float] | None:
    """Descriptor range of ``field`` widened to contain ``default``; None if unranged."""
    rng = RANGES.get(field.split('.')[-1])
    if rng is None or isinstance(default, (bool, str, list)):
        return None
    lo, hi = rng
    d = float(default)
    return min(lo, d), max(hi, d)


def choices(field: str):
    return CHOICES.get(field.split('.')[-1])
