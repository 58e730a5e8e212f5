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
One step is one call of :func:`hexapod_control.kernels.pid_step` (the derivative filter
is the kernels' filtered derivative, as in :mod:`.estimators`).
"""
from __future__ import annotations

import numpy as np

from . import _validation as _v
from . import kernels as _k
from .estimators import FilteredDerivative
from .interface import (REFERENCE_REJECTED, SENSORS_REJECTED, ControlOutput, LegReference, LegSensors,
                        check_time, safe_output)
from .params import PIDParams


#: ``theta_hat`` and ``theta_at_bound`` of every PID output (read-only, shared).
_NO_THETA = np.zeros((6, 4))
_NO_THETA.setflags(write=False)
_NO_BOUND = np.zeros((6, 4), dtype=bool)
_NO_BOUND.setflags(write=False)


class PIDController:
    """Six independent leg PIDs (same gains), implementing ``LegController``.

    Parameters
    ----------
    params : PIDParams

    Attributes
    ----------
    integral : ndarray, shape (6,)
        Integrator state ``I`` (V) (a copy).
    derivative : FilteredDerivative
        The derivative filter (a view into the controller's state).
    """

    mode = "pid"

    def __init__(self, params: PIDParams) -> None:
        if not isinstance(params, PIDParams):
            raise ValueError("params must be a PIDParams")
        self.params = params
        self._state = np.zeros((_k.PID_ROWS, 6))
        self._sat_buf = np.empty(6, dtype=bool)   # step_block's saturation flags (not returned)
        self.derivative = FilteredDerivative.from_time_constant(
            params.derivative_tau_s, "derivative_tau_s", block=self._state[_k.R_DER:_k.R_DER + 3])
        p = np.zeros(_k.PID_SIZE)
        p[[_k.Q_KP, _k.Q_KI, _k.Q_KD, _k.Q_KB, _k.Q_UMAX, _k.Q_FF, _k.Q_KV]] = (
            params.kp_v_per_m, params.ki_v_per_m_s, params.kd_v_s_per_m, params.back_calculation_gain_1_s,
            params.u_max_v, params.velocity_ff_gain, params.nominal_velocity_gain_m_s_per_v)
        p[_k.Q_ON_MEASUREMENT] = float(params.derivative_on == "measurement")
        p[_k.Q_BACK_CALCULATION] = float(params.anti_windup == "back_calculation")
        self._p = p
        self._warm_up()

    @property
    def integral(self) -> np.ndarray:
        return self._state[_k.R_INTEGRAL].copy()

    @property
    def last_u(self) -> np.ndarray:
        """The last output (V), shape (6,) (a copy)."""
        return self._state[_k.R_LAST_U].copy()

    def _warm_up(self) -> None:
        """Compile (or load) the kernels for the loop's argument types, on a scratch state."""
        saved = self._state.copy()
        x = np.full(6, 0.25)
        sens, ref = LegSensors(x, x, x, x, 2e6), LegReference.hold(x)
        self.reset(x)
        self.step(0.0, 0.002, sens, ref)
        self.initialize_from(np.zeros(6), sens, ref)
        self._state[...] = saved

    def reset(self, x_L0) -> None:
        """Zero the integrator; derivative filter at rest at ``x_L0`` (m, (6,))."""
        _k.pid_reset(self._p, self._state, _v.legs(x_L0))

    def initialize_from(self, u_prev, sensors: LegSensors, ref: LegReference) -> None:
        """Bumpless hand-over: the next :meth:`step` with this ``sensors``/``ref`` returns
        ``u_prev`` (clipped to ``u_max``) exactly, and later steps continue smoothly.

        Sets the derivative filter at rest at the current sample (``D = 0``) and
        ``I = u_prev - kp e - u_ff``.
        """
        if not (sensors.is_finite() and ref.is_finite()):
            raise ValueError("sensors and ref must be finite for a hand-over")
        _k.pid_initialize(self._p, self._state, _v.legs(u_prev), sensors.stroke_m, ref.stroke_m, ref.velocity_m_s)

    def step(self, t_s: float, dt_s: float, sensors: LegSensors, ref: LegReference) -> ControlOutput:
        """One control period; see :class:`~hexapod_control.interface.LegController`.

        The checks of :func:`~hexapod_control.interface.check_inputs` (the arrays' inside
        the kernel, before anything is updated)."""
        why = check_time(t_s, dt_s)
        if why:
            return safe_output(self.mode, why)
        return self._step(dt_s, sensors, ref, True)

    def step_checked(self, t_s: float, dt_s: float, sensors: LegSensors, ref: LegReference) -> ControlOutput:
        """:meth:`step` for inputs that :func:`~hexapod_control.interface.check_inputs`
        has already accepted (the supervisor checks every sample once)."""
        return self._step(dt_s, sensors, ref, False)

    def step_block(self, t_s: float, dt_s: float, sens: np.ndarray, ref: np.ndarray, out: np.ndarray,
                   theta_out: np.ndarray) -> int:
        """:meth:`step` on the kernel's blocks (see
        :meth:`~hexapod_control.sliding_mode.NCFSController.step_block`): fills ``out`` (4, 6)
        with ``u``, ``e``, ``s`` (0), ``load_force_used_n``; ``theta_out`` (6, 4) is left as
        it is (the PID's ``theta_hat`` is zeros); returns the kernel's bits (a rejected
        sample: ``out`` zeroed as :func:`safe_output`)."""
        if check_time(t_s, dt_s):
            bits = _k.REJECTED
        else:
            bits = _k.pid_step(self._p, self._state, sens, ref, float(dt_s), True, out, self._sat_buf)
        if bits & _k.REJECTED:
            out[...] = 0.0
        return bits

    def _step(self, dt_s, sensors, ref, check):
        out = np.empty((4, 6))
        saturated = np.empty(6, dtype=bool)
        bits = _k.pid_step(self._p, self._state, sensors._kernel, ref._kernel, float(dt_s), check, out, saturated)
        if bits & _k.REJECTED:
            return safe_output(self.mode, SENSORS_REJECTED if bits & _k.REJECTED_SENSORS else REFERENCE_REJECTED)
        return ControlOutput.from_kernel(out, _NO_THETA, saturated, _NO_BOUND, False, self.mode,
                                         "u saturated" if bits & _k.SATURATED else "", owned_theta=False)
