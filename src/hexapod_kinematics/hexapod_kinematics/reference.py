"""Leg references from Cartesian setpoints, and pose estimates from leg lengths.

The stateful bits that the kinematics node needs, kept free of ROS so they are tested
as plain math:

* :class:`LegReferenceGenerator`: setpoint (X and three derivatives) -> stroke
  reference x_Ld and its exact derivatives to jerk; refuses non-finite, unreachable or
  too fast setpoints (:class:`LegRateLimits`) and holds the last valid reference (with
  zero derivatives: a held position, not a frozen motion).
* :class:`PoseEstimator`: measured strokes -> forward-kinematics pose, warm-started
  from the previous solution; a failed solve is reported, never published as a pose.
"""
from __future__ import annotations

import math

from dataclasses import dataclass

import numpy as np

from . import kernels as _k
from .geometry import Geometry
from .kinematics import FKResult, ForwardKinematicsSolver, _f64


@dataclass(frozen=True)
class LegRateLimits:
    """The largest leg velocity, acceleration and jerk a setpoint may ask for.

    The defaults are the rig's: ``velocity_m_s`` is what the servo valve's full flow
    moves a piston (60 L/min over A1 = 4.03e-3 m^2: 0.248 m/s), ``acceleration_m_s2``
    below what A1 P_s = 8.1 kN gives a leg's share of the platform (~110 kg: ~70 m/s^2),
    and ``jerk_m_s3`` that acceleration over the valve's 120 Hz bandwidth. A setpoint
    beyond them cannot be followed: it is refused, not clipped.
    """

    velocity_m_s: float = 0.25
    acceleration_m_s2: float = 50.0
    jerk_m_s3: float = 4.0e4

    def __post_init__(self) -> None:
        for name in ('velocity_m_s', 'acceleration_m_s2', 'jerk_m_s3'):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (np.isfinite(v) and v > 0.0):
                raise ValueError(f'{name} must be a finite number > 0, got {v!r}')


@dataclass(frozen=True)
class LegReferenceResult:
    """One step of :class:`LegReferenceGenerator`.

    Attributes
    ----------
    length_m, stroke_m, velocity_m_s, acceleration_m_s2, jerk_m_s3 : ndarray, shape (6,)
        q_d, x_Ld = q_d - q0, and x_Ld', x_Ld'', x_Ld'''.
    accepted : bool
        False when the setpoint was refused and the last valid reference is held.
    reason : str
        Why it was refused ('' when accepted).
    """

    length_m: np.ndarray
    stroke_m: np.ndarray
    velocity_m_s: np.ndarray
    acceleration_m_s2: np.ndarray
    jerk_m_s3: np.ndarray
    accepted: bool
    reason: str = ''


