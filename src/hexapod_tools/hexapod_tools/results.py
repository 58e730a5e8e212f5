"""Run records and their metrics (pure numpy, no rclpy).

A :class:`RunRecord` holds one run of the closed loop, sampled once per control step:
the offline simulator fills it directly, ``hexapod_tools``' ``report`` builds it from a
bag by joining the per-step topics on ``sequence``.  Both then call
:func:`compute_metrics` (the ``metrics.json`` dict) and
:func:`hexapod_tools.figures.write_figures`, so a simulated run and a recorded run of
the ROS graph are reported identically.

Units are SI as in ``docs/DESIGN.md``; pose angles are radians in the record
(``psi_x`` = roll, ``psi_y`` = pitch, ``psi_z`` = yaw) and degrees only in the metrics,
where every key names its unit (``x_m``, ``roll_deg``).
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
from typing import Any

import numpy as np

__all__ = [
    'RunRecord',
    'POSE_AXES',
    'compute_metrics',
    'adaptation_metrics',
    'RATIO_NAMES',
    'save_npz',
    'load_npz',
    'pose_error',
    'onset_masks',
    'leg_error_metrics',
    'end_stop_hit',
]

#: (metrics key, index into X, factor from record units to the key's unit)
POSE_AXES: tuple[tuple[str, int, float], ...] = (
    ('x_m', 0, 1.0),
    ('y_m', 1, 1.0),
    ('z_m', 2, 1.0),
    ('roll_deg', 3, 180.0 / math.pi),
    ('pitch_deg', 4, 180.0 / math.pi),
    ('yaw_deg', 5, 180.0 / math.pi),
)

# name -> trailing shape (N is prepended)
_PER_STEP: dict[str, tuple[int, ...]] = {
    't_s': (),
    'pose_desired': (6,),
    'pose_true': (6,),
    'stroke_desired_m': (6,),
    'stroke_true_m': (6,),
    'stroke_measured_m': (6,),
    'valve_input': (6,),
    'sliding_variable': (6,),
    'theta_hat': (6, 4),
    'load_force_n': (6,),
    'disturbance_n': (6,),
}
_META = ('scenario', 'controller', 'control_period_s', 'disturbance_onset_s')


def _ro_array(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a numeric array, got {type(value).__name__}') from None
    if a.shape != shape:
        raise ValueError(f'{name} must have shape {shape}, got {a.shape}')
    bad = ~np.isfinite(a)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f'{name} contains non-finite values (first at index {idx}: {a[idx]})')
    a.setflags(write=False)
    return a


@dataclasses.dataclass(frozen=True, eq=False)
class RunRecord:
    """One run, N control steps.  Validated and read-only after construction.

    Per-step arrays (row k is step k at ``t_s[k]``): ``t_s (N,)`` s, strictly increasing;
    ``pose_desired``, ``pose_true`` ``(N, 6)`` [m, m, m, rad, rad, rad];
    ``stroke_desired_m``, ``stroke_true_m``, ``stroke_measured_m`` ``(N, 6)`` m;
    ``valve_input (N, 6)`` V; ``sliding_variable (N, 6)`` m/s^2;
    ``theta_hat (N, 6, 4)`` (leg, parameter); ``load_force_n (N, 6)`` N (load cells);
    ``disturbance_n (N, 6)`` N (true per-leg external load).

    Metadata: ``scenario``, ``controller`` (str), ``control_period_s`` (> 0),
    ``disturbance_onset_s`` (float, or None when the scenario has no disturbance),
    ``theta_min``, ``theta_max`` ``(4,)`` with ``theta_min <= theta_max``.

    Any NaN/inf or a wrong shape raises ``ValueError`` naming the field.  Arrays are
    stored as read-only float64 copies.
    """

    t_s: np.ndarray
    pose_desired: np.ndarray
    pose_true: np.ndarray
    stroke_desired_m: np.ndarray
    stroke_true_m: np.ndarray
    stroke_measured_m: np.ndarray
    valve_input: np.ndarray
    sliding_variable: np.ndarray
    theta_hat: np.ndarray
    load_force_n: np.ndarray
    disturbance_n: np.ndarray
    scenario: str
    controller: str
    control_period_s: float
    disturbance_onset_s: float | None
    theta_min: np.ndarray
    theta_max: np.ndarray

    def __post_init__(self) -> None:
        try:
            t = np.asarray(self.t_s, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f't_s must be a numeric array, got {type(self.t_s).__name__}') from None
        if t.ndim != 1 or t.shape[0] < 1:
            raise ValueError(f't_s must have shape (N,) with N >= 1, got {np.shape(t)}')
        n = t.shape[0]
        for name, trailing in _PER_STEP.items():
            object.__setattr__(self, name, _ro_array(name, getattr(self, name), (n, *trailing)))
        if n > 1 and not np.all(np.diff(self.t_s) > 0.0):
            raise ValueError('t_s must be strictly increasing')
        for name in ('scenario', 'controller'):
            if not isinstance(getattr(self, name), str):
                raise ValueError(f'{name} must be a str, got {getattr(self, name)!r}')
        try:
            dt = float(self.control_period_s)
        except (TypeError, ValueError):
            raise ValueError(f'control_period_s must be a number, got {self.control_period_s!r}') from None
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f'control_period_s must be finite and > 0, got {self.control_period_s!r}')
        object.__setattr__(self, 'control_period_s', dt)
        if self.disturbance_onset_s is not None:
            try:
                onset = float(self.disturbance_onset_s)
            except (TypeError, ValueError):
                raise ValueError('disturbance_onset_s must be a number or None, '
                                 f'got {self.disturbance_onset_s!r}') from None
            if not math.isfinite(onset):
                raise ValueError(f'disturbance_onset_s must be finite or None, got {onset!r}')
            object.__setattr__(self, 'disturbance_onset_s', onset)
        lo = _ro_array('theta_min', self.theta_min, (4,))
        hi = _ro_array('theta_max', self.theta_max, (4,))
        if np.any(lo > hi):
            raise ValueError(f'theta_min must be <= theta_max elementwise, got {lo} and {hi}')
        object.__setattr__(self, 'theta_min', lo)
        object.__setattr__(self, 'theta_max', hi)

    @property
    def n_steps(self) -> int:
        return int(self.t_s.shape[0])

    def metadata(self) -> dict[str, Any]:
        """JSON-serialisable metadata (everything except the per-step arrays)."""
        return {
            'scenario': self.scenario,
            'controller': self.controller,
            'control_period_s': self.control_period_s,
            'disturbance_onset_s': self.disturbance_onset_s,
            'theta_min': [float(v) for v in self.theta_min],
            'theta_max': [float(v) for v in self.theta_max],
        }


def save_npz(record: RunRecord, path: str | os.PathLike) -> None:
    """Write ``record`` to ``path`` (``.npz``; metadata as a JSON string, no pickle)."""
    arrays = {name: getattr(record, name) for name in _PER_STEP}
    arrays['theta_min'] = record.theta_min
    arrays['theta_max'] = record.theta_max
    meta = {k: v for k, v in record.metadata().items() if k not in ('theta_min', 'theta_max')}
    arrays['metadata_json'] = np.array(json.dumps(meta))
    with open(path, 'wb') as fh:
        np.savez(fh, **arrays)


def load_npz(path: str | os.PathLike) -> RunRecord:
    """Read a record written by :func:`save_npz` (validated again)."""
    with np.load(path, allow_pickle=False) as data:
        missing = [k for k in (*_PER_STEP, 'theta_min', 'theta_max', 'metadata_json')
                   if k not in data.files]
        if missing:
            raise ValueError(f'{path}: not a RunRecord file, missing {missing}')
        meta = json.loads(str(data['metadata_json'][()]))
        kwargs = {name: np.array(data[name]) for name in _PER_STEP}
        kwargs['theta_min'] = np.array(data['theta_min'])
        kwargs['theta_max'] = np.array(data['theta_max'])
    return RunRecord(**kwargs, **{k: meta[k] for k in _META})


def pose_error(record: RunRecord) -> np.ndarray:
    """``pose_true - pose_desired`` (N, 6) in record units; angle errors wrapped to [-pi, pi)."""
    e = record.pose_true - record.pose_desired
    e[:, 3:] = (e[:, 3:] + math.pi) % (2.0 * math.pi) - math.pi
    return e


def _stats(e: np.ndarray) -> dict[str, float] | None:
    if e.size == 0:
        return None
    return {'max_abs': float(np.max(np.abs(e))), 'rms': float(np.sqrt(np.mean(e * e)))}


def compute_metrics(record: RunRecord, wall_time_s: float, *, bound_rtol: float = 1e-6) -> dict[str, Any]:
    """The ``metrics.json`` dict of a run.

    Keys (exactly): ``scenario``, ``controller``, ``duration_s`` (= N * control_period_s
    for uniformly sampled runs; precisely ``t_s[-1] - t_s[0] + control_period_s``),
    ``control_period_s``, ``pose_error``, ``leg_error_max_m``, ``theta_final``,
    ``theta_fraction_on_bound``, ``wall_time_s``, ``real_time_factor`` (duration / wall).

    ``pose_error[axis]`` for axis in ``x_m, y_m, z_m, roll_deg, pitch_deg, yaw_deg``
    (error = true - desired, angles converted to degrees, wrapped to [-180, 180)) is
    ``{max_abs, rms, before: {max_abs, rms} | None, after: {max_abs, rms} | None}``;
    ``before`` covers ``t_s < disturbance_onset_s`` and ``after`` the rest.  Without a
    disturbance (onset None) ``before`` equals the overall figures and ``after`` is None;
    an empty side is None.

    ``leg_error_max_m`` = max over steps and legs of ``|stroke_true - stroke_desired|``.
    ``theta_final`` = ``theta_hat[-1]`` as 6 x 4 nested lists (leg, parameter).
    ``theta_fraction_on_bound[leg][j]`` = fraction of steps at which ``theta_hat`` is
    within ``bound_rtol * (theta_max[j] - theta_min[j])`` of either bound (when the
    bounds coincide, every step counts as on the bound).

    Raises ``ValueError`` for a non-positive/non-finite wall time (NaN in the record is
    refused when the record is built).
    """
    if not isinstance(record, RunRecord):
        raise TypeError(f'record must be a RunRecord, got {type(record).__name__}')
    # A record is validated at construction, but arrays may have been swapped by
    # object.__setattr__; check again cheaply.
    for name in _PER_STEP:
        if not np.all(np.isfinite(getattr(record, name))):
            raise ValueError(f'record.{name} contains non-finite values')
    wall = float(wall_time_s)
    if not (math.isfinite(wall) and wall > 0.0):
        raise ValueError(f'wall_time_s must be finite and > 0, got {wall_time_s!r}')
    rtol = float(bound_rtol)
    if not (math.isfinite(rtol) and rtol >= 0.0):
        raise ValueError(f'bound_rtol must be finite and >= 0, got {bound_rtol!r}')

    t = record.t_s
    dt = record.control_period_s
    duration = float(t[-1] - t[0]) + dt
    err = pose_error(record)
    before_mask, after_mask = onset_masks(record)

    pose: dict[str, Any] = {}
    for key, idx, factor in POSE_AXES:
        e = err[:, idx] * factor
        entry = _stats(e)
        assert entry is not None
        entry['before'] = _stats(e[before_mask])
        entry['after'] = None if after_mask is None else _stats(e[after_mask])
        pose[key] = entry

    lo, hi = record.theta_min, record.theta_max
    tol = rtol * (hi - lo)  # (4,)
    th = record.theta_hat  # (N, 6, 4)
    on_bound = (np.abs(th - lo) <= tol) | (np.abs(th - hi) <= tol)
    fraction = on_bound.mean(axis=0)

    return {
        'scenario': record.scenario,
        'controller': record.controller,
        'duration_s': duration,
        'control_period_s': dt,
        'pose_error': pose,
        'leg_error_max_m': float(np.max(np.abs(record.stroke_true_m - record.stroke_desired_m))),
        'theta_final': [[float(v) for v in row] for row in th[-1]],
        'theta_fraction_on_bound': [[float(v) for v in row] for row in fraction],
        'wall_time_s': wall,
        'real_time_factor': duration / wall,
    }


def onset_masks(record: RunRecord) -> tuple[np.ndarray, np.ndarray | None]:
    """``(before, after)``: the steps with ``t_s < disturbance_onset_s`` and the rest; all
    steps and None without a disturbance (the split of :func:`compute_metrics`)."""
    t = record.t_s
    if record.disturbance_onset_s is None:
        return np.ones(t.shape, dtype=bool), None
    before = t < record.disturbance_onset_s
    return before, ~before


def leg_error_metrics(record: RunRecord) -> dict[str, Any]:
    """Leg tracking error ``stroke_true - stroke_desired`` (m) over steps and legs:
    ``{max_abs, rms, before: {max_abs, rms} | None, after: {max_abs, rms} | None}``, split
    at the onset as the pose errors of :func:`compute_metrics` (an empty side is None)."""
    e = record.stroke_true_m - record.stroke_desired_m
    before, after = onset_masks(record)
    entry = _stats(e)
    assert entry is not None
    entry['before'] = _stats(e[before])
    entry['after'] = None if after is None else _stats(e[after])
    return entry


def end_stop_hit(record: RunRecord, stroke_m: float) -> bool:
    """Whether a leg's true stroke left ``[0, stroke_m]`` at a step (on an end stop's
    spring; a contact shorter than a control period between two steps is not seen)."""
    x = record.stroke_true_m
    return bool(np.any(x < 0.0) or np.any(x > stroke_m))


#: The ratios the sliding-mode law depends on (``u`` cancels ``theta_hat_i / theta_hat4``).
RATIO_NAMES = ('theta1/theta4', 'theta2/theta4', 'theta3/theta4')


def estimate_ratios(theta) -> np.ndarray:
    """``theta[..., :3] / theta[..., 3:4]``: the law's ratios, shape ``(..., 3)``."""
    th = np.asarray(theta, dtype=float)
    return th[..., :3] / th[..., 3:4]


