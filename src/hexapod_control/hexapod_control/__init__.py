"""NCFS, NCFO and PID leg controllers of Pi & Wang (2011) on numba kernels (no rclpy).

Every array is per leg, shape (6,), SI units (m, m/s, Pa, N, V).  All controllers
implement :class:`~hexapod_control.interface.LegController`
(``reset(x_L0)``, ``step(t_s, dt_s, sensors, ref) -> ControlOutput``,
``initialize_from(u_prev, sensors, ref)``); parameters come from
``config/controllers.yaml`` via :func:`~hexapod_control.params.load_controller_config`.

Modules: :mod:`.hydraulics` (controller model, regressors 14-18),
:mod:`.sliding_mode` (law 23-31, adaptation 34-38, NCFS/NCFO),
:mod:`.force_observer` (eq. 3), :mod:`.pid`, :mod:`.estimators`, :mod:`.params`,
:mod:`.interface`; all their arithmetic is in :mod:`.kernels`.
"""
from .estimators import (AccelerationEstimator, BiasedAccelerationTracker, FilteredDerivative, LowPassFilter,
                         VelocityEstimator)
from .force_observer import ForceObserver
from .hydraulics import HydraulicConstants, Regressors, chamber_volumes, raw_leg_acceleration, regressors
from .interface import (ControlOutput, LegController, LegReference, LegSensors, bumpless_switch,
                        check_inputs, safe_output)
from .params import (AdaptationParams, ControllerConfig, EstimatorParams, PIDParams, SlidingModeParams,
                     load_controller_config)
from .pid import PIDController
from .sliding_mode import (LawResult, NCFOController, NCFSController, adaptation_regressor, adaptation_step,
                           lyapunov_v1, project, sat, sliding_mode_law)

__all__ = [
    "AccelerationEstimator", "BiasedAccelerationTracker", "FilteredDerivative", "LowPassFilter", "VelocityEstimator", "ForceObserver",
    "HydraulicConstants", "Regressors", "chamber_volumes", "raw_leg_acceleration", "regressors",
    "ControlOutput", "LegController", "LegReference", "LegSensors", "bumpless_switch", "check_inputs",
    "safe_output", "AdaptationParams", "ControllerConfig", "EstimatorParams", "PIDParams",
    "SlidingModeParams", "load_controller_config", "PIDController", "LawResult", "NCFOController",
    "NCFSController", "adaptation_regressor", "adaptation_step", "lyapunov_v1", "project", "sat",
    "sliding_mode_law",
]
