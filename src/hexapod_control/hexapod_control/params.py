"""Frozen, validated parameter structs of the controllers and the YAML loader.

All values come from ``config/controllers.yaml`` (sections ``hydraulics``,
``estimators``, ``ncfs``, ``ncfo``, ``pid``).  Each dataclass validates itself in
``__post_init__`` and raises :class:`ValueError` whose message begins with the name of
the offending parameter.  Unknown YAML keys are refused the same way.

Reading of the paper's "adaptation rates" ``[1e7, 1, 1000, 1000]``
-----------------------------------------------------------------
In (32) ``V1 = s^2/2 + sum Gamma_i theta_tilde_i^2/2`` and the laws (34)-(37) are
``theta_hat_i' = Proj(Gamma_i^-1 Y_i)``.  ``adaptation_gain`` holds the four numbers;
``adaptation_gain_is_inverse = True`` (default) reads them as ``Gamma^-1``, i.e. the
factor that multiplies the regressor, ``theta_hat' = gain * Y``; ``False`` reads them
as ``Gamma`` of (32), ``theta_hat' = Y / gain``.  The default is chosen because only it
lets theta1 move as in Figs. 10-11 (theta1 and theta4 reach their bounds).  With the
model's numbers at mid-stroke (V10 = V20 = 2e-4 m^3): ``phi1 ~ 0.02 m``,
``phi4 ~ 6e3 sqrt(Pa)/m``, ``x2 ~ 0.05 m/s``, ``u ~ 1 V``, and per unit ``|s|`` (m/s^2)
the regressors are ``phi1 x2 s ~ 1e-3`` and ``phi4 u s ~ 6e3``.  Gamma reading: theta1
moves by ``1e-7 * 1e-3 = 1e-10`` per second per unit s, i.e. never (the bound is 1e7
away); theta4 by ~6 per second.  Inverse reading: theta1 by ~1e4 per second per unit s
(a bound is reachable only with large or persistently velocity-correlated s, which is
what Fig. 10 suggests), theta4 by ~6e6 per second (it hits a bound at once whenever s
is not tiny, Fig. 11).  theta4 reaches a bound under either reading, theta1 only under
the inverse one, hence the default.  The scale of the numbers (1e7 for theta1 ~ 3e7,
1e3 for the small theta3, theta4) is also that of gains normalised to the parameters'
magnitudes, which fits ``Gamma^-1``.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import _validation as _v
from .hydraulics import HydraulicConstants

#: The paper's Section 4 adaptation test (true theta = [3.45e7, 0, 0.05, 2.45]).
PAPER_THETA_HAT0 = (3.0e7, 0.0, 0.05, 3.0)
PAPER_THETA_MIN = (2.0e7, 0.0, 0.03, 1.5)
PAPER_THETA_MAX = (5.0e7, 0.2, 0.07, 3.5)
PAPER_ADAPTATION_GAIN = (1.0e7, 1.0, 1000.0, 1000.0)


def _mask(name: str, value: Any, n: int) -> np.ndarray:
    """A read-only bool array of shape ``(n,)`` from bools or 0/1 numbers (a ROS double
    array carries a mask as 0.0/1.0)."""
    try:
        items = list(np.asarray(value, dtype=object).reshape(-1)) if not isinstance(value, str) else None
    except (TypeError, ValueError):
        items = None
    ok = (items is not None and len(items) == n
          and all(isinstance(v, (bool, np.bool_)) or (isinstance(v, (int, float, np.integer, np.floating))
                                                       and float(v) in (0.0, 1.0)) for v in items))
    if not ok:
        raise ValueError(f"{name} must be {n} booleans (or 0/1), got {value!r}")
    a = np.array([bool(v) for v in items])
    a.setflags(write=False)
    return a


def _from_mapping(cls, params: Mapping[str, Any] | None, nested: Mapping[str, Any] | None = None):
    kwargs: dict[str, Any] = {}
    names = {f.name for f in fields(cls) if f.init}
    for key, value in dict(params or {}).items():
        if key not in names:
            raise ValueError(f"{key}: unknown {cls.__name__} parameter")
        if nested and key in nested and isinstance(value, Mapping):
            try:
                value = nested[key].from_params(value)
            except ValueError as exc:
                raise ValueError(f"{key}.{exc}") from None
        kwargs[key] = value
    return cls(**kwargs)


@dataclass(frozen=True)
class AdaptationParams:
    """Discontinuous-projection adaptation (34)-(38).

    Parameters
    ----------
    enabled : bool
        False freezes ``theta_hat`` at ``theta_hat0``.
    start_time_s : float
        Adaptation runs only for ``t_s >= start_time_s`` (paper: 40 s), >= 0.
    theta_hat0, theta_min, theta_max : sequence of 4 floats
        Initial estimate and bounds of ``theta = [beta_e/m (Pa/kg), beta_e C_t/m
        (m^3/(kg s)), 1/m (1/kg), beta_e k_q k_a/m (m^3 sqrt(Pa)/(kg s V))]``; same for all
        six legs.  Need ``theta_min <= theta_hat0 <= theta_max`` and ``theta_min[3] > 0``
        (so that ``g_hat > 0``, assumption 21).
    adaptation_gain : sequence of 4 floats
        The paper's "adaptation rates", each > 0.
    adaptation_gain_is_inverse : bool
        True: ``adaptation_gain`` is ``Gamma^-1`` (rate = gain * regressor); False: it
        is ``Gamma`` of (32) (rate = regressor / gain).  See the module docstring.
    theta_before_start : sequence of 4 floats, or None / [] (not given)
        None (default): ``theta_hat = theta_hat0`` from the start, frozen until
        ``start_time_s``.  Given: the law uses these (nominal, e.g. identified
        off-line) values for ``t < start_time_s``; at the first step with
        ``t >= start_time_s`` (and ``enabled``) the estimate is set to ``theta_hat0``
        and the adaptation starts from there: the paper's adaptation test "switched on"
        at 40 s with wrong initial estimates.  Must lie within the bounds.
    adapted : sequence of 4 bools (or 0/1)
        Which of ``theta1..theta4`` adapt (default all, the paper's law); a False entry
        keeps its estimate fixed (its rate is 0 in the one adaptation kernel): a known
        parameter (theta2 where C_t is known), or theta4 as the scale the law does not
        see (the law depends on ``theta_hat_i / theta_hat4``; docs/FINDINGS.md).
    """

    enabled: bool = True
    start_time_s: float = 40.0
    theta_hat0: Any = PAPER_THETA_HAT0
    theta_min: Any = PAPER_THETA_MIN
    theta_max: Any = PAPER_THETA_MAX
    adaptation_gain: Any = PAPER_ADAPTATION_GAIN
    adaptation_gain_is_inverse: bool = True
    theta_before_start: Any = None
    adapted: Any = (True, True, True, True)

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "adapted", _mask("adapted", self.adapted, 4))
        tb0 = self.theta_before_start
        if tb0 is not None and not isinstance(tb0, str) and np.size(tb0) == 0:
            s(self, "theta_before_start", None)      # [] (e.g. an empty ROS array) = not given
        if self.theta_before_start is not None:
            s(self, "theta_before_start", _v.vector("theta_before_start", self.theta_before_start, 4))
        s(self, "enabled", _v.boolean("enabled", self.enabled))
        s(self, "adaptation_gain_is_inverse",
          _v.boolean("adaptation_gain_is_inverse", self.adaptation_gain_is_inverse))
        s(self, "start_time_s", _v.nonnegative("start_time_s", self.start_time_s))
        for name in ("theta_hat0", "theta_min", "theta_max", "adaptation_gain"):
            s(self, name, _v.vector(name, getattr(self, name), 4))
        if np.any(self.adaptation_gain <= 0.0):
            raise ValueError(f"adaptation_gain must be > 0, got {self.adaptation_gain.tolist()}")
        if np.any(self.theta_min > self.theta_max):
            raise ValueError("theta_min must not exceed theta_max, got "
                             f"{self.theta_min.tolist()} > {self.theta_max.tolist()}")
        if not self.theta_min[3] > 0.0:
            raise ValueError(f"theta_min[3] must be > 0 (g_hat > 0), got {self.theta_min[3]}")
        if np.any(self.theta_min < 0.0):
            raise ValueError(f"theta_min must be >= 0 (physical parameters), got {self.theta_min.tolist()}")
        if np.any(self.theta_hat0 < self.theta_min) or np.any(self.theta_hat0 > self.theta_max):
            raise ValueError(f"theta_hat0 must lie within [theta_min, theta_max], got {self.theta_hat0.tolist()}")
        tb = self.theta_before_start
        if tb is not None and (np.any(tb < self.theta_min) or np.any(tb > self.theta_max) or not tb[3] > 0.0):
            raise ValueError(f"theta_before_start must lie within [theta_min, theta_max], got {tb.tolist()}")

    @property
    def rate_gain(self) -> np.ndarray:
        """``Gamma^-1``, shape (4,): the factor multiplying the regressor (0 where not
        :attr:`adapted`)."""
        gain = self.adaptation_gain if self.adaptation_gain_is_inverse else 1.0 / self.adaptation_gain
        return np.where(self.adapted, gain, 0.0)

    @property
    def gamma(self) -> np.ndarray:
        """``Gamma`` of the Lyapunov function (32), shape (4,); ``inf`` where not
        :attr:`adapted` (a fixed estimate is no state of (32))."""
        gain = self.adaptation_gain if self.adaptation_gain_is_inverse else 1.0 / self.adaptation_gain
        return np.where(self.adapted, 1.0 / gain, np.inf)

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None) -> "AdaptationParams":
        return _from_mapping(cls, params)


@dataclass(frozen=True)
class SlidingModeParams:
    """Gains of the sliding-mode law (23)-(31), shared by NCFS and NCFO.

    Parameters
    ----------
    lambda_1_s : float
        ``lambda`` of (24) (1/s), > 0.  Paper: 20.
    boundary_layer_m_s2 : float
        ``phi`` of (30) (m/s^2), > 0.  Paper: 0.1.
    switching_gain_m_s3 : float
        ``k`` of (30) (m/s^3), >= 0.  Paper: 1.2 (simulation), 3 (experiment).
    u_max_v : float
        Valve input limit (V), > 0: ``u`` is saturated to ``[-u_max, u_max]``, the
        plant's valve input range (10 V).
    dp_floor_pa : float
        Floor on the orifice pressure drops in ``phi4`` (Pa), > 0.
    velocity_lead_s : float
        Prediction horizon ``T_lead`` (s), >= 0, default 0 (the paper's law as written):
        the cancelled term ``theta_hat1 phi1 x2`` of ``f_hat`` is evaluated at
        ``x2 + T_lead a`` instead of ``x2``.  The input is held over ``[t_k, t_k + dt)``
        (ZOH) and reaches the flow only after the valve's lag, while ``x2`` keeps
        changing; with ``theta1 phi1 ~ 7e5 1/s^2`` the sample-point value leaves a
        jerk mismatch ``theta1 phi1 x_L'' T`` (~35 m/s^3 on the paper's trajectory for
        ``T = dt/2``), far above the paper's ``k = 1.2``.  ``T_lead = dt/2`` evaluates
        it at the mid-point of the hold interval; add the valve's delay
        (``2 zeta / w_v``) where the valve is not ideal.
    velocity_lead_source : {"reference", "measured"}
        The acceleration ``a`` of the prediction: ``"reference"`` (default) ``x_Ld''``
        (exact, noise-free; equal to ``x_L''`` while tracking), ``"measured"`` the
        estimated ``x_L''`` (biased by unmodelled friction and noisy on a rig: a
        1 m/s^2 error becomes ``7e5 T_lead`` m/s^3).
    measured_velocity_weight : float
        ``kappa`` in ``[0, 1]``, default 1 (the law as printed): the cancelled term uses
        ``kappa x2 + (1 - kappa) x_Ld'`` (plus the lead) for ``x2``.  Below 1, part of the
        cancellation is desired compensation (the model compensation evaluated on the
        reference, as in Yao's DCARC): the estimated velocity's noise enters
        ``kappa``-fold, and the uncancelled ``(1 - kappa) theta1 phi1 e'`` stays in the
        error dynamics as the cylinder's own hydraulic stiffness, which rejects
        jerk-level mismatch (friction, valve lag).  Too small a ``kappa`` leaves the
        hydraulic resonance ``sqrt((1 - kappa) theta1 phi1)`` underdamped against the
        valve lag and the sampling (``config/controllers_rig.yaml``: unstable below ~0.8
        on the realistic plant).
    cavitation_clamp_pa : float
        >= 0, default 0 (off, the law as printed).  > 0: a chamber measured at or below
        this pressure (Pa) is taken as held by the anti-cavitation valve and its terms are
        dropped from the regressors (see ``hydraulics.regressors``).
    adaptation : AdaptationParams
    """

    lambda_1_s: float = 20.0
    boundary_layer_m_s2: float = 0.1
    switching_gain_m_s3: float = 1.2
    u_max_v: float = 10.0
    dp_floor_pa: float = 1.0e4
    velocity_lead_s: float = 0.0
    velocity_lead_source: str = "reference"
    measured_velocity_weight: float = 1.0
    cavitation_clamp_pa: float = 0.0
    adaptation: AdaptationParams = field(default_factory=AdaptationParams)

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "velocity_lead_s", _v.nonnegative("velocity_lead_s", self.velocity_lead_s))
        _v.choice("velocity_lead_source", self.velocity_lead_source, ("reference", "measured"))
        s(self, "measured_velocity_weight",
          _v.in_range("measured_velocity_weight", self.measured_velocity_weight, 0.0, 1.0))
        s(self, "cavitation_clamp_pa", _v.nonnegative("cavitation_clamp_pa", self.cavitation_clamp_pa))
        s(self, "lambda_1_s", _v.positive("lambda_1_s", self.lambda_1_s))
        s(self, "boundary_layer_m_s2", _v.positive("boundary_layer_m_s2", self.boundary_layer_m_s2))
        s(self, "switching_gain_m_s3", _v.nonnegative("switching_gain_m_s3", self.switching_gain_m_s3))
        s(self, "u_max_v", _v.positive("u_max_v", self.u_max_v))
        s(self, "dp_floor_pa", _v.positive("dp_floor_pa", self.dp_floor_pa))
        if not isinstance(self.adaptation, AdaptationParams):
            raise ValueError("adaptation must be an AdaptationParams")

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None) -> "SlidingModeParams":
        return _from_mapping(cls, params, {"adaptation": AdaptationParams})


@dataclass(frozen=True)
class EstimatorParams:
    """Bandwidths of the estimators (see :mod:`hexapod_control.estimators`).

    Parameters
    ----------
    sample_time_s : float
        Nominal control period (s), > 0 (500 Hz: 0.002).  Every bandwidth must lie
        below its Nyquist frequency ``0.5 / sample_time_s``.
    velocity_bandwidth_hz : float
        Tracking-differentiator natural frequency (Hz).
    velocity_damping : float
        Its damping ratio (> 0).
    acceleration_bandwidth_hz : float
        Low-pass corner of ``(A1 P1 - A2 P2 - F_d)/m`` (Hz).
    force_rate_bandwidth_hz : float
        Corner of the filtered derivative of the load force (Hz), used for ``F_d'``
        (NCFS: of the load cells, NCFO: of the observed force).
    velocity_uses_acceleration : bool
        False (default, the paper: "velocity estimated from position"): pure tracking
        differentiator.  True: the raw force-balance acceleration drives its prediction
        (complementary filter, no lag at high frequency).  The law cancels
        ``theta1 phi1 x2`` with ``theta1 phi1 ~ 7e5 1/s^2``, so a velocity error of only
        ``k / (theta1 phi1) ~ 2 um/s`` already equals the switching gain ``k = 1.2``.
        Trade-off: a bias ``b`` in the acceleration (unmodelled friction, piston weight)
        leaves a velocity bias ``~2 zeta b / w`` (0.5 m/s^2 -> 2.7 mm/s at 60 Hz).
    acceleration_bias_estimation : bool
        With ``velocity_uses_acceleration``: True uses the three-state
        :class:`~hexapod_control.estimators.BiasedAccelerationTracker` (triple pole at
        ``velocity_bandwidth_hz``), which also estimates the bias of the force-balance
        acceleration (the seal friction the model omits) from the position, so that the
        velocity is unbiased; the law's ``x_L''`` is then ``(A1 P1 - A2 P2 - F_d)/m - bias``
        low-passed.  Without ``velocity_uses_acceleration`` the velocity stays the
        position-only tracker and a separate bias tracker (triple pole at
        ``acceleration_bias_bandwidth_hz``) only corrects ``x_L''``.  False (default):
        no bias estimate.
    acceleration_bias_bandwidth_hz : float
        Bandwidth of that separate bias tracker (Hz), > 0, below Nyquist.
    """

    sample_time_s: float = 0.002
    acceleration_bias_estimation: bool = False
    acceleration_bias_bandwidth_hz: float = 20.0
    velocity_bandwidth_hz: float = 60.0
    velocity_damping: float = 1.0
    acceleration_bandwidth_hz: float = 100.0
    force_rate_bandwidth_hz: float = 30.0
    velocity_uses_acceleration: bool = False

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "sample_time_s", _v.positive("sample_time_s", self.sample_time_s))
        s(self, "velocity_uses_acceleration",
          _v.boolean("velocity_uses_acceleration", self.velocity_uses_acceleration))
        s(self, "acceleration_bias_estimation",
          _v.boolean("acceleration_bias_estimation", self.acceleration_bias_estimation))
        s(self, "velocity_damping", _v.positive("velocity_damping", self.velocity_damping))
        for name in ("velocity_bandwidth_hz", "acceleration_bandwidth_hz", "force_rate_bandwidth_hz",
                     "acceleration_bias_bandwidth_hz"):
            s(self, name, _v.positive(name, getattr(self, name)))
            _v.below_nyquist(name, getattr(self, name), self.sample_time_s)

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None) -> "EstimatorParams":
        return _from_mapping(cls, params)


@dataclass(frozen=True)
class PIDParams:
    """Per-leg PID on ``e = x_Ld - x_L`` (same gains on all six legs).

    ``u = kp e + I + D + velocity_ff_gain * x_Ld' / nominal_velocity_gain``, saturated
    at ``u_max_v``.

    Parameters
    ----------
    kp_v_per_m : float
        Proportional gain (V/m), >= 0.
    ki_v_per_m_s : float
        Integral gain (V/(m s)), >= 0.
    kd_v_s_per_m : float
        Derivative gain (V s/m), >= 0.
    derivative_tau_s : float
        Time constant of the first-order filter on the derivative (s), >= 0
        (0 = raw backward difference).
    derivative_on : {"measurement", "error"}
        Differentiate ``-x_L`` (no derivative kick on reference steps) or ``e``.
    anti_windup : {"conditional", "back_calculation"}
        Conditional integration (the integrator is frozen while the output is
        saturated and the error would drive it further into saturation) or
        back-calculation ``I' = ki e + (u_sat - u_unsat) * back_calculation_gain``.
    back_calculation_gain_1_s : float
        Tracking gain ``1/T_t`` (1/s), >= 0, used by back-calculation only.
    u_max_v : float
        Output limit (V), > 0.
    velocity_ff_gain : float
        Dimensionless velocity feed-forward weight, >= 0, default 0.  A well-tuned
        industrial PID for a hydraulic axis (a near-integrating, velocity-source plant)
        uses velocity feed-forward: ``u_ff = k_ff x_Ld' / K_v`` is the valve input that
        would make the unloaded cylinder move at the reference speed; the tuner may set it.
    nominal_velocity_gain_m_s_per_v : float
        ``K_v`` (m/s per V), > 0: no-load piston speed per volt, e.g.
        ``k_q k_a sqrt(P_s/2) / A1 = 7.1e-8 * 1000 / 4.03e-3 = 0.0176``.
    """

    kp_v_per_m: float = 400.0
    ki_v_per_m_s: float = 2000.0
    kd_v_s_per_m: float = 0.0
    derivative_tau_s: float = 0.005
    derivative_on: str = "measurement"
    anti_windup: str = "conditional"
    back_calculation_gain_1_s: float = 50.0
    u_max_v: float = 10.0
    velocity_ff_gain: float = 0.0
    nominal_velocity_gain_m_s_per_v: float = 0.0176

    def __post_init__(self) -> None:
        s = object.__setattr__
        for name in ("kp_v_per_m", "ki_v_per_m_s", "kd_v_s_per_m", "derivative_tau_s",
                     "back_calculation_gain_1_s", "velocity_ff_gain"):
            s(self, name, _v.nonnegative(name, getattr(self, name)))
        for name in ("u_max_v", "nominal_velocity_gain_m_s_per_v"):
            s(self, name, _v.positive(name, getattr(self, name)))
        _v.choice("derivative_on", self.derivative_on, ("measurement", "error"))
        _v.choice("anti_windup", self.anti_windup, ("conditional", "back_calculation"))

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None) -> "PIDParams":
        return _from_mapping(cls, params)


@dataclass(frozen=True)
class ControllerConfig:
    """Everything in ``config/controllers.yaml``.

    Attributes
    ----------
    hydraulics : HydraulicConstants
    estimators : EstimatorParams
    ncfs, ncfo : SlidingModeParams
    pid : PIDParams
    """

    hydraulics: HydraulicConstants = field(default_factory=HydraulicConstants)
    estimators: EstimatorParams = field(default_factory=EstimatorParams)
    ncfs: SlidingModeParams = field(default_factory=SlidingModeParams)
    ncfo: SlidingModeParams = field(default_factory=SlidingModeParams)
    pid: PIDParams = field(default_factory=PIDParams)

    def __post_init__(self) -> None:
        for name, typ in (("hydraulics", HydraulicConstants), ("estimators", EstimatorParams),
                          ("ncfs", SlidingModeParams), ("ncfo", SlidingModeParams), ("pid", PIDParams)):
            if not isinstance(getattr(self, name), typ):
                raise ValueError(f"{name} must be a {typ.__name__}")

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None) -> "ControllerConfig":
        """Build from the parsed YAML dict; error messages are prefixed by the section."""
        sections = {"hydraulics": HydraulicConstants, "estimators": EstimatorParams,
                    "ncfs": SlidingModeParams, "ncfo": SlidingModeParams, "pid": PIDParams}
        kwargs = {}
        for key, value in dict(params or {}).items():
            if key not in sections:
                raise ValueError(f"{key}: unknown controllers.yaml section")
            try:
                kwargs[key] = sections[key].from_params(value)
            except ValueError as exc:
                raise ValueError(f"{key}.{exc}") from None
        return cls(**kwargs)


def nominal_hydraulics() -> dict[str, float]:
    """The controller's default model of the cylinder: ``table1.yaml``'s nominal cylinder
    (:func:`hexapod_kinematics.config.nominal_cylinder`) in the ``hydraulics`` section's
    names."""
    from hexapod_kinematics.config import nominal_cylinder

    cyl = nominal_cylinder()
    names = {f.name for f in fields(HydraulicConstants)}
    out = {k: v for k, v in cyl.items() if k in names}
    out["return_pressure_pa"] = cyl["tank_pressure_pa"]
    return out


def with_nominal_hydraulics(sections: Mapping[str, Any]) -> dict:
    """``sections`` whose ``hydraulics`` entries override :func:`nominal_hydraulics`."""
    return {**sections, "hydraulics": {**nominal_hydraulics(), **(sections.get("hydraulics") or {})}}


def load_controller_config(path: str | Path) -> ControllerConfig:
    """Read ``config/controllers.yaml`` into a :class:`ControllerConfig`.

    Raises
    ------
    ValueError
        On any invalid or unknown entry, the message naming ``section.parameter``.
    """
    from hexapod_kinematics.config import read_yaml

    data = read_yaml(path) or {}        # ConfigError (a ValueError) names a missing or bad file
    if not isinstance(data, Mapping):
        raise ValueError(f"{path}: top level must be a mapping")
    return ControllerConfig.from_params(with_nominal_hydraulics(data))
