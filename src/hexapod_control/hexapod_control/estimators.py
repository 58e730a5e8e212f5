"""Signal estimators the laws need, vectorized over the six legs.

The rig has no velocity sensor and the load cells give force, not its rate, so:

* :class:`VelocityEstimator`: leg velocity from sampled position, a second-order
  tracking differentiator (an alpha-beta tracker).  In continuous time it is the
  observer ``xh' = vh + 2 zeta w (x - xh)``, ``vh' = w^2 (x - xh)`` with the error
  dynamics ``s^2 + 2 zeta w s + w^2``; discretely its two poles are placed at
  ``exp(s_i dt)`` (pole matching), so it is stable for any ``dt`` and, being a type-2
  loop, tracks a ramp with zero steady-state error in position *and* velocity
  (velocity of a ramp converges exactly to the slope).  ``w = 2 pi bandwidth_hz``.
  Optionally a measured acceleration ``a`` (here ``(A1 P1 - A2 P2 - F_d)/m``) drives the
  prediction (``vh' = a + w^2 (x - xh)``, a complementary filter): position then only
  corrects the drift below ``w`` and the fast part of the velocity comes from ``a``
  without the tracker's lag.  The prediction integrates ``a`` exactly for an ``a``
  linear over the step (trapezoid on the velocity).
* :class:`LowPassFilter` / :class:`AccelerationEstimator`: first-order low-pass,
  ``y' = w (x - y)``, exactly discretized (``y += (1 - exp(-w dt)) (x - y)``); unit DC
  gain.  The acceleration estimator filters ``(A1 P1 - A2 P2 - F_d)/m``.
* :class:`FilteredDerivative`: ``s / (tau s + 1)`` with ``tau = 1/w``,
  ``d_k = a d_{k-1} + (1 - a)(x_k - x_{k-1})/dt``, ``a = exp(-w dt)``; a ramp's
  derivative converges exactly to the slope.  Used for the load-force rate.

Every class has ``reset(x0)`` and ``update(x, dt_s) -> estimate``; inputs and outputs
are shape (6,).  The first ``update`` after construction without ``reset`` initialises
the state from that sample (zero rate).  States are kept finite (clipped to +-1e12) so
that an absurd sample can never poison later steps with inf/NaN.
"""
from __future__ import annotations

import cmath
import math

import numpy as np

from . import _validation as _v
from .hydraulics import HydraulicConstants, raw_leg_acceleration


def _dt(dt_s: float) -> float:
    dt = float(dt_s)
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt_s must be finite and > 0, got {dt_s!r}")
    return dt


class VelocityEstimator:
    """Second-order tracking differentiator for position -> (position, velocity).

    Parameters
    ----------
    bandwidth_hz : float
        Natural frequency ``w / 2 pi`` of the error dynamics (Hz), > 0.
    damping : float, optional
        Damping ratio ``zeta`` (> 0), default 1 (critically damped, no overshoot).

    Attributes
    ----------
    position : ndarray, shape (6,)
        Filtered position (m).
    velocity : ndarray, shape (6,)
        Velocity estimate (m/s).
    """

    def __init__(self, bandwidth_hz: float, damping: float = 1.0) -> None:
        self.bandwidth_hz = _v.positive("velocity_bandwidth_hz", bandwidth_hz)
        self.damping = _v.positive("velocity_damping", damping)
        self._w = 2.0 * math.pi * self.bandwidth_hz
        self._coef_dt = None
        self._alpha = self._beta = 0.0
        self.position = np.zeros(6)
        self.velocity = np.zeros(6)
        self._last_acceleration = np.zeros(6)
        self._initialised = False

    def _coefficients(self, dt: float) -> tuple[float, float]:
        if self._coef_dt != dt:
            z = self.damping
            root = cmath.sqrt(z * z - 1.0)
            s1 = self._w * (-z + root)
            s2 = self._w * (-z - root)
            z1, z2 = cmath.exp(s1 * dt), cmath.exp(s2 * dt)
            # characteristic polynomial of the tracker: z^2 - (2 - a - b) z + (1 - a)
            alpha = 1.0 - (z1 * z2).real
            beta = 2.0 - alpha - (z1 + z2).real
            self._alpha, self._beta, self._coef_dt = alpha, beta, dt
        return self._alpha, self._beta

    def reset(self, x0, v0=None) -> None:
        """Set the state: position ``x0`` (m, (6,)), velocity ``v0`` (m/s, default 0)."""
        self.position = _v.bounded(np.array(_v.legs(x0)))
        self.velocity = np.zeros(6) if v0 is None else _v.bounded(np.array(_v.legs(v0)))
        self._last_acceleration = np.zeros(6)
        self._initialised = True

    def update(self, x, dt_s: float, acceleration=None) -> np.ndarray:
        """Process one position sample ``x`` (m, (6,)) taken ``dt_s`` after the last.

        Parameters
        ----------
        x : array_like, shape (6,)
            Position sample (m).
        dt_s : float
            Time since the previous sample (s), > 0.
        acceleration : array_like, shape (6,), optional
            Acceleration at this sample (m/s^2); with the previous one it drives the
            prediction.  None: pure tracking differentiator (zero acceleration).

        Returns
        -------
        ndarray, shape (6,)
            Velocity estimate (m/s).
        """
        dt = _dt(dt_s)
        x = _v.bounded(np.array(_v.legs(x)), _v.INPUT_CLIP)
        if not self._initialised:
            self.reset(x)
            return self.velocity.copy()
        a, b = self._coefficients(dt)
        if acceleration is None:
            pred = self.position + dt * self.velocity
            pred_v = self.velocity
            self._last_acceleration = np.zeros(6)
        else:
            acc = _v.bounded(np.array(_v.legs(acceleration)))
            a0 = self._last_acceleration
            pred = self.position + dt * self.velocity + dt * dt * (2.0 * a0 + acc) / 6.0
            pred_v = self.velocity + 0.5 * dt * (a0 + acc)
            self._last_acceleration = acc
        r = x - pred
        self.position = _v.bounded(pred + a * r)
        self.velocity = _v.bounded(pred_v + (b / dt) * r)
        return self.velocity.copy()