class LegReferenceGenerator:
    """Exact leg references with a reachability check and hold-last-valid.

    One setpoint is one compiled call (``kernels.leg_reference``: the finiteness check,
    the Taylor-mode derivatives and the stroke window); the refusal message is built in
    Python only when a setpoint is refused.

    Parameters
    ----------
    geom : Geometry
    stroke_margin_m : float
        A setpoint is refused if any leg's stroke is within this margin of an end stop
        (0 or L). Must be in [0, L/2).
    limits : LegRateLimits
        A setpoint is refused if any leg's velocity, acceleration or jerk exceeds these.
    """

    def __init__(self, geom: Geometry, stroke_margin_m: float = 0.01, limits: LegRateLimits = LegRateLimits()):
        self.geom = geom
        self._A, self._B = geom._kernel[:2]
        self._lim = np.empty(_k.REF_LIMITS)
        self._lim[_k.REF_Q0] = geom.q0_m
        self.set_margin(stroke_margin_m)
        self.limits = limits
        self._lim[[_k.REF_VMAX, _k.REF_AMAX, _k.REF_JMAX]] = (limits.velocity_m_s, limits.acceleration_m_s2,
                                                               limits.jerk_m_s3)
        q_n = np.full(6, geom.neutral_leg_length_m)
        zero = np.zeros(6)
        # Before any valid setpoint, hold the neutral pose (mid-stroke).
        self._held = LegReferenceResult(q_n, q_n - geom.q0_m, zero, zero, zero, False,
                                        'no valid setpoint yet')

    def set_margin(self, stroke_margin_m: float) -> None:
        m = float(stroke_margin_m)
        if not (np.isfinite(m) and 0.0 <= m < 0.5 * self.geom.stroke_m):
            raise ValueError(f'stroke_margin_m must be in [0, {0.5 * self.geom.stroke_m}) m, got {stroke_margin_m!r}')
        self.stroke_margin_m = m
        self._lim[_k.REF_LO] = m
        self._lim[_k.REF_HI] = self.geom.stroke_m - m

    def check(self, X, Xd, Xdd, Xddd) -> str:
        """Reason the setpoint is unusable, or '' if it is fine."""
        for name, v in (('pose', X), ('velocity', Xd), ('acceleration', Xdd), ('jerk', Xddd)):
            a = np.asarray(v, dtype=float)
            if a.shape != (6,):
                return f'{name} has shape {a.shape}, expected (6,)'
            if not np.all(np.isfinite(a)):
                return f'{name} is not finite: {a.tolist()}'
        return ''

    def _unreachable(self, x) -> str:
        lo, hi = self.stroke_margin_m, self.geom.stroke_m - self.stroke_margin_m
        bad = np.flatnonzero((x < lo) | (x > hi) | ~np.isfinite(x))
        return (f'unreachable: leg(s) {bad.tolist()} stroke '
                f'{np.round(x[bad], 4).tolist()} m outside [{lo:.3f}, {hi:.3f}] m')

    def _too_fast(self, out) -> str:
        lim = self.limits
        for row, name, unit, limit in ((2, 'velocity', 'm/s', lim.velocity_m_s),
                                       (3, 'acceleration', 'm/s^2', lim.acceleration_m_s2),
                                       (4, 'jerk', 'm/s^3', lim.jerk_m_s3)):
            bad = np.flatnonzero(~(np.abs(out[row]) <= limit))
            if bad.size:
                return (f'too fast: leg(s) {bad.tolist()} {name} {np.round(out[row][bad], 4).tolist()} {unit} '
                        f'beyond +-{limit:g} {unit}')
        return 'too fast'

    def update(self, X, Xd, Xdd, Xddd) -> LegReferenceResult:
        """Reference for one setpoint; refused setpoints return the held reference."""
        a = (_f64(X), _f64(Xd), _f64(Xdd), _f64(Xddd))
        if a[0].shape == a[1].shape == a[2].shape == a[3].shape == (6,):
            out = np.empty((5, 6))
            st = _k.leg_reference(self._A, self._B, self._lim, a[0], a[1], a[2], a[3], out)
            if st == _k.REF_OK:
                self._held = _result(out[0], out[1], _ZERO6, _ZERO6, _ZERO6, False, '')
                return _result(out[0], out[1], out[2], out[3], out[4], True, '')
            reason = (self.check(X, Xd, Xdd, Xddd) if st == _k.REF_NONFINITE
                      else self._unreachable(out[1]) if st == _k.REF_UNREACHABLE else self._too_fast(out))
        else:
            reason = self.check(X, Xd, Xdd, Xddd)
        h = self._held
        return _result(h.length_m, h.stroke_m, h.velocity_m_s, h.acceleration_m_s2, h.jerk_m_s3, False, reason)

    def update_many(self, X) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`update` along a stream of setpoints, bit for bit the same references.

        Parameters
        ----------
        X : array_like, shape (n, 4, 6)
            Setpoints, ``X[k]`` rows X, X', X'', X''' (as ``Trajectory.evaluate_many``).

        Returns
        -------
        ref : ndarray, shape (n, 5, 6)
            Rows ``length_m``, ``stroke_m``, ``velocity_m_s``, ``acceleration_m_s2``,
            ``jerk_m_s3`` of each step's :class:`LegReferenceResult`.
        accepted : ndarray of bool, shape (n,)
            Each step's ``accepted`` (the reasons: :meth:`update` on that setpoint).

        The held reference afterwards is the one ``n`` calls of :meth:`update` leave.
        """
        Xs = _f64(X)
        if Xs.ndim != 3 or Xs.shape[1:] != (4, 6):
            raise ValueError(f'X must have shape (n, 4, 6), got {Xs.shape}')
        n = Xs.shape[0]
        out = np.empty((n, 5, 6))
        status = np.empty(n)
        h = self._held
        held = np.vstack([h.length_m, h.stroke_m])
        _k.leg_references(self._A, self._B, self._lim, Xs, held, out, status)
        accepted = status == _k.REF_OK
        if accepted.any():
            last = out[np.flatnonzero(accepted)[-1]]
            self._held = _result(last[0].copy(), last[1].copy(), _ZERO6, _ZERO6, _ZERO6, False, '')
        return out, accepted


#: Realtime: how long after the last accepted setpoint a refused one is answered with the
#: held reference (s): 5 periods, half the controller's 20 ms reference timeout, so that a
#: source gone bad is held before the controller's watchdog trips.
REFUSED_QUIET_S = 0.010


class RefusedAnswer:
    """Whether a refused setpoint is answered with the held reference (the last valid pose,
    at rest).

    In lockstep always: the controller answers every sequence, so each setpoint needs its
    reference. In realtime only once no setpoint was accepted for ``quiet_s``: while valid
    setpoints keep coming, a refused one among them (another process naming the bound
    source) is not answered, so the controller keeps the valid reference; a source that
    itself goes bad gets its motion held.

    Parameters
    ----------
    lockstep : bool
    quiet_s : float
        Realtime: seconds without an accepted setpoint before a refused one is answered.
    """

    def __init__(self, lockstep: bool, quiet_s: float = REFUSED_QUIET_S) -> None:
        self.lockstep, self.quiet_s = bool(lockstep), float(quiet_s)
        self._accepted_s = -math.inf

    def accepted(self, now_s: float) -> None:
        """A setpoint was accepted at ``now_s`` (s, any monotonic clock)."""
        self._accepted_s = now_s

    def answer(self, now_s: float) -> bool:
        """True if the setpoint refused at ``now_s`` is answered with the held reference."""
        return self.lockstep or now_s - self._accepted_s >= self.quiet_s


def refusal_kind(reason: str) -> str:
    """The kind of a refusal reason of :class:`LegReferenceGenerator`: ``unreachable``,
    ``too_fast`` or ``nonfinite`` (a non-finite or malformed setpoint)."""
    if reason.startswith('unreachable'):
        return 'unreachable'
    if reason.startswith('too fast'):
        return 'too_fast'
    return 'nonfinite'


# The held reference's zero derivatives, shared (read-only: results are never written).
_ZERO6 = np.zeros(6)
_ZERO6.setflags(write=False)


def _result(q, x, v, a, j, accepted, reason) -> LegReferenceResult:
    # the frozen dataclass's __init__ sets seven fields one object.__setattr__ at a time
    obj = object.__new__(LegReferenceResult)
    object.__setattr__(obj, '__dict__', {'length_m': q, 'stroke_m': x, 'velocity_m_s': v,
                                         'acceleration_m_s2': a, 'jerk_m_s3': j, 'accepted': accepted,
                                         'reason': reason})
    return obj


class PoseEstimator:
    """Forward kinematics of measured strokes, warm-started from the last solution.

    Parameters
    ----------
    geom : Geometry
    tol_m : float
        Newton tolerance on max |IK(X) - q| (m).
    max_iter : int
        Newton iteration cap per solve.
    """

    def __init__(self, geom: Geometry, tol_m: float = 1e-10, max_iter: int = 20):
        if not (np.isfinite(tol_m) and tol_m > 0):
            raise ValueError(f'fk tol_m must be > 0, got {tol_m!r}')
        if int(max_iter) < 1:
            raise ValueError(f'fk max_iter must be >= 1, got {max_iter!r}')
        self.geom = geom
        self.tol_m = float(tol_m)
        self.max_iter = int(max_iter)
        # The stateful solver keeps the last Jacobian factorization: along a 500 Hz
        # stream most solves need no new factorization (scripts/bench.sh kinematics).
        self._solver = ForwardKinematicsSolver(geom, tol_m=self.tol_m, max_iter=self.max_iter)
        self._guess = geom.neutral_pose.copy()

    def update(self, stroke_m) -> FKResult:
        q = np.asarray(stroke_m, dtype=float) + self.geom.q0_m
        res = self._solver.solve(q, self._guess)
        if res.success:
            # Only a converged pose may seed the next solve; after a failure the last
            # good pose is the best guess we have.
            self._guess = res.pose.copy()
        return res
