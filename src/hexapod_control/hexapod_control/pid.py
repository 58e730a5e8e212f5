"""Per-leg PID with filtered derivative, anti-windup, output limit and velocity FF.

With ``e = x_Ld - x_L`` (m; note the PID's own sign, reported as ``x_L - x_Ld`` in
:class:`~hexapod_control.interface.ControlOutput`):

    u_unsat = kp e + I + D + k_ff x_Ld' / K_v
    u       = clip(u_unsat, -u_max, u_max)

* ``D = kd * d/dt`` of ``-x_L`` (``derivative_on = "measurement"``, no kick on
  reference changes) or of ``e``, through ``1/(tau s + 1)`` (``derivative_tau_s``).
* The integrator is updated *after* the output (``I_{k+1} = I_k + ki e_k dt``), so the
  output of a step uses the integral of the past errors; this makes a bumpless
  hand-over exact (see :meth:`PIDController.initialize_from`).
* Anti-windup ``"conditional"``: no integration while the output is saturated and
  ``e`` has the sign that would push it further; ``"back_calculation"``:
  ``I += (ki e + (u - u_unsat) / T_t) dt`` with ``1/T_t = back_calculation_gain_1_s``.

The gains are tuned later in the closed-loop simulator; :class:`PIDParams` is the struct.
"""
from __future__ import annotations

import numpy as np

from . import _validation as _v
from .estimators import FilteredDerivative
from .interface import ControlOutput, LegReference, LegSensors, check_inputs, safe_output
from .params import PIDParams


class PIDController:
    """Six independent leg PIDs (same gains), implementing ``LegController``.

    Parameters
    ----------
    params : PIDParams

    Attributes
    ----------
    integral : ndarray, shape (6,)
        Integrator state ``I`` (V).
    """

    mode = "pid"

    def __init__(self, params: PIDParams) -> None:
        if not isinstance(params, PIDParams):
            raise ValueError("params must be a PIDParams")
        self.params = params
        self.derivative = FilteredDerivative.from_time_constant(params.derivative_tau_s, "derivative_tau_s")
        self.integral = np.zeros(6)
        self.last_u = np.zeros(6)

    def reset(self, x_L0) -> None:
        """Zero the integrator; derivative filter at rest at ``x_L0`` (m, (6,))."""
        self.integral = np.zeros(6)
        self.last_u = np.zeros(6)
        x0 = _v.legs(x_L0)
        self.derivative.reset(-x0 if self.params.derivative_on == "measurement" else np.zeros(6))
        self.derivative._initialised = self.params.derivative_on == "measurement"

    def _feedforward(self, ref: LegReference) -> np.ndarray:
        p = self.params
        return p.velocity_ff_gain * _v.bounded(ref.velocity_m_s, _v.INPUT_CLIP) / p.nominal_velocity_gain_m_s_per_v

    def _derivative_signal(self, sensors, ref):
        x = _v.bounded(sensors.stroke_m, _v.INPUT_CLIP)
        if self.params.derivative_on == "measurement":
            return -x
        return _v.bounded(ref.stroke_m, _v.INPUT_CLIP) - x

    def initialize_from(self, u_prev, sensors: LegSensors, ref: LegReference) -> None:
        """Bumpless hand-over: the next :meth:`step` with this ``sensors``/``ref`` returns
        ``u_prev`` (clipped to ``u_max``) exactly, and later steps continue smoothly.

        Sets the derivative filter at rest at the current sample (``D = 0``) and
        ``I = u_prev - kp e - u_ff``.
        """
        if not (sensors.is_finite() and ref.is_finite()):
            raise ValueError("sensors and ref must be finite for a hand-over")
        p = self.params
        u0 = np.clip(np.nan_to_num(_v.legs(u_prev)), -p.u_max_v, p.u_max_v)
        e = _v.bounded(ref.stroke_m, _v.INPUT_CLIP) - _v.bounded(sensors.stroke_m, _v.INPUT_CLIP)
        self.derivative.reset(self._derivative_signal(sensors, ref))
        self.integral = _v.bounded(u0 - p.kp_v_per_m * e - self._feedforward(ref))
        self.last_u = u0

    def step(self, t_s: float, dt_s: float, sensors: LegSensors, ref: LegReference) -> ControlOutput:
        """One control period; see :class:`~hexapod_control.interface.LegController`."""
        why = check_inputs(t_s, dt_s, sensors, ref)
        if why:
            return safe_output(self.mode, why)
        return self.step_checked(t_s, dt_s, sensors, ref)

    def step_checked(self, t_s: float, dt_s: float, sensors: LegSensors, ref: LegReference) -> ControlOutput:
        """:meth:`step` for inputs that :func:`~hexapod_control.interface.check_inputs`
        has already accepted (the supervisor checks every sample once)."""
        p, dt = self.params, float(dt_s)
        x = _v.bounded(sensors.stroke_m, _v.INPUT_CLIP)
        e = _v.bounded(ref.stroke_m, _v.INPUT_CLIP) - x
        d = self.derivative.update(self._derivative_signal(sensors, ref), dt)
        with np.errstate(all="ignore"):
            u_unsat = _v.bounded(p.kp_v_per_m * e + self.integral + p.kd_v_s_per_m * d + self._feedforward(ref))
        u = np.clip(u_unsat, -p.u_max_v, p.u_max_v)
        saturated = np.abs(u_unsat) > p.u_max_v
        if p.anti_windup == "conditional":
            pushing = ((u_unsat > p.u_max_v) & (e > 0.0)) | ((u_unsat < -p.u_max_v) & (e < 0.0))
            self.integral = _v.bounded(self.integral + np.where(pushing, 0.0, p.ki_v_per_m_s * e * dt))
        else:
            self.integral = _v.bounded(
                self.integral + (p.ki_v_per_m_s * e + p.back_calculation_gain_1_s * (u - u_unsat)) * dt)
        self.last_u = u
        return ControlOutput(u=u, e=-e, s=np.zeros(6), theta_hat=np.zeros((6, 4)),
                             load_force_used_n=_v.bounded(sensors.load_force_n, _v.INPUT_CLIP),
                             saturated=saturated, theta_at_bound=np.zeros((6, 4), bool),
                             mode=self.mode, message="u saturated" if saturated.any() else "")
