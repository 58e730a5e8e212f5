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

Implementation: the whole step is one call of
:func:`hexapod_control.kernels.sliding_mode_step` (the law, regressors, projection and
estimators exist only there); the classes validate at the edge, pack the parameters
into a float64 vector when they are set, and hold the state in arrays that the kernel
updates (the estimator objects ``velocity``, ``bias_tracker``, ``acceleration``,
``force_rate`` are views into that state).  NCFO's forward kinematics and observer run
inside that kernel, on the observer's
:attr:`~hexapod_control.force_observer.ForceObserver.kernel_state`.
The functions :func:`sliding_mode_law`, :func:`adaptation_regressor`, :func:`project`
and :func:`adaptation_step` call the same kernels on their own arguments.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _validation as _v
from . import kernels as _k
from .estimators import NO_VALUE, AccelerationEstimator, BiasedAccelerationTracker, FilteredDerivative, VelocityEstimator
from .hydraulics import HydraulicConstants, Regressors
from .interface import (REFERENCE_REJECTED, SENSORS_REJECTED, ControlOutput, LegReference, LegSensors,
                        check_time, safe_output)
from .params import AdaptationParams, EstimatorParams, SlidingModeParams

#: :func:`hexapod_control.kernels.sat` elementwise: ``x`` clipped to ``[-1, 1]`` (31).
sat = np.vectorize(_k.sat, otypes=[float])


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


def gain_vector(gains: SlidingModeParams) -> np.ndarray:
    """The law's gains packed for :func:`hexapod_control.kernels.law_legs` (9,)."""
    return np.array([gains.lambda_1_s, gains.boundary_layer_m_s2, gains.switching_gain_m_s3, gains.u_max_v,
                     gains.dp_floor_pa, gains.velocity_lead_s, float(gains.velocity_lead_source == "measured"),
                     gains.measured_velocity_weight, gains.cavitation_clamp_pa])


