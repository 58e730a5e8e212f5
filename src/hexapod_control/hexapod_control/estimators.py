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

The arithmetic is in :mod:`hexapod_control.kernels` (one implementation, also used by
the controllers' step kernels); each object holds its parameters and state in one
float64 block (``block``, layout in the kernels' docstring).  A controller passes views
into its own state array as ``block``, so its estimators are these objects and its
step kernel updates them in place.
"""
from __future__ import annotations

import math

import numpy as np

from . import _validation as _v
from . import kernels as _k
from .hydraulics import HydraulicConstants, raw_leg_acceleration

#: The "not given" array of the kernels' optional inputs (read-only, like every LegSensors array).
NO_VALUE = np.zeros(6)
NO_VALUE.setflags(write=False)


def _dt(dt_s: float) -> float:
    dt = float(dt_s)
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt_s must be finite and > 0, got {dt_s!r}")
    return dt


def _block(block, rows: int) -> np.ndarray:
    if block is None:
        return np.zeros((rows, 6))
    if not (isinstance(block, np.ndarray) and block.shape == (rows, 6) and block.dtype == np.float64):
        raise ValueError(f"block must be a float64 array of shape ({rows}, 6)")
    block[...] = 0.0
    return block


class _Tracker:
    """Common storage of the two trackers: a (6, 6) block, see :mod:`hexapod_control.kernels`."""

    _kind = 0.0

    def __init__(self, bandwidth_hz: float, damping: float, block) -> None:
        self.bandwidth_hz = _v.positive("velocity_bandwidth_hz", bandwidth_hz)
        self.block = _block(block, 6)
        self.block[4, 1:4] = (self._kind, 2.0 * math.pi * self.bandwidth_hz, damping)
        self.block[5, 0] = math.nan            # no gains cached yet

    @property
    def position(self) -> np.ndarray:
        """Filtered position (m), shape (6,) (a copy)."""
        return self.block[0].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Velocity estimate (m/s), shape (6,) (a copy)."""
        return self.block[1].copy()

    def gains(self, dt_s: float) -> np.ndarray:
        """The correction gains for step ``dt_s`` (s): ``[alpha, beta/dt, 0]`` (velocity
        estimator) or ``L`` of ``[x, v, b] += L r`` (biased tracker), shape (3,)."""
        _k.tracker_gains(self.block, _dt(dt_s))
        return self.block[5, 1:4].copy()

    def reset(self, x0, v0=None) -> None:
        """Position ``x0`` (m, (6,)), velocity ``v0`` (m/s, default 0), bias 0."""
        _k.tracker_reset(self.block, _v.legs(x0), NO_VALUE if v0 is None else _v.legs(v0), v0 is not None)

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
            prediction.  None: zero acceleration.

        Returns
        -------
        ndarray, shape (6,)
            Velocity estimate (m/s).
        """
        dt = _dt(dt_s)
        has = acceleration is not None
        _k.tracker_update(self.block, _v.legs(x), dt, _v.legs(acceleration) if has else NO_VALUE, has)
        return self.block[1].copy()


class VelocityEstimator(_Tracker):
    """Second-order tracking differentiator for position -> (position, velocity).

    Parameters
    ----------
    bandwidth_hz : float
        Natural frequency ``w / 2 pi`` of the error dynamics (Hz), > 0.
    damping : float, optional
        Damping ratio ``zeta`` (> 0), default 1 (critically damped, no overshoot).
    block : ndarray (6, 6), optional
        Storage (e.g. a view into a controller's state); default its own.

    Attributes
    ----------
    position, velocity : ndarray, shape (6,)
        Filtered position (m) and velocity estimate (m/s).
    """

    _kind = 0.0

    def __init__(self, bandwidth_hz: float, damping: float = 1.0, *, block=None) -> None:
        self.damping = _v.positive("velocity_damping", damping)
        super().__init__(bandwidth_hz, self.damping, block)


class BiasedAccelerationTracker(_Tracker):
    """Three-state tracker: position, velocity and the bias of a measured acceleration.

    Model per leg: ``x' = v``, ``v' = a_m - b``, ``b' = 0`` with ``a_m`` the measured
    acceleration (here ``(A1 P1 - A2 P2 - F_d)/m``, biased on a rig by the seal friction
    the paper's model leaves out, ``b = (b_v x' + F_c sgn x')/m``, up to ~10 m/s^2)
    and ``x`` the position sample.  Predict with ``a_m`` (trapezoid, as
    :class:`VelocityEstimator`), correct with the position residual ``r``:
    ``[x, v, b] += L r``.  The gains place the three poles of the
    discrete error dynamics ``(I - L H) Phi`` at ``exp(-w dt)`` (Ackermann, closed form in
    :func:`hexapod_control.kernels.tracker_gains`), so the velocity is unbiased for any
    constant (and tracks a slowly varying) bias, and the fast part of the velocity still
    comes from ``a_m`` without the lag of a pure differentiator.  ``bias`` (m/s^2) is the
    estimate of ``b``; ``a_m - bias`` is an unbiased acceleration.

    Parameters
    ----------
    bandwidth_hz : float
        ``w / 2 pi`` (Hz), > 0: the triple pole of the error dynamics.
    block : ndarray (6, 6), optional
        Storage; default its own.
    """

    _kind = 1.0

    def __init__(self, bandwidth_hz: float, *, block=None) -> None:
        super().__init__(bandwidth_hz, 1.0, block)

    @property
    def bias(self) -> np.ndarray:
        """Estimated acceleration bias (m/s^2), shape (6,) (a copy)."""
        return self.block[2].copy()

    def update(self, x, dt_s: float, acceleration=None) -> np.ndarray:
        """Position sample ``x`` (m) and measured acceleration (m/s^2, default 0); returns
        the velocity (m/s)."""
        return super().update(x, dt_s, acceleration)


class LowPassFilter:
    """First-order low-pass ``y' = w (x - y)``, exactly discretized, unit DC gain.

    Parameters
    ----------
    bandwidth_hz : float
        Corner frequency ``w / 2 pi`` (Hz), > 0.
    block : ndarray (2, 6), optional
        Storage; default its own.
    """

    def __init__(self, bandwidth_hz: float, name: str = "bandwidth_hz", *, block=None) -> None:
        self.bandwidth_hz = _v.positive(name, bandwidth_hz)
        self.block = _block(block, 2)
        self.block[1, 1] = 2.0 * math.pi * self.bandwidth_hz

    @property
    def value(self) -> np.ndarray:
        """Filtered value, shape (6,) (a copy)."""
        return self.block[0].copy()

    def reset(self, x0) -> None:
        """Set the output to ``x0`` (shape (6,))."""
        _k.lowpass_reset(self.block, _v.legs(x0))

    def update(self, x, dt_s: float) -> np.ndarray:
        """Filter one sample ``x`` (6,); returns the filtered value (6,)."""
        _k.lowpass_update(self.block, _v.legs(x), _dt(dt_s))
        return self.block[0].copy()


class AccelerationEstimator(LowPassFilter):
    """Leg acceleration ``(A1 P1 - A2 P2 - F_d)/m`` (m/s^2), low-passed.

    Parameters
    ----------
    hydraulics : HydraulicConstants
    bandwidth_hz : float
        Low-pass corner (Hz), > 0.
    block : ndarray (2, 6), optional
        Storage; default its own.
    """

    def __init__(self, hydraulics: HydraulicConstants, bandwidth_hz: float, *, block=None) -> None:
        super().__init__(bandwidth_hz, "acceleration_bandwidth_hz", block=block)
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
    block : ndarray (3, 6), optional
        Storage; default its own.
    """

    def __init__(self, bandwidth_hz: float | None, name: str = "bandwidth_hz", *, block=None) -> None:
        self.bandwidth_hz = None if bandwidth_hz is None else _v.positive(name, bandwidth_hz)
        self.block = _block(block, 3)
        self.block[2, 1] = math.inf if bandwidth_hz is None else 2.0 * math.pi * self.bandwidth_hz

    @classmethod
    def from_time_constant(cls, tau_s: float, name: str = "tau_s", *, block=None) -> "FilteredDerivative":
        """Build from a time constant ``tau_s`` (s, >= 0; 0 = raw difference)."""
        tau = _v.nonnegative(name, tau_s)
        return cls(None if tau == 0.0 else 1.0 / (2.0 * math.pi * tau), name, block=block)

    @property
    def previous(self) -> np.ndarray:
        """The previous sample, shape (6,) (a copy)."""
        return self.block[0].copy()

    @property
    def derivative(self) -> np.ndarray:
        """The filtered derivative, shape (6,) (a copy)."""
        return self.block[1].copy()

    def reset(self, x0, d0=None) -> None:
        """Take ``x0`` (6,) as the previous sample and ``d0`` (default 0) as the rate."""
        _k.derivative_reset(self.block, _v.legs(x0), NO_VALUE if d0 is None else _v.legs(d0), d0 is not None)

    def update(self, x, dt_s: float) -> np.ndarray:
        """Process sample ``x`` (6,); returns the filtered derivative (units of x per s)."""
        _k.derivative_update(self.block, _v.legs(x), _dt(dt_s))
        return self.block[1].copy()