class BiasedAccelerationTracker:
    """Three-state tracker: position, velocity and the bias of a measured acceleration.

    Model per leg: ``x' = v``, ``v' = a_m - b``, ``b' = 0`` with ``a_m`` the measured
    acceleration (here ``(A1 P1 - A2 P2 - F_d)/m``, biased on a rig by the seal friction
    the paper's model leaves out, ``b = (b_v x' + F_c sgn x')/m``, up to ~10 m/s^2)
    and ``x`` the position sample.  Predict with ``a_m`` (trapezoid, as
    :class:`VelocityEstimator`), correct with the position residual ``r``:
    ``[x, v, b] += L r``.  The gains place the three poles of the
    discrete error dynamics ``(I - L H) Phi`` at ``exp(-w dt)`` (Ackermann), so the
    velocity is unbiased for any constant (and tracks a slowly varying) bias, and the
    fast part of the velocity still comes from ``a_m`` without the lag of a pure
    differentiator.  ``bias`` (m/s^2) is the estimate of ``b``; ``a_m - bias`` is an
    unbiased acceleration.

    Parameters
    ----------
    bandwidth_hz : float
        ``w / 2 pi`` (Hz), > 0: the triple pole of the error dynamics.
    """

    def __init__(self, bandwidth_hz: float) -> None:
        self.bandwidth_hz = _v.positive("velocity_bandwidth_hz", bandwidth_hz)
        self._w = 2.0 * math.pi * self.bandwidth_hz
        self._coef_dt = None
        self._L = np.zeros(3)
        self.position = np.zeros(6)
        self.velocity = np.zeros(6)
        self.bias = np.zeros(6)
        self._last_acceleration = np.zeros(6)
        self._initialised = False

    def _gains(self, dt: float) -> np.ndarray:
        if self._coef_dt != dt:
            Phi = np.array([[1.0, dt, -0.5 * dt * dt], [0.0, 1.0, -dt], [0.0, 0.0, 1.0]])
            C = np.array([[1.0, 0.0, 0.0]]) @ Phi
            O = np.vstack([C, C @ Phi, C @ Phi @ Phi])
            z = math.exp(-self._w * dt)
            I = np.eye(3)
            pPhi = (Phi - z * I) @ (Phi - z * I) @ (Phi - z * I)
            self._L = (pPhi @ np.linalg.solve(O, np.array([0.0, 0.0, 1.0]))).ravel()
            self._coef_dt = dt
        return self._L

    def reset(self, x0, v0=None) -> None:
        """Position ``x0`` (m), velocity ``v0`` (m/s, default 0), bias 0."""
        self.position = _v.bounded(np.array(_v.legs(x0)))
        self.velocity = np.zeros(6) if v0 is None else _v.bounded(np.array(_v.legs(v0)))
        self.bias = np.zeros(6)
        self._last_acceleration = np.zeros(6)
        self._initialised = True

    def update(self, x, dt_s: float, acceleration=None) -> np.ndarray:
        """Position sample ``x`` (m) and measured acceleration (m/s^2, default 0); returns
        the velocity (m/s)."""
        dt = _dt(dt_s)
        x = _v.bounded(np.array(_v.legs(x)), _v.INPUT_CLIP)
        if not self._initialised:
            self.reset(x)
            return self.velocity.copy()
        l1, l2, l3 = self._gains(dt)
        acc = np.zeros(6) if acceleration is None else _v.bounded(np.array(_v.legs(acceleration)))
        a0 = self._last_acceleration
        b = self.bias
        pred = self.position + dt * self.velocity + dt * dt * ((2.0 * a0 + acc) / 6.0 - 0.5 * b)
        pred_v = self.velocity + dt * (0.5 * (a0 + acc) - b)
        self._last_acceleration = acc
        r = x - pred
        self.position = _v.bounded(pred + l1 * r)
        self.velocity = _v.bounded(pred_v + l2 * r)
        self.bias = _v.bounded(b + l3 * r)   # L is for the state [x, v, b] of Phi (l3 < 0)
        return self.velocity.copy()


