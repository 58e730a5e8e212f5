"""The interface common to every leg controller (offline simulator and ROS node).

Conventions: arrays are per leg, shape (6,), SI units.  ``e = x_L - x_Ld`` (m) in every
:class:`ControlOutput` (the paper's eq. 23 and ``ControllerStatus.tracking_error_m``),
whatever sign a controller uses internally.

Bad input policy (NaN/Inf): a controller never raises on a bad sample in ``step``.  If
any sensor or reference value, ``t_s`` or ``dt_s`` is non-finite (or ``dt_s <= 0``),
``step`` returns :func:`safe_output`: ``u = 0`` (valves closed, the rig holds
position), ``safe_state = True``, ``input_rejected = True`` and a message; its internal
state (estimators, integrators, ``theta_hat``) is left untouched, so that the next
good sample continues from the last good one.  This suits a 500 Hz loop that must emit
a command every period.  Finite but absurd values are processed; every internal
quantity stays finite (inputs clipped to +-1e9, estimator states to +-1e12) and ``u``
saturates at ``u_max``.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Optional, Protocol, runtime_checkable

import numpy as np

from . import _validation as _v
from . import kernels as _k


def _all_finite(arrays) -> bool:
    # one ufunc over the concatenation: per-array np.all(np.isfinite()) costs ~4 us each
    # here, and this runs on every 2 ms control step
    return bool(np.isfinite(np.concatenate(arrays)).all())


def _pack(obj, buf, names, optional=()) -> int:
    """Copy the (6,) fields ``names`` (then the ``optional`` ones given) of ``obj`` into
    the rows of ``buf`` in that order (absent ones stay 0); returns the bit mask of the
    optional ones present."""
    try:
        for row, name in enumerate(names):
            _v.legs_into(getattr(obj, name), buf, row)
        present = 0
        for k, name in enumerate(optional):
            if getattr(obj, name) is not None:
                _v.legs_into(getattr(obj, name), buf, len(names) + k)
                present |= 1 << k
    except ValueError as exc:
        raise ValueError(f"{name}: {exc}") from None
    return present


def _unpack(obj, buf, names, optional=(), present=0) -> None:
    """Make ``buf`` read-only and the fields ``names`` (``optional``: where present) its rows."""
    buf.setflags(write=False)
    object.__setattr__(obj, "_kernel", buf)
    for row, name in enumerate(names):
        object.__setattr__(obj, name, buf[row])
    for k, name in enumerate(optional):
        if present >> k & 1:
            object.__setattr__(obj, name, buf[len(names) + k])


_SENSOR_ROWS = ("stroke_m", "cap_pressure_pa", "rod_pressure_pa", "load_force_n")
_OVERRIDE_ROWS = ("stroke_velocity_m_s", "stroke_acceleration_m_s2", "load_force_rate_n_s")
_REFERENCE_ROWS = ("stroke_m", "velocity_m_s", "acceleration_m_s2", "jerk_m_s3")


@dataclass(frozen=True)
class LegSensors:
    """One DAQ sample (what ``LegState`` carries).

    Parameters
    ----------
    stroke_m : array_like, shape (6,)
        Piston displacement ``x_L`` (m), 0 = retracted.
    cap_pressure_pa, rod_pressure_pa : array_like, shape (6,)
        ``P1``, ``P2`` (Pa).
    load_force_n : array_like, shape (6,)
        Load-cell force ``F_d`` (N), positive = rod pushes the platform.
    supply_pressure_pa : float
        Measured ``P_s`` (Pa).
    stroke_velocity_m_s, stroke_acceleration_m_s2, load_force_rate_n_s : array_like (6,), optional
        Ideal-sensing overrides for simulation and tests only (the rig supplies none):
        when given, they replace the estimates of ``x_L'``, ``x_L''`` and ``F_d'``.

    Notes
    -----
    Only shapes are checked here; finiteness is checked by the controllers so that a
    bad sample produces the safe output instead of an exception.  The arrays are
    read-only rows of one float64 block (layout ``IN_*`` of :mod:`hexapod_control.kernels`,
    the step kernels' ``sens`` argument), copied from the inputs once here.
    """

    stroke_m: np.ndarray
    cap_pressure_pa: np.ndarray
    rod_pressure_pa: np.ndarray
    load_force_n: np.ndarray
    supply_pressure_pa: float
    stroke_velocity_m_s: Optional[np.ndarray] = None
    stroke_acceleration_m_s2: Optional[np.ndarray] = None
    load_force_rate_n_s: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        buf = np.zeros((_k.IN_ROWS, 6))
        present = _pack(self, buf, _SENSOR_ROWS, _OVERRIDE_ROWS)   # bit k: override k given
        try:
            ps = float(self.supply_pressure_pa)
        except (TypeError, ValueError):
            raise ValueError(f"supply_pressure_pa must be a real number, got {self.supply_pressure_pa!r}") from None
        object.__setattr__(self, "supply_pressure_pa", ps)
        buf[_k.IN_MISC, 0] = ps
        buf[_k.IN_MISC, 1] = present      # the kernels' HAS_* bits, in the order of _OVERRIDE_ROWS
        _unpack(self, buf, _SENSOR_ROWS, _OVERRIDE_ROWS, present)

    @classmethod
    def from_block(cls, block: np.ndarray) -> "LegSensors":
        """The sample whose fields are the rows of ``block`` ((IN_ROWS, 6) float64 in the step
        kernels' layout: strokes, cap and rod pressures, load forces, the supply pressure at
        ``[IN_MISC, 0]``, no overrides), without a copy: for a loop that fills one block per
        sample; the block becomes read-only."""
        obj = object.__new__(cls)
        obj.__dict__.update(supply_pressure_pa=float(block[_k.IN_MISC, 0]), stroke_velocity_m_s=None,
                            stroke_acceleration_m_s2=None, load_force_rate_n_s=None)
        block[_k.IN_MISC, 1] = 0.0
        _unpack(obj, block, _SENSOR_ROWS, _OVERRIDE_ROWS, 0)
        return obj

    def is_finite(self) -> bool:
        """True iff every value present is finite (absent overrides are zeros in the block)."""
        return bool(np.isfinite(self._kernel).all())


@dataclass(frozen=True)
class LegReference:
    """Leg reference and its derivatives (what ``LegReference`` msg carries).

    Parameters
    ----------
    stroke_m, velocity_m_s, acceleration_m_s2, jerk_m_s3 : array_like, shape (6,)
        ``x_Ld`` (m), ``x_Ld'`` (m/s), ``x_Ld''`` (m/s^2), ``x_Ld'''`` (m/s^3).

    The arrays are the read-only rows of one (4, 6) float64 block (the step kernels'
    ``ref`` argument).
    """

    stroke_m: np.ndarray
    velocity_m_s: np.ndarray
    acceleration_m_s2: np.ndarray
    jerk_m_s3: np.ndarray

    def __post_init__(self) -> None:
        buf = np.empty((4, 6))
        _pack(self, buf, _REFERENCE_ROWS)
        _unpack(self, buf, _REFERENCE_ROWS)

    @classmethod
    def from_block(cls, block: np.ndarray) -> "LegReference":
        """The reference whose fields are the rows of ``block`` ((4, 6) float64: stroke,
        velocity, acceleration, jerk), without a copy; the block becomes read-only."""
        ref = object.__new__(cls)
        _unpack(ref, block, _REFERENCE_ROWS)
        return ref

    @classmethod
    def hold(cls, x_L) -> "LegReference":
        """Constant reference at ``x_L`` (m, (6,)): zero derivatives."""
        z = np.zeros(6)
        return cls(x_L, z, z, z)

    def is_finite(self) -> bool:
        return bool(np.isfinite(self._kernel).all())

    def shifted(self, dt_s: float) -> "LegReference":
        """The reference ``dt_s`` (s) later, by its own derivatives (jerk held):
        ``x + v dt + a dt^2/2 + j dt^3/6``, ``v + a dt + j dt^2/2``, ``a + j dt``, ``j``.

        For aligning a reference sampled at one instant with a measurement taken at
        another (the realtime graph's nodes run on unsynchronised timers); the error is
        the snap times ``dt^4/24``.
        """
        d = float(dt_s)
        if not math.isfinite(d):
            raise ValueError(f"dt_s must be finite, got {dt_s!r}")
        # on floats: the realtime controller shifts every sample, and numpy's per-call
        # cost on 6-vectors is most of the time here (same formula, same rounding)
        x, v, a, j = (self.stroke_m.tolist(), self.velocity_m_s.tolist(), self.acceleration_m_s2.tolist(),
                      self.jerk_m_s3.tolist())
        xs = [x[i] + d * (v[i] + d * (a[i] / 2.0 + d * j[i] / 6.0)) for i in range(6)]
        vs = [v[i] + d * (a[i] + d * j[i] / 2.0) for i in range(6)]
        acs = [a[i] + d * j[i] for i in range(6)]
        out = object.__new__(LegReference)
        _unpack(out, np.array((xs, vs, acs, j), dtype=float), _REFERENCE_ROWS)
        return out


def _ro(a, shape, dtype=float):
    a = np.array(a, dtype=dtype).reshape(shape)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class ControlOutput:
    """Result of one control step.

    Attributes
    ----------
    u : ndarray, shape (6,)
        Valve inputs (V), within ``[-u_max, u_max]``.
    e : ndarray, shape (6,)
        Tracking error ``x_L - x_Ld`` (m).
    s : ndarray, shape (6,)
        Sliding variable of (24) (m/s^2); zeros for the PID.
    theta_hat : ndarray, shape (6, 4)
        Parameter estimates after this step; zeros for the PID.
    load_force_used_n : ndarray, shape (6,)
        ``F_d`` the law used (load cell for NCFS, observer for NCFO, measured for PID).
    saturated : ndarray of bool, shape (6,)
        True where ``u`` was clipped at ``u_max``.
    theta_at_bound : ndarray of bool, shape (6, 4)
        True where an estimate sits on a projection bound.
    adaptation_active : bool
    safe_state : bool
        True: ``u = 0`` was forced (rejected input).
    input_rejected : bool
    mode : str
        ``"ncfs" | "ncfo" | "pid"``.
    message : str
        Empty unless something is flagged.
    """

    u: np.ndarray
    e: np.ndarray
    s: np.ndarray
    theta_hat: np.ndarray
    load_force_used_n: np.ndarray
    saturated: np.ndarray
    theta_at_bound: np.ndarray
    adaptation_active: bool = False
    safe_state: bool = False
    input_rejected: bool = False
    mode: str = ""
    message: str = ""

    def __post_init__(self) -> None:
        s = object.__setattr__
        for name in ("u", "e", "s", "load_force_used_n"):
            s(self, name, _ro(getattr(self, name), (6,)))
        s(self, "theta_hat", _ro(self.theta_hat, (6, 4)))
        s(self, "saturated", _ro(self.saturated, (6,), bool))
        s(self, "theta_at_bound", _ro(self.theta_at_bound, (6, 4), bool))
        self._check_finite()

    def _check_finite(self) -> None:
        names = ("u", "e", "s", "theta_hat", "load_force_used_n")
        if not _all_finite([getattr(self, n).reshape(-1) for n in names]):
            bad = next(n for n in names if not np.isfinite(getattr(self, n)).all())
            raise ValueError(f"ControlOutput.{bad} must be finite")

    @classmethod
    def from_owned(cls, *, u, e, s, theta_hat, load_force_used_n, saturated, theta_at_bound,
                   **flags) -> "ControlOutput":
        """Build from new float/bool arrays of the right shapes that the caller gives
        away (a controller's hot path): made read-only in place instead of copied;
        finiteness is still checked.  ``flags``: the remaining fields."""
        out = object.__new__(cls)
        arrays = dict(u=u, e=e, s=s, theta_hat=theta_hat, load_force_used_n=load_force_used_n,
                      saturated=saturated, theta_at_bound=theta_at_bound)
        fields = _fields_of(cls)     # dataclasses.fields() walks the class on every call
        unknown = set(flags).difference(name for name, _ in fields)
        if unknown:
            raise TypeError(f"ControlOutput.from_owned: unknown fields {sorted(unknown)}")
        for name, default in fields:
            if name in arrays:
                arrays[name].setflags(write=False)
                object.__setattr__(out, name, arrays[name])
            else:
                object.__setattr__(out, name, flags.get(name, default))
        out._check_finite()
        return out


    @classmethod
    def from_kernel(cls, out, theta_hat, saturated, theta_at_bound, adaptation_active: bool, mode: str,
                    message: str, owned_theta: bool = True) -> "ControlOutput":
        """Build from the new arrays a step kernel filled: ``out`` (>= 4, 6) rows u, e, s,
        ``load_force_used_n``; ``theta_hat`` (6, 4); ``saturated`` bool (6,);
        ``theta_at_bound`` bool (6, 4).  Made read-only in place, neither copied nor
        re-checked: the kernels keep every output finite (inputs clipped, NaN -> 0).
        ``owned_theta`` False: ``theta_hat`` and ``theta_at_bound`` are shared arrays that
        are read-only already (the PID's zeros)."""
        out.setflags(write=False)
        saturated.setflags(write=False)
        if owned_theta:
            theta_hat.setflags(write=False)
            theta_at_bound.setflags(write=False)
        obj = object.__new__(cls)
        # one dict literal: the frozen dataclass's __setattr__ is bypassed, nothing re-validated
        object.__setattr__(obj, "__dict__", {
            "u": out[0], "e": out[1], "s": out[2], "theta_hat": theta_hat, "load_force_used_n": out[3],
            "saturated": saturated, "theta_at_bound": theta_at_bound, "adaptation_active": adaptation_active,
            "safe_state": False, "input_rejected": False, "mode": mode, "message": message})
        return obj


@functools.lru_cache(maxsize=None)
def _fields_of(cls) -> tuple:
    """``((name, default), ...)`` of a dataclass, once per class."""
    return tuple((f.name, f.default) for f in dataclasses.fields(cls))


def safe_output(mode: str, message: str, theta_hat=None) -> ControlOutput:
    """The output for a rejected sample: ``u = 0``, flags set, last ``theta_hat`` kept."""
    z = np.zeros(6)
    th = np.zeros((6, 4)) if theta_hat is None else theta_hat
    return ControlOutput(u=z, e=z, s=z, theta_hat=th, load_force_used_n=z,
                         saturated=np.zeros(6, bool), theta_at_bound=np.zeros((6, 4), bool),
                         safe_state=True, input_rejected=True, mode=mode, message=message)


#: The reasons :func:`check_inputs` gives for non-finite samples.
SENSORS_REJECTED = "non-finite sensor value"
REFERENCE_REJECTED = "non-finite reference value"


def check_time(t_s: float, dt_s: float) -> str:
    """Return '' if ``t_s`` is finite and ``dt_s`` finite and > 0, else the reason."""
    try:
        t, dt = float(t_s), float(dt_s)
    except (TypeError, ValueError):
        return "t_s/dt_s not real numbers"
    if not math.isfinite(t):
        return "non-finite t_s"
    if not (math.isfinite(dt) and dt > 0.0):
        return f"dt_s must be finite and > 0, got {dt_s!r}"
    return ""


def check_inputs(t_s: float, dt_s: float, sensors: LegSensors, ref: LegReference) -> str:
    """Return '' if the step inputs are usable, else the reason for rejecting them.

    (The controllers' own ``step`` does the same checks, the arrays' inside their kernel.)
    """
    why = check_time(t_s, dt_s)
    if why:
        return why
    if not sensors.is_finite():
        return SENSORS_REJECTED
    if not ref.is_finite():
        return REFERENCE_REJECTED
    return ""


@runtime_checkable
class LegController(Protocol):
    """What the simulator and the ROS node call, 500 Hz, lockstep.

    ``mode`` is ``"ncfs" | "ncfo" | "pid"``.
    """

    mode: str

    def reset(self, x_L0) -> None:
        """Forget all history; legs at rest at ``x_L0`` (m, (6,))."""

    def step(self, t_s: float, dt_s: float, sensors: LegSensors, ref: LegReference) -> ControlOutput:
        """One control period: ``t_s`` time (s), ``dt_s`` time since the last step (s)."""

    def initialize_from(self, u_prev, sensors: LegSensors, ref: LegReference) -> None:
        """Prepare to take over from another controller whose last input was ``u_prev``."""


def bumpless_switch(new: LegController, last: ControlOutput, sensors: LegSensors,
                    ref: LegReference) -> LegController:
    """Hand over to ``new`` with the last output ``last`` of the active controller.

    For the PID this sets the integrator so that its first output equals ``last.u``
    (no jump).  The sliding-mode laws have no integrator that could absorb the
    difference; for them the hand-over only re-initialises the estimators at the
    current sample (their output is fixed by the state, so a switch to NCFS/NCFO is
    not bumpless in general).
    """
    new.initialize_from(last.u, sensors, ref)
    return new
