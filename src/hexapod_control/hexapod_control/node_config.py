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
from .mode_switch import MODES
from .params import EstimatorParams, PIDParams, SlidingModeParams
from .reentry import ReentryLimits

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


CLOCK_MODES = ('realtime', 'lockstep')
TRIGGERS = ('sample', 'timer')

_REENTRY = ReentryLimits()
#: (name, default, description, descriptor options) of the controller node's loop parameters.
LOOP_PARAMETERS = (
    ('control_period_s', 0.002, 'Control period (s), 500 Hz.', dict(read_only=True, min_value=1e-4, max_value=1.0)),
    ('clock_mode', 'realtime', 'realtime: wall clock, newest samples; lockstep: one step per LegState under /clock.',
     dict(read_only=True, choices=CLOCK_MODES)),
    ('mode', 'ncfs', 'Active control law (switchable at run time, bumpless).', dict(choices=MODES)),
    ('switch_blend_s', 0.05, 'Blend from the last input into a sliding-mode law after a switch or a safe '
     'state (s); switches into pid are exact.', dict(min_value=0.0, max_value=1.0)),
    ('watchdog_periods', 3, 'realtime: safe state when the newest LegState is older than this many periods.',
     dict(read_only=True, min_value=1, max_value=10000)),
    ('realtime.reference_timeout_s', 0.02, 'realtime: safe state when the newest LegReference is older (s); '
     'up to it its derivatives bridge the gap.', dict(read_only=True, min_value=1e-4, max_value=1.0)),
    ('realtime.align_reference', True, "realtime: move the LegReference to the LegState's stamp by its own "
     'derivatives (at most realtime.max_reference_shift_s).', dict(read_only=True)),
    ('realtime.delay_compensation', True, 'realtime: NCFS/NCFO predict the cancelled hydraulic term over the '
     'estimated sample-to-command delay (diagnostics: command_delay_estimate_ms).', {}),
    ('realtime.max_reference_shift_s', 0.03, 'realtime: the largest LegState/LegReference stamp difference the '
     "reference's derivatives bridge (s); beyond it the safe output.", dict(read_only=True, min_value=0.0,
                                                                             max_value=1.0)),
    ('realtime.trigger', 'sample', 'realtime: step on each LegState as it arrives (sample) or on a timer with '
     'the newest one (timer).', dict(read_only=True, choices=TRIGGERS)),
    ('reentry.max_leg_velocity_m_s', _REENTRY.max_leg_velocity_m_s, 'After a safe state or a restart the law rejoins the reference along a '
     'path from the legs at rest: the gap closes at most this fast (m/s).', dict(read_only=True, min_value=1e-6,
                                                                                  max_value=1.0)),
    ('reentry.max_leg_acceleration_m_s2', _REENTRY.max_leg_acceleration_m_s2, 'The re-entry path\'s acceleration limit, per part (m/s^2).',
     dict(read_only=True, min_value=1e-6, max_value=100.0)),
    ('reentry.max_leg_jerk_m_s3', _REENTRY.max_leg_jerk_m_s3, 'The re-entry path\'s jerk limit, per part (m/s^3).',
     dict(read_only=True, min_value=1e-6, max_value=1e5)),
    ('reentry.min_gap_m', _REENTRY.min_gap_m, 'A gap below this needs no re-entry path (m).',
     dict(read_only=True, min_value=0.0, max_value=1.0)),
    ('state_writer', 'plant_node', 'The plant this controller is bound to: LegStates from any other writer are '
     "refused and counted (a relative name is in this node's namespace; empty: any writer).", dict(read_only=True)),
    ('reference_writer', 'kinematics_node', 'The kinematics node this controller is bound to: LegReferences from '
     "any other writer are refused and counted (relative: in this node's namespace; empty: any).",
     dict(read_only=True)),
    ('scenario_file', '', 'Scenario YAML: its controllers variants give the section defaults as the offline '
     'simulator builds them (controllers_file unused). Empty: controllers_file.', dict(read_only=True)),
    ('scenario_variant', '', "The scenario's variant for the start mode ('' = the one named like mode).",
     dict(read_only=True)),
)


def default_controllers_file() -> str:
    """``controllers.yaml`` of :func:`hexapod_kinematics.config.config_dir`; '' if none."""
    from hexapod_kinematics.config import config_dir
    try:
        path = config_dir() / 'controllers.yaml'
    except ValueError:
        return ''
    return str(path) if path.is_file() else ''


def start_config(scenario_file: str, variant: str, mode: str, period_s: float, controllers_file: str):
    """The controller node's start configuration: ``(ControllerConfig, source file,
    run_info)`` from a scenario's variants (:func:`.scenario.node_config`; ``variant`` ''
    = the one named like ``mode``), else from ``controllers_file``; ValueError naming the
    file otherwise."""
    from hexapod_kinematics.scenario import load_scenario

    from .params import load_controller_config
    from .scenario import node_config

    info = {'scenario': '', 'controller': mode, 'control_period_s': period_s}
    if scenario_file:
        sc = load_scenario(scenario_file)            # ScenarioError is a ValueError
        variant = variant or mode
        info.update(scenario=sc.name, controller=variant)
        return node_config(sc, variant, mode, period_s), str(sc.path), info
    if not controllers_file:
        raise ValueError('controllers_file: no config/controllers.yaml found; set the parameter')
    try:
        return load_controller_config(controllers_file), controllers_file, info
    except ValueError as exc:
        raise ValueError(f'controllers_file {controllers_file}: {exc}') from None
    except Exception as exc:  # noqa: BLE001  (missing file, YAML syntax: a user error)
        raise ValueError(f'controllers_file {controllers_file}: {type(exc).__name__}: {exc}') from None