def adaptation_metrics(record: RunRecord, *, start_s: float, theta_hat0, theta_true, enabled: bool,
                       settle_s: float = 1.0) -> dict[str, Any]:
    """The ``metrics.json`` entry ``adaptation`` of a sliding-mode run.

    Parameters
    ----------
    record : RunRecord
    start_s : float
        The adaptation's start (s): the controller's ``adaptation.start_time_s``.
    theta_hat0 : (4,)
        The estimate at the start (``adaptation.theta_hat0``).
    theta_true : (4,)
        The plant's true theta (the simulator knows it; a controller does not).
    enabled : bool
        Whether the run adapted (recorded as given).
    settle_s : float
        ``leg_error_max_settled_m`` covers ``t_s >= start_s + settle_s``.

    Returns
    -------
    dict
        ``enabled``, ``start_s``, ``end_s`` (the last step's time), ``settle_s``,
        ``theta_true``, ``theta_hat0``; ``leg_error_max_after_start_m`` = max over legs of
        ``|stroke_true - stroke_desired|`` for ``t_s >= start_s`` (m), and
        ``leg_error_max_settled_m`` for ``t_s >= start_s + settle_s`` (None where no step);
        ``ratio_names`` (:data:`RATIO_NAMES`), ``ratio_true`` (3,), ``ratio_at_end``
        (6 legs x 3), ``ratio_distance_at_start`` and ``ratio_distance_at_end`` (3,): max
        over the legs of ``|theta_hat_i/theta_hat4 - theta_i/theta4|`` for ``theta_hat0``
        and for the last step's estimates; ``ratio_distance_end_over_start`` (3,): their
        quotient (None where the start distance is 0).
    """
    th0 = np.asarray(theta_hat0, dtype=float).reshape(4)
    tt = np.asarray(theta_true, dtype=float).reshape(4)
    t = record.t_s
    e = np.abs(record.stroke_true_m - record.stroke_desired_m)

    def emax(mask):
        return float(np.max(e[mask])) if np.any(mask) else None

    r_true = estimate_ratios(tt)
    r_end = estimate_ratios(record.theta_hat[-1])           # (6, 3)
    d0 = np.abs(estimate_ratios(th0) - r_true)
    d1 = np.max(np.abs(r_end - r_true), axis=0)
    return {
        'enabled': bool(enabled),
        'start_s': float(start_s),
        'end_s': float(t[-1]),
        'settle_s': float(settle_s),
        'theta_true': [float(v) for v in tt],
        'theta_hat0': [float(v) for v in th0],
        'leg_error_max_after_start_m': emax(t >= start_s),
        'leg_error_max_settled_m': emax(t >= start_s + settle_s),
        'ratio_names': list(RATIO_NAMES),
        'ratio_true': [float(v) for v in r_true],
        'ratio_at_end': [[float(v) for v in row] for row in r_end],
        'ratio_distance_at_start': [float(v) for v in d0],
        'ratio_distance_at_end': [float(v) for v in d1],
        'ratio_distance_end_over_start': [float(b / a) if a > 0.0 else None for a, b in zip(d0, d1)],
    }