def sliding_mode_law(hc: HydraulicConstants, gains: SlidingModeParams, theta_hat, x_L, x_L_d, x_L_dd,
                     P1, P2, F_d_rate, ref: LegReference, supply_pressure_pa=None, x2_cancel=None) -> LawResult:
    """Evaluate (23)-(31) for the six legs (:func:`hexapod_control.kernels.law_legs`).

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
    th = np.array(theta_hat, dtype=float).reshape(6, 4)
    ps = hc.supply_pressure_pa if supply_pressure_pa is None else float(supply_pressure_pa)
    xd = _v.legs(x_L_d)
    out = np.empty((_k.LAW_ROWS, 6))
    _k.law_legs(hc.vector(), gain_vector(gains), th, _v.legs(x_L), xd, _v.legs(x_L_dd), _v.legs(P1), _v.legs(P2),
                _v.legs(F_d_rate), ps, ref.stroke_m, ref.velocity_m_s, ref.acceleration_m_s2, ref.jerk_m_s3,
                xd if x2_cancel is None else _v.legs(x2_cancel), out)
    return LawResult(u=out[_k.L_U], u_unsat=out[_k.L_U_UNSAT], e=out[_k.L_E], e_d=out[_k.L_ED], e_dd=out[_k.L_EDD],
                     s=out[_k.L_S], u_hat=out[_k.L_U_HAT], v=out[_k.L_V], f_hat=out[_k.L_F_HAT],
                     g_hat=out[_k.L_G_HAT], regressors=Regressors(*out[_k.L_PHI1:_k.L_DP2 + 1]),
                     saturated=out[_k.L_SAT] != 0.0)


def adaptation_regressor(law: LawResult, x_L_d, P1, P2, F_d_rate, u_applied) -> np.ndarray:
    """``Y`` of (34)-(37), shape (6, 4): ``theta_hat' = Proj(Gamma^-1 Y)``.

    ``Y = [-phi1 x2 s, -phi2 (P1 - P2) s, -F_d' s, phi4 u s]`` per leg
    (:func:`hexapod_control.kernels.adaptation_regressor`).
    """
    r = law.regressors
    xd, p1, p2, fr, u = (_v.legs(a) for a in (x_L_d, P1, P2, F_d_rate, u_applied))
    return np.array([_k.adaptation_regressor(r.phi1[i], r.phi2[i], r.phi4[i], xd[i], p1[i] - p2[i], fr[i], u[i],
                                             law.s[i]) for i in range(6)])


def project(theta_hat, rate, theta_min, theta_max) -> np.ndarray:
    """Discontinuous projection (38), elementwise (:func:`hexapod_control.kernels.project`).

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
    th, rate = np.broadcast_arrays(np.asarray(theta_hat, float), np.asarray(rate, float))
    out = np.empty(th.shape)
    _k.project_rows(np.ascontiguousarray(th).reshape(-1, 4), np.ascontiguousarray(rate).reshape(-1, 4),
                    np.array(theta_min, float).reshape(4), np.array(theta_max, float).reshape(4), out.reshape(-1, 4))
    return out


def adaptation_step(theta_hat, Y, params: AdaptationParams, dt_s: float) -> np.ndarray:
    """One explicit-Euler step of (34)-(38) followed by clipping into the bounds
    (:func:`hexapod_control.kernels.adapt_row`).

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
    th = np.array(theta_hat, dtype=float).reshape(6, 4)
    _k.adapt_legs(th, np.array(Y, dtype=float).reshape(6, 4), np.array(params.rate_gain),
                  np.array(params.theta_min), np.array(params.theta_max), float(dt_s))
    return th


def lyapunov_v1(s, theta_true, theta_hat, params: AdaptationParams) -> float:
    """``V1`` of (32) summed over the legs: ``sum(s^2/2 + Gamma theta_tilde^2/2)``, over
    the adapted parameters only (``AdaptationParams.adapted``)."""
    tt = np.asarray(theta_true, float) - np.asarray(theta_hat, float)
    gamma = np.where(params.adapted, params.gamma, 0.0)
    return float(0.5 * np.sum(np.asarray(s, float) ** 2) + 0.5 * np.sum(gamma * tt ** 2))


#: NCFS: the observer argument of the step kernel, unused (writable like an observer's,
#: so that both laws share one compiled specialization).
_NO_OBSERVER = np.zeros((_k.OBS_ROWS, 6))


class _SlidingModeController:
    """Shared machinery of NCFS and NCFO (not part of the public API)."""

    mode = ""
    _is_ncfo = False

    def __init__(self, params: SlidingModeParams, hydraulics: HydraulicConstants,
                 estimators: EstimatorParams) -> None:
        if not isinstance(params, SlidingModeParams):
            raise ValueError("params must be a SlidingModeParams")
        if not isinstance(hydraulics, HydraulicConstants):
            raise ValueError("hydraulics must be a HydraulicConstants")
        if not isinstance(estimators, EstimatorParams):
            raise ValueError("estimators must be an EstimatorParams")
        self.hydraulics, self.estimator_params = hydraulics, estimators
        self._state = np.zeros((_k.SM_ROWS, 6))
        self._theta = np.zeros((6, 4))
        self._p = np.zeros(_k.SM_SIZE)
        self._sat_buf, self._bound_buf = np.empty(6, dtype=bool), np.empty((6, 4), dtype=bool)   # step_block's
        st, est = self._state, estimators
        self.bias_tracker = None
        vel = st[_k.S_VEL:_k.S_VEL + 6]
        if est.velocity_uses_acceleration and est.acceleration_bias_estimation:
            self.velocity = BiasedAccelerationTracker(est.velocity_bandwidth_hz, block=vel)
            self.bias_tracker = self.velocity
        else:
            self.velocity = VelocityEstimator(est.velocity_bandwidth_hz, est.velocity_damping, block=vel)
            if est.acceleration_bias_estimation:
                self.bias_tracker = BiasedAccelerationTracker(est.acceleration_bias_bandwidth_hz,
                                                              block=st[_k.S_BIAS:_k.S_BIAS + 6])
        self.acceleration = AccelerationEstimator(hydraulics, est.acceleration_bandwidth_hz,
                                                  block=st[_k.S_ACC:_k.S_ACC + 2])
        self.force_rate = FilteredDerivative(est.force_rate_bandwidth_hz, "force_rate_bandwidth_hz",
                                             block=st[_k.S_FR:_k.S_FR + 3])
        self.command_delay_s = 0.0
        self.params = params
        ad = params.adaptation
        self._theta[:] = ad.theta_hat0 if ad.theta_before_start is None else ad.theta_before_start
        self._obs = self._observer_state()
        self._warm_up()

    # --- parameters and state ------------------------------------------------
    @property
    def params(self) -> SlidingModeParams:
        """The law's gains; assigning new ones repacks them (estimators and
        ``theta_hat`` kept)."""
        return self._params

    @params.setter
    def params(self, params: SlidingModeParams) -> None:
        if not isinstance(params, SlidingModeParams):
            raise ValueError("params must be a SlidingModeParams")
        ad, est, p = params.adaptation, self.estimator_params, self._p
        p[_k.P_HYD:_k.P_HYD + 8] = self.hydraulics.vector()
        p[_k.P_GAINS:_k.P_GAINS + 9] = gain_vector(params)
        p[_k.P_AD_ENABLED] = float(ad.enabled)
        p[_k.P_AD_START] = ad.start_time_s
        p[_k.P_AD_HAS_BEFORE] = float(ad.theta_before_start is not None)
        p[_k.P_RATE_GAIN:_k.P_RATE_GAIN + 4] = ad.rate_gain
        p[_k.P_THETA_MIN:_k.P_THETA_MIN + 4] = ad.theta_min
        p[_k.P_THETA_MAX:_k.P_THETA_MAX + 4] = ad.theta_max
        p[_k.P_THETA_HAT0:_k.P_THETA_HAT0 + 4] = ad.theta_hat0
        p[_k.P_THETA_BEFORE:_k.P_THETA_BEFORE + 4] = (ad.theta_hat0 if ad.theta_before_start is None
                                                       else ad.theta_before_start)
        p[_k.P_VEL_USES_ACC] = float(est.velocity_uses_acceleration)
        p[_k.P_SEPARATE_BIAS] = float(self.bias_tracker is not None and self.bias_tracker is not self.velocity)
        p[_k.P_IS_NCFO] = float(self._is_ncfo)
        p[_k.P_COMMAND_DELAY] = self.command_delay_s
        self._params = params

    def set_params(self, params: SlidingModeParams) -> None:
        """New gains between steps (the supervisor's gain update); see :attr:`params`."""
        self.params = params

    @property
    def theta_hat(self) -> np.ndarray:
        """Current estimates, shape (6, 4) (a copy); assignable (broadcast to (6, 4))."""
        return self._theta.copy()

    @theta_hat.setter
    def theta_hat(self, value) -> None:
        self._theta[...] = np.broadcast_to(np.asarray(value, dtype=float), (6, 4))

    @property
    def last_u(self) -> np.ndarray:
        """The last applied input (V), shape (6,) (a copy)."""
        return self._state[_k.S_LAST_U].copy()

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
        self._p[_k.P_COMMAND_DELAY] = d

    # --- hooks (NCFO) ---------------------------------------------------------
    def _observer_state(self) -> np.ndarray:
        """The observer state the step kernel uses (NCFO's observer, else unused)."""
        return _NO_OBSERVER

    def _reset_extra(self, x_L0) -> None:
        pass

    def _warm_up(self) -> None:
        """Compile (or load from the cache) the kernels for the argument types of the
        control loop, on scratch copies of the state: never inside the loop."""
        saved = (self._state.copy(), self._theta.copy())
        x = np.full(6, 0.25)
        sens = LegSensors(x, np.full(6, 1e6), np.full(6, 0.9e6), np.full(6, 1e3), 2e6)
        self.reset(x)
        self.step(0.0, 0.002, sens, LegReference.hold(x))
        self.initialize_from(np.zeros(6), sens, LegReference.hold(x))
        self.take_over(np.zeros(6))
        self._state[...], self._theta[...] = saved
        self._reset_extra(None)

    # --- interface -------------------------------------------------------
    def reset(self, x_L0) -> None:
        """Legs at rest at ``x_L0`` (m, (6,)); ``theta_hat`` back to its initial value."""
        x0 = _v.legs(x_L0)
        _k.sliding_mode_reset(self._p, self._state, self._theta, x0, NO_VALUE, False, NO_VALUE, False)
        self._reset_extra(x0)

    def initialize_from(self, u_prev, sensors: LegSensors, ref: LegReference) -> None:
        """Re-initialise the estimators at the current sample (not bumpless, see
        :func:`~hexapod_control.interface.bumpless_switch`); ``theta_hat`` is kept."""
        if not sensors.is_finite():
            raise ValueError("sensors must be finite for a hand-over")
        v = sensors.stroke_velocity_m_s
        _k.sliding_mode_reset(self._p, self._state, self._theta, sensors.stroke_m, NO_VALUE if v is None else v,
                              v is not None, _v.legs(u_prev), True)
        self._reset_extra(sensors.stroke_m)

    def shadow(self, t_s: float, dt_s: float, sensors: LegSensors, ref: LegReference) -> None:
        """Warm standby while another controller drives the valves: the step on a checked
        sample, for its estimators (and NCFO's observer) only; ``theta_hat`` and the
        adaptation's switch-on are left as they were and the output is dropped."""
        theta, switched_on = self._theta.copy(), self._state[_k.S_MISC, 0]
        self._step(t_s, dt_s, sensors, ref, False)
        self._theta[...] = theta
        self._state[_k.S_MISC, 0] = switched_on

    def take_over(self, u_prev) -> None:
        """Hand-over after :meth:`shadow` ran on every sample so far: the estimators are
        warm, only the last applied input ``u_prev`` (V, (6,)) is taken."""
        _k.take_last_u(self._p, self._state, _v.legs(u_prev))

    def step(self, t_s: float, dt_s: float, sensors: LegSensors, ref: LegReference) -> ControlOutput:
        """One control period; see :class:`~hexapod_control.interface.LegController`.

        The checks of :func:`~hexapod_control.interface.check_inputs` (the arrays' inside
        the kernel, before anything is updated)."""
        why = check_time(t_s, dt_s)
        if why:
            return safe_output(self.mode, why, self._theta)
        return self._step(t_s, dt_s, sensors, ref, True)

    def step_checked(self, t_s: float, dt_s: float, sensors: LegSensors, ref: LegReference) -> ControlOutput:
        """:meth:`step` for inputs that :func:`~hexapod_control.interface.check_inputs`
        has already accepted (the supervisor checks every sample once)."""
        return self._step(t_s, dt_s, sensors, ref, False)

    def step_block(self, t_s: float, dt_s: float, sens: np.ndarray, ref: np.ndarray, out: np.ndarray,
                   theta_out: np.ndarray) -> int:
        """:meth:`step` on the kernel's blocks, for a loop that owns its buffers (the offline
        simulator): no LegSensors, LegReference or ControlOutput built.

        Parameters
        ----------
        t_s, dt_s : float
            As in :meth:`step` (same checks).
        sens : ndarray, (IN_ROWS, 6) float64, read-only
            A LegSensors block (:meth:`LegSensors.from_block`'s layout).
        ref : ndarray, (4, 6) float64, read-only
            A LegReference block (stroke, velocity, acceleration, jerk).
        out : ndarray, (4, 6) float64
            Filled with the ControlOutput's ``u``, ``e``, ``s``, ``load_force_used_n``.
        theta_out : ndarray, (6, 4) float64
            Filled with its ``theta_hat``.

        Returns
        -------
        int
            The kernel's bits (``kernels.ACTIVE``, ``SATURATED``, ``REJECTED*``); a rejected
            sample (state untouched) fills ``out`` and ``theta_out`` as :func:`safe_output`.
        """
        if check_time(t_s, dt_s):
            bits = _k.REJECTED
        else:
            bits = _k.sliding_mode_step(self._p, self._state, self._theta, self._obs, sens, ref, float(t_s),
                                        float(dt_s), True, out, theta_out, self._sat_buf, self._bound_buf)
        if bits & _k.REJECTED:
            out[...] = 0.0
            theta_out[...] = self._theta
        return bits

    def _step(self, t_s, dt_s, sensors, ref, check):
        out = np.empty((4, 6))
        theta = np.empty((6, 4))
        saturated = np.empty(6, dtype=bool)
        at_bound = np.empty((6, 4), dtype=bool)
        bits = _k.sliding_mode_step(self._p, self._state, self._theta, self._obs, sensors._kernel,
                                    ref._kernel, float(t_s), float(dt_s), check, out, theta, saturated, at_bound)
        if bits & _k.REJECTED:
            return safe_output(self.mode, SENSORS_REJECTED if bits & _k.REJECTED_SENSORS else REFERENCE_REJECTED,
                               self._theta)
        return ControlOutput.from_kernel(out, theta, saturated, at_bound, bits & _k.ACTIVE != 0, self.mode,
                                         "u saturated" if bits & _k.SATURATED else "")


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


class NCFOController(_SlidingModeController):
    """Nonlinear control with the force observer (3): ``F_d`` not measured.

    Parameters
    ----------
    params : SlidingModeParams
    hydraulics : HydraulicConstants
    estimators : EstimatorParams
    observer : hexapod_control.force_observer.ForceObserver

    ``F_d_hat`` is the observer's :meth:`~ForceObserver.from_pressures` (forward
    kinematics of the measured legs, estimated leg velocity, pressures; ``tau_r``
    omitted on purpose), its rate a filtered derivative; ``x_L''`` is the observer's
    consistent leg acceleration ``(A1 P1 - A2 P2 - F_d_hat)/m``, low-passed, and the
    velocity estimate is aided by that acceleration of the previous step.  The forward
    kinematics runs inside the step kernel; when it fails the last good pose is used
    (``observer.fk_ok`` False, ``observer.fk_status`` the reason).  At a singular
    Jacobian the last estimate is kept.  The load cells
    (``sensors.load_force_n``) are ignored, and so is ``sensors.load_force_rate_n_s``.
    """

    mode = "ncfo"
    _is_ncfo = True

    def __init__(self, params, hydraulics, estimators, observer) -> None:
        self.observer = observer
        super().__init__(params, hydraulics, estimators)

    @property
    def last_force_n(self) -> np.ndarray:
        """The last observed leg force (N), shape (6,) (a copy)."""
        return self._state[_k.S_LAST_F].copy()

    def _observer_state(self) -> np.ndarray:
        return self.observer.kernel_state

    def _reset_extra(self, x_L0) -> None:
        self.observer.reset(x_L0)