class LowPassFilter:
    """First-order low-pass ``y' = w (x - y)``, exactly discretized, unit DC gain.

    Parameters
    ----------
    bandwidth_hz : float
        Corner frequency ``w / 2 pi`` (Hz), > 0.
    """

    def __init__(self, bandwidth_hz: float, name: str = "bandwidth_hz") -> None:
        self.bandwidth_hz = _v.positive(name, bandwidth_hz)
        self._w = 2.0 * math.pi * self.bandwidth_hz
        self.value = np.zeros(6)
        self._initialised = False

    def reset(self, x0) -> None:
        """Set the output to ``x0`` (shape (6,))."""
        self.value = _v.bounded(np.array(_v.legs(x0)))
        self._initialised = True

    def update(self, x, dt_s: float) -> np.ndarray:
        """Filter one sample ``x`` (6,); returns the filtered value (6,)."""
        dt = _dt(dt_s)
        x = _v.bounded(np.array(_v.legs(x)), _v.STATE_CLIP)
        if not self._initialised:
            self.reset(x)
            return self.value.copy()
        c = -math.expm1(-self._w * dt)
        self.value = _v.bounded(self.value + c * (x - self.value))
        return self.value.copy()


class AccelerationEstimator(LowPassFilter):
    """Leg acceleration ``(A1 P1 - A2 P2 - F_d)/m`` (m/s^2), low-passed.

    Parameters
    ----------
    hydraulics : HydraulicConstants
    bandwidth_hz : float
        Low-pass corner (Hz), > 0.
    """

    def __init__(self, hydraulics: HydraulicConstants, bandwidth_hz: float) -> None:
        super().__init__(bandwidth_hz, "acceleration_bandwidth_hz")
        self.hydraulics = hydraulics

    def update_from_pressures(self, P1, P2, F_d, dt_s: float) -> np.ndarray:
        """Filter the force-balance acceleration from pressures (Pa) and load force (N)."""
        a = raw_leg_acceleration(self.hydraulics, _v.bounded(P1, _v.INPUT_CLIP),
                                 _v.bounded(P2, _v.INPUT_CLIP), _v.bounded(F_d, _v.INPUT_CLIP))
        return self.update(a, dt_s)


class FilteredDerivative:
    """Derivative through a first-order filter, ``s / (tau s + 1)``, ``tau = 1/w``.

    Parameters
    ----------
    bandwidth_hz : float or None
        Filter corner ``w / 2 pi`` (Hz), > 0.  ``None`` gives the raw backward
        difference ``(x_k - x_{k-1})/dt``.
    """

    def __init__(self, bandwidth_hz: float | None, name: str = "bandwidth_hz") -> None:
        self.bandwidth_hz = None if bandwidth_hz is None else _v.positive(name, bandwidth_hz)
        self._w = math.inf if bandwidth_hz is None else 2.0 * math.pi * self.bandwidth_hz
        self.previous = np.zeros(6)
        self.derivative = np.zeros(6)
        self._initialised = False

    @classmethod
    def from_time_constant(cls, tau_s: float, name: str = "tau_s") -> "FilteredDerivative":
        """Build from a time constant ``tau_s`` (s, >= 0; 0 = raw difference)."""
        tau = _v.nonnegative(name, tau_s)
        return cls(None if tau == 0.0 else 1.0 / (2.0 * math.pi * tau), name)

    def reset(self, x0, d0=None) -> None:
        """Take ``x0`` (6,) as the previous sample and ``d0`` (default 0) as the rate."""
        self.previous = _v.bounded(np.array(_v.legs(x0)), _v.INPUT_CLIP)
        self.derivative = np.zeros(6) if d0 is None else _v.bounded(np.array(_v.legs(d0)))
        self._initialised = True

    def update(self, x, dt_s: float) -> np.ndarray:
        """Process sample ``x`` (6,); returns the filtered derivative (units of x per s)."""
        dt = _dt(dt_s)
        x = _v.bounded(np.array(_v.legs(x)), _v.INPUT_CLIP)
        if not self._initialised:
            self.reset(x)
            return self.derivative.copy()
        a = math.exp(-self._w * dt)
        raw = (x - self.previous) / dt
        self.derivative = _v.bounded(a * self.derivative + (1.0 - a) * raw)
        self.previous = x
        return self.derivative.copy()
