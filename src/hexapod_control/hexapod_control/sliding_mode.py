"""Sliding-mode law with adaptation (23)-(38): NCFS (load cells) and NCFO (observer).

Per leg, with ``e = x_L - x_Ld`` (23):

    s     = e'' + 2 lambda e' + lambda^2 e                        (24)
    u_hat = -f_hat + x_Ld''' - 2 lambda e'' - lambda^2 e'         (29)
    v     = -k sat(s / phi)                                       (30)
    u     = (u_hat + v) / g_hat                                   (28)

    f_hat = -theta_hat1 phi1 x2 - theta_hat2 phi2 (P1 - P2) - theta_hat3 F_d'
    g_hat =  theta_hat4 phi4  (> 0: theta_min4 > 0 and floored square roots)

Closed loop (derivation): ``s' = e''' + 2 lambda e'' + lambda^2 e'`` and
``e''' = f + g u - x_Ld'''``; with ``g u = g_hat u + theta_tilde4 phi4 u`` and
``g_hat u = u_hat + v`` this is ``s' = f - f_hat + v + theta_tilde4 phi4 u``, i.e.

    s' = -theta_tilde1 phi1 x2 - theta_tilde2 phi2 (P1-P2) - theta_tilde3 F_d_hat'
         + theta_tilde4 phi4 u + v - theta3 (F_d' - F_d_hat')

``theta_tilde = theta - theta_hat``.  With ``V1 = s^2/2 + sum Gamma_i theta_tilde_i^2/2``
and constant theta, ``V1' = s s' - sum Gamma_i theta_tilde_i theta_hat_i'``, so the
adaptation laws (34)-(37) cancel each ``theta_tilde`` term:

    theta_hat' = Proj(Gamma^-1 Y),  Y = [-phi1 x2 s, -phi2 (P1-P2) s, -F_d_hat' s, phi4 u s]

leaving ``V1' <= -k sat(s/phi) s - theta3 F_d_tilde' s`` (40).  ``u`` in ``Y`` is the
*applied* (saturated) input.  ``u`` is clipped to ``[-u_max, u_max]``; while clipped the
Lyapunov argument does not hold (flagged in ``ControlOutput.saturated``).

Projection (38) and its discrete form: the rate is zeroed where the estimate sits on
a bound and the rate points outwards; the estimate is then advanced by explicit Euler
``theta_hat += dt * rate`` and clipped into ``[theta_min, theta_max]``, so estimates can
never leave the bounds whatever the inputs.  Adaptation runs for
``t_s >= adaptation.start_time_s`` when enabled; it is applied after ``u`` is computed,
so the output of step ``k`` uses the estimate of step ``k-1``.

Supply pressure: the measured ``P_s`` is used; a reading not above ``P_r`` (failed
sensor) falls back to the nominal ``HydraulicConstants.supply_pressure_pa``.

Signals: ``x2`` from :class:`~hexapod_control.estimators.VelocityEstimator` (position
only, or aided by the force-balance acceleration: ``EstimatorParams.velocity_uses_acceleration``;
optionally with an acceleration-bias state, :class:`~hexapod_control.estimators.BiasedAccelerationTracker`),
``x_L''`` from ``(A1 P1 - A2 P2 - F_d)/m`` low-passed, ``F_d'`` by a filtered
derivative; the sensors' ideal overrides replace them when given.

Sampled-data reading of the law (documented choices, all off by default so that the
defaults are the law as printed; ``config/controllers.yaml`` switches them on, with
the measurements that motivated them):

* ``SlidingModeParams.velocity_lead_s``: the cancelled ``theta_hat1 phi1 x2`` uses
  ``x2 + T_lead a`` (``a`` the reference acceleration by default): ``T_lead = dt/2``
  is the mid-point of the zero-order hold (plus the valve lag on a real valve).
* ``SlidingModeParams.measured_velocity_weight`` ``kappa``: the cancelled term uses
  ``kappa x2 + (1 - kappa) x_Ld'`` (desired compensation for the rest), so the estimated
  velocity's noise enters ``kappa``-fold and ``(1 - kappa) theta1 phi1 e'`` is left
  to act as hydraulic stiffness on the error.
* :meth:`_SlidingModeController.set_command_delay`: a known sample-to-command delay
  ``d`` (a realtime loop: transport and compute) moves the interval the command acts
  over to ``[t_k + d, t_{k+1} + d)``, so the lead becomes ``T_lead + d`` (0 by
  default: the lockstep loop's command acts from the sample).
* ``SlidingModeParams.cavitation_clamp_pa``: a chamber at the anti-cavitation limit
  drops out of the regressors (:func:`~hexapod_control.hydraulics.regressors`).
* ``AdaptationParams.theta_before_start``: the estimate before ``start_time_s``; the
  adaptation test then starts from ``theta_hat0``.

Per-step order inside :meth:`_SlidingModeController.step`: velocity estimate ->
``F_d``, ``F_d'``, ``x_L''`` -> (switch-on of the adaptation test) -> law with the
previous ``theta_hat`` -> adaptation update with the applied ``u``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _scalar, _validation as _v
from .estimators import AccelerationEstimator, BiasedAccelerationTracker, FilteredDerivative, VelocityEstimator
from .hydraulics import HydraulicConstants, Regressors, raw_leg_acceleration, regressors
from .interface import ControlOutput, LegReference, LegSensors, check_inputs, safe_output
from .params import AdaptationParams, EstimatorParams, SlidingModeParams


def sat(x):
    """Unit saturation (31): ``x`` clipped to ``[-1, 1]``."""
    return np.clip(x, -1.0, 1.0)


@dataclass(frozen=True)
class LawResult:
    """Everything the sliding-mode law computed for one sample (each shape (6,)).

    Attributes
    ----------
    u : applied input (V), saturated.       u_unsat : ``(u_hat + v)/g_hat`` (V).
    e, e_d, e_dd : tracking error and its derivatives (m, m/s, m/s^2).
    s : sliding variable (m/s^2).           u_hat, v : (m/s^3).
    f_hat : (m/s^3).                        g_hat : (m/s^3 per V), > 0.
    regressors : :class:`~hexapod_control.hydraulics.Regressors`.
    saturated : bool (6,).
    """

    u: np.ndarray
    u_unsat: np.ndarray
    e: np.ndarray
    e_d: np.ndarray
    e_dd: np.ndarray
    s: np.ndarray
    u_hat: np.ndarray
    v: np.ndarray
    f_hat: np.ndarray
    g_hat: np.ndarray
    regressors: Regressors
    saturated: np.ndarray


def sliding_mode_law(hc: HydraulicConstants, gains: SlidingModeParams, theta_hat, x_L, x_L_d, x_L_dd,
                     P1, P2, F_d_rate, ref: LegReference, supply_pressure_pa=None, x2_cancel=None) -> LawResult:
    """Evaluate (23)-(31) for the six legs.

    Parameters
    ----------
    hc : HydraulicConstants
    gains : SlidingModeParams
    theta_hat : array_like, shape (6, 4)
        Current estimates ``[theta1..theta4]`` per leg.
    x_L, x_L_d, x_L_dd : array_like, shape (6,)
        Stroke (m), its velocity (m/s) and acceleration (m/s^2) (measured/estimated).
    P1, P2 : array_like, shape (6,)
        Cap and rod pressures (Pa).
    F_d_rate : array_like, shape (6,)
        Load-force derivative used in ``f_hat`` (N/s).
    ref : LegReference
    supply_pressure_pa : float, optional
        Measured ``P_s`` (Pa); default ``hc.supply_pressure_pa``.
    x2_cancel : array_like, shape (6,), optional
        Velocity used in the cancelled term ``theta_hat1 phi1 x2`` of ``f_hat`` (m/s);
        default ``x_L_d``.  The controllers pass ``x_L_d + T_lead a`` when
        ``SlidingModeParams.velocity_lead_s = T_lead > 0`` (ZOH mid-point, valve lag),
        with ``x_L_d`` blended with the reference velocity by
        ``SlidingModeParams.measured_velocity_weight``.

    Returns
    -------
    LawResult
    """
    th = np.asarray(theta_hat, dtype=float).reshape(6, 4)
    lam = gains.lambda_1_s
    with np.errstate(all="ignore"):
        e = np.asarray(x_L, float) - ref.stroke_m
        e_d = np.asarray(x_L_d, float) - ref.velocity_m_s
        e_dd = np.asarray(x_L_dd, float) - ref.acceleration_m_s2
        s = e_dd + 2.0 * lam * e_d + lam * lam * e
        dP = np.asarray(P1, float) - np.asarray(P2, float)
        # phi1, phi2 do not depend on the branch; evaluate once with +1 to build f_hat
        cl = gains.cavitation_clamp_pa if gains.cavitation_clamp_pa > 0.0 else None
        r = regressors(hc, x_L, P1, P2, np.ones(6), gains.dp_floor_pa, supply_pressure_pa, cl)
        x2c = np.asarray(x_L_d if x2_cancel is None else x2_cancel, float)
        f_hat = -th[:, 0] * r.phi1 * x2c - th[:, 1] * r.phi2 * dP \
            - th[:, 2] * np.asarray(F_d_rate, float)
        u_hat = -f_hat + ref.jerk_m_s3 - 2.0 * lam * e_dd - lam * lam * e_d
        v = -gains.switching_gain_m_s3 * sat(s / gains.boundary_layer_m_s2)
        num = u_hat + v
        # sign of the intended u = sign of the numerator (g_hat > 0 on either branch)
        r = regressors(hc, x_L, P1, P2, np.where(num >= 0.0, 1.0, -1.0), gains.dp_floor_pa,
                       supply_pressure_pa, cl)
        if cl is not None:      # both chambers clamped: fall back to the unclamped model (g_hat > 0)
            both = r.phi4 <= 0.0
            if np.any(both):
                r0 = regressors(hc, x_L, P1, P2, np.where(num >= 0.0, 1.0, -1.0), gains.dp_floor_pa,
                                supply_pressure_pa)
                r = Regressors(*(np.where(both, a0, a1) if isinstance(a1, np.ndarray) else a1
                                 for a0, a1 in zip(r0, r)))
        g_hat = th[:, 3] * r.phi4
        u_unsat = num / g_hat
    umax = gains.u_max_v
    u_unsat = np.nan_to_num(u_unsat, nan=0.0, posinf=np.inf, neginf=-np.inf)
    u = np.clip(u_unsat, -umax, umax)
    saturated = np.abs(u_unsat) > umax
    fin = lambda a: _v.bounded(a, np.finfo(float).max)  # noqa: E731  (inf -> max, NaN -> 0)
    return LawResult(u=u, u_unsat=fin(u_unsat), e=fin(e), e_d=fin(e_d), e_dd=fin(e_dd), s=fin(s),
                     u_hat=fin(u_hat), v=v, f_hat=fin(f_hat), g_hat=g_hat, regressors=r,
                     saturated=saturated)


def adaptation_regressor(law: LawResult, x_L_d, P1, P2, F_d_rate, u_applied) -> np.ndarray:
    """``Y`` of (34)-(37), shape (6, 4): ``theta_hat' = Proj(Gamma^-1 Y)``.

    ``Y = [-phi1 x2 s, -phi2 (P1 - P2) s, -F_d' s, phi4 u s]`` per leg.
    """
    r, s = law.regressors, law.s
    with np.errstate(all="ignore"):
        Y = np.stack([-r.phi1 * np.asarray(x_L_d, float) * s,
                      -r.phi2 * (np.asarray(P1, float) - np.asarray(P2, float)) * s,
                      -np.asarray(F_d_rate, float) * s,
                      r.phi4 * np.asarray(u_applied, float) * s], axis=1)
    return Y


def project(theta_hat, rate, theta_min, theta_max) -> np.ndarray:
    """Discontinuous projection (38), elementwise.

    Parameters
    ----------
    theta_hat, rate : array_like, shape (..., 4)
    theta_min, theta_max : array_like, shape (4,)

    Returns
    -------
    ndarray
        ``rate`` with the entries zeroed where ``theta_hat >= theta_max`` and
        ``rate > 0`` or ``theta_hat <= theta_min`` and ``rate < 0``.
    """
    th = np.asarray(theta_hat, float)
    rate = np.asarray(rate, float)
    block = ((th >= theta_max) & (rate > 0.0)) | ((th <= theta_min) & (rate < 0.0))
    return np.where(block, 0.0, rate)


def adaptation_step(theta_hat, Y, params: AdaptationParams, dt_s: float) -> np.ndarray:
    """One explicit-Euler step of (34)-(38) followed by clipping into the bounds.

    Parameters
    ----------
    theta_hat : array_like, shape (6, 4)
        Estimates, assumed within bounds.
    Y : array_like, shape (6, 4)
        Regressor of :func:`adaptation_regressor`; non-finite entries are ignored
        (no update of that entry).
    params : AdaptationParams
    dt_s : float
        Step (s), > 0.

    Returns
    -------
    ndarray, shape (6, 4)
        New estimates, always within ``[theta_min, theta_max]``.
    """
    th = np.asarray(theta_hat, float).reshape(6, 4)
    with np.errstate(all="ignore"):
        rate = params.rate_gain * np.asarray(Y, float)
        rate = np.where(np.isfinite(rate), rate, 0.0)
        rate = project(th, rate, params.theta_min, params.theta_max)
        new = th + float(dt_s) * rate
    new = np.where(np.isfinite(new), new, th)
    return np.clip(new, params.theta_min, params.theta_max)


def lyapunov_v1(s, theta_true, theta_hat, params: AdaptationParams) -> float:
    """``V1`` of (32) summed over the legs: ``sum(s^2/2 + Gamma theta_tilde^2/2)``."""
    tt = np.asarray(theta_true, float) - np.asarray(theta_hat, float)
    return float(0.5 * np.sum(np.asarray(s, float) ** 2) + 0.5 * np.sum(params.gamma * tt ** 2))


class _SlidingModeController:
    """Shared machinery of NCFS and NCFO (not part of the public API)."""

    mode = ""
    #: Run :mod:`._scalar` (the same arithmetic on floats, several times faster) where it
    #: applies; False forces this module's numpy formulation (the reference).
    use_scalar_path = True

    def __init__(self, params: SlidingModeParams, hydraulics: HydraulicConstants,
                 estimators: EstimatorParams) -> None:
        if not isinstance(params, SlidingModeParams):
            raise ValueError("params must be a SlidingModeParams")
        if not isinstance(hydraulics, HydraulicConstants):
            raise ValueError("hydraulics must be a HydraulicConstants")
        if not isinstance(estimators, EstimatorParams):
            raise ValueError("estimators must be an EstimatorParams")
        self.params, self.hydraulics, self.estimator_params = params, hydraulics, estimators
        self.bias_tracker = None
        if estimators.velocity_uses_acceleration and estimators.acceleration_bias_estimation:
            self.velocity = BiasedAccelerationTracker(estimators.velocity_bandwidth_hz)
            self.bias_tracker = self.velocity
        else:
            self.velocity = VelocityEstimator(estimators.velocity_bandwidth_hz, estimators.velocity_damping)
            if estimators.acceleration_bias_estimation:
                self.bias_tracker = BiasedAccelerationTracker(estimators.acceleration_bias_bandwidth_hz)
        self.acceleration = AccelerationEstimator(hydraulics, estimators.acceleration_bandwidth_hz)
        self.force_rate = FilteredDerivative(estimators.force_rate_bandwidth_hz, "force_rate_bandwidth_hz")
        self.theta_hat = self._initial_theta()
        self._switched_on = False
        self.last_u = np.zeros(6)
        self._last_raw_acceleration = np.zeros(6)
        self.command_delay_s = 0.0

    def set_command_delay(self, delay_s: float) -> None:
        """Sample-to-command delay ``d`` (s) of the loop this controller runs in.

        The command computed from the sample at ``t_k`` acts over ``[t_k + d, t_{k+1} + d)``;
        the cancelled ``theta_hat1 phi1 x2`` is predicted ``velocity_lead_s + d`` ahead
        (the mid-point of that interval with ``velocity_lead_s = dt/2``).  Kept across
        :meth:`reset`, hand-overs and gain updates (it describes the loop, not the law).

        Parameters
        ----------
        delay_s : float
            Finite, in ``[0, 1]`` s; anything else raises ``ValueError``.
        """
        try:
            d = float(delay_s)
        except (TypeError, ValueError):
            d = math.nan
        if not (math.isfinite(d) and 0.0 <= d <= 1.0):
            raise ValueError(f"command_delay_s must be finite and in [0, 1] s, got {delay_s!r}")
        self.command_delay_s = d

    def _initial_theta(self) -> np.ndarray:
        ad = self.params.adaptation
        th0 = ad.theta_hat0 if ad.theta_before_start is None else ad.theta_before_start
        return np.tile(th0, (6, 1))

    # --- hooks -----------------------------------------------------------
    def _velocity_acceleration(self, sensors: LegSensors):
        """Acceleration fed to the velocity estimator when ``velocity_uses_acceleration``:
        NCFS the raw force balance with the load cells at this sample."""
        return _v.bounded(raw_leg_acceleration(
            self.hydraulics, _v.bounded(sensors.cap_pressure_pa, _v.INPUT_CLIP),
            _v.bounded(sensors.rod_pressure_pa, _v.INPUT_CLIP), _v.bounded(sensors.load_force_n, _v.INPUT_CLIP)))

    def _acceleration_bias(self):
        """Bias of the force-balance acceleration (0 without a bias tracker)."""
        return 0.0 if self.bias_tracker is None else self.bias_tracker.bias

    def _load_force(self, sensors: LegSensors, x_L, x_L_d, dt):
        """Return (F_d, F_d_rate, x_L_dd) for the law."""
        raise NotImplementedError

    def _reset_extra(self, x_L0) -> None:
        pass

    # --- interface -------------------------------------------------------
    def reset(self, x_L0) -> None:
        """Legs at rest at ``x_L0`` (m, (6,)); ``theta_hat`` back to ``theta_hat0``."""
        x0 = _v.legs(x_L0)
        self.velocity.reset(x0)
        if self.bias_tracker is not None:
            self.bias_tracker.reset(x0)
        self.acceleration._initialised = False
        self.force_rate._initialised = False
        self.theta_hat = self._initial_theta()
        self._switched_on = False
        self.last_u = np.zeros(6)
        self._reset_extra(x0)

    def initialize_from(self, u_prev, sensors: LegSensors, ref: LegReference) -> None:
        """Re-initialise the estimators at the current sample (not bumpless, see
        :func:`~hexapod_control.interface.bumpless_switch`); ``theta_hat`` is kept."""
        if not sensors.is_finite():
            raise ValueError("sensors must be finite for a hand-over")
        self.velocity.reset(sensors.stroke_m, sensors.stroke_velocity_m_s)
        if self.bias_tracker is not None and self.bias_tracker is not self.velocity:
            self.bias_tracker.reset(sensors.stroke_m, sensors.stroke_velocity_m_s)
        self.acceleration._initialised = False
        self.force_rate._initialised = False
        self.last_u = np.clip(np.nan_to_num(_v.legs(u_prev)), -self.params.u_max_v, self.params.u_max_v)
        self._reset_extra(sensors.stroke_m)

    def step(self, t_s: float, dt_s: float, sensors: LegSensors, ref: LegReference) -> ControlOutput:
        """One control period; see :class:`~hexapod_control.interface.LegController`."""
        why = check_inputs(t_s, dt_s, sensors, ref)
        if why:
            return safe_output(self.mode, why, self.theta_hat)
        return self.step_checked(t_s, dt_s, sensors, ref)

    def step_checked(self, t_s: float, dt_s: float, sensors: LegSensors, ref: LegReference) -> ControlOutput:
        """:meth:`step` for inputs that :func:`~hexapod_control.interface.check_inputs`
        has already accepted (the supervisor checks every sample once)."""
        dt = float(dt_s)
        if self.use_scalar_path and _scalar.applicable(self, sensors):
            return _scalar.step(self, t_s, dt, sensors, ref)
        clip = lambda a: _v.bounded(a, _v.INPUT_CLIP)  # noqa: E731
        x_L, P1, P2 = clip(sensors.stroke_m), clip(sensors.cap_pressure_pa), clip(sensors.rod_pressure_pa)
        ps = float(np.clip(sensors.supply_pressure_pa, 0.0, _v.INPUT_CLIP))
        if not ps > self.hydraulics.return_pressure_pa:      # failed supply sensor: use the nominal
            ps = self.hydraulics.supply_pressure_pa
        if sensors.stroke_velocity_m_s is not None:
            self.velocity.reset(x_L, clip(sensors.stroke_velocity_m_s))
            x_L_d = self.velocity.velocity.copy()
        else:
            acc = self._velocity_acceleration(sensors) if self.estimator_params.velocity_uses_acceleration else None
            x_L_d = self.velocity.update(x_L, dt, acc)
            if self.bias_tracker is not None and self.bias_tracker is not self.velocity:
                self.bias_tracker.update(x_L, dt, self._velocity_acceleration(sensors))
        F_d, F_d_rate, x_L_dd = self._load_force(sensors, x_L, x_L_d, dt)
        ad = self.params.adaptation
        active = bool(ad.enabled and float(t_s) >= ad.start_time_s)
        if active and not self._switched_on:
            self._switched_on = True
            if ad.theta_before_start is not None:   # the adaptation test starts from theta_hat0
                self.theta_hat = np.tile(ad.theta_hat0, (6, 1))
        if sensors.stroke_acceleration_m_s2 is not None:
            x_L_dd = clip(sensors.stroke_acceleration_m_s2)
        lead = self.params.velocity_lead_s + self.command_delay_s
        kappa = self.params.measured_velocity_weight
        x2c = None
        if lead > 0.0 or kappa < 1.0:
            x2c = x_L_d if kappa == 1.0 else kappa * x_L_d + (1.0 - kappa) * ref.velocity_m_s
            if lead > 0.0:
                a_lead = x_L_dd if self.params.velocity_lead_source == "measured" else ref.acceleration_m_s2
                x2c = x2c + lead * a_lead
        law = sliding_mode_law(self.hydraulics, self.params, self.theta_hat, x_L, x_L_d, x_L_dd,
                               P1, P2, F_d_rate, ref, ps, x2_cancel=x2c)
        if active:
            Y = adaptation_regressor(law, x_L_d, P1, P2, F_d_rate, law.u)
            self.theta_hat = adaptation_step(self.theta_hat, Y, ad, dt)
        self.last_u = law.u
        at_bound = (self.theta_hat <= ad.theta_min) | (self.theta_hat >= ad.theta_max)
        return ControlOutput(u=law.u, e=law.e, s=law.s, theta_hat=self.theta_hat,
                             load_force_used_n=_v.bounded(F_d), saturated=law.saturated,
                             theta_at_bound=at_bound, adaptation_active=active, mode=self.mode,
                             message="u saturated" if law.saturated.any() else "")


class NCFSController(_SlidingModeController):
    """Nonlinear control with force sensors: ``F_d`` from the load cells.

    Parameters
    ----------
    params : SlidingModeParams
    hydraulics : HydraulicConstants
    estimators : EstimatorParams

    ``F_d'`` is the filtered derivative of the load-cell force (bandwidth
    ``estimators.force_rate_bandwidth_hz``) unless ``sensors.load_force_rate_n_s`` is
    given; ``x_L''`` is ``(A1 P1 - A2 P2 - F_d)/m`` low-passed.
    """

    mode = "ncfs"

    def _load_force(self, sensors, x_L, x_L_d, dt):
        F_d = _v.bounded(sensors.load_force_n, _v.INPUT_CLIP)
        if sensors.load_force_rate_n_s is not None:
            self.force_rate.reset(F_d, _v.bounded(sensors.load_force_rate_n_s, _v.INPUT_CLIP))
            F_rate = self.force_rate.derivative.copy()
        else:
            F_rate = self.force_rate.update(F_d, dt)
        raw = raw_leg_acceleration(self.hydraulics, _v.bounded(sensors.cap_pressure_pa, _v.INPUT_CLIP),
                                   _v.bounded(sensors.rod_pressure_pa, _v.INPUT_CLIP), F_d)
        acc = self.acceleration.update(raw - self._acceleration_bias(), dt)
        return F_d, F_rate, acc


class NCFOController(_SlidingModeController):
    """Nonlinear control with the force observer (3): ``F_d`` not measured.

    Parameters
    ----------
    params : SlidingModeParams
    hydraulics : HydraulicConstants
    estimators : EstimatorParams
    observer : hexapod_control.force_observer.ForceObserver

    ``F_d_hat`` comes from :meth:`ForceObserver.from_pressures` (forward kinematics of
    the measured legs, estimated leg velocity, pressures; ``tau_r`` omitted on
    purpose), its rate from a filtered derivative; ``x_L''`` is the observer's
    consistent leg acceleration ``(A1 P1 - A2 P2 - F_d_hat)/m``, low-passed.  The load
    cells (``sensors.load_force_n``) are ignored, and so is
    ``sensors.load_force_rate_n_s``.
    """

    mode = "ncfo"

    def __init__(self, params, hydraulics, estimators, observer) -> None:
        super().__init__(params, hydraulics, estimators)
        self.observer = observer
        self.last_force_n = np.zeros(6)

    def _reset_extra(self, x_L0) -> None:
        self.observer.reset(x_L0)
        self._last_raw_acceleration = np.zeros(6)

    def _velocity_acceleration(self, sensors):
        # the observer needs the velocity first: use its acceleration of the previous step
        return self._last_raw_acceleration

    def _observe(self, x_L, x_L_d, P1, P2):
        """(F_d_hat, raw leg acceleration) of the observer at clipped inputs; the state
        that the next step's velocity estimate uses is updated here."""
        try:
            with np.errstate(all="ignore"):
                F_hat, acc_raw = self.observer.from_pressures(x_L, x_L_d, P1, P2)
        except np.linalg.LinAlgError:  # singular Jacobian: keep the last estimate
            F_hat = self.last_force_n
            acc_raw = self.acceleration.value
        F_hat = _v.bounded(F_hat, _v.INPUT_CLIP)
        acc_raw = _v.bounded(acc_raw)
        self.last_force_n = F_hat
        self._last_raw_acceleration = acc_raw
        return F_hat, acc_raw

    def _load_force(self, sensors, x_L, x_L_d, dt):
        F_hat, acc_raw = self._observe(x_L, x_L_d, _v.bounded(sensors.cap_pressure_pa, _v.INPUT_CLIP),
                                       _v.bounded(sensors.rod_pressure_pa, _v.INPUT_CLIP))
        F_rate = self.force_rate.update(F_hat, dt)
        acc = self.acceleration.update(acc_raw - self._acceleration_bias(), dt)
        return F_hat, F_rate, acc
