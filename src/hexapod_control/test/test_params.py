"""Parameter structs and the YAML loader refuse invalid values, naming the parameter."""
import math
import pathlib

import pytest

from hexapod_control import (AdaptationParams, ControllerConfig, EstimatorParams, HydraulicConstants, PIDParams,
                             SlidingModeParams, load_controller_config)

CONFIG = pathlib.Path(__file__).resolve().parents[3] / "config" / "controllers.yaml"


def test_yaml_loads_paper_values():
    cfg = load_controller_config(CONFIG)
    assert cfg.ncfs.lambda_1_s == 20.0 and cfg.ncfs.u_max_v == 10.0
    assert list(cfg.ncfs.adaptation.adaptation_gain) == [1e7, 1.0, 1000.0, 1000.0]
    assert cfg.ncfs.adaptation.adaptation_gain_is_inverse is True
    assert cfg.ncfs.adaptation.start_time_s == 40.0
    assert list(cfg.ncfs.adaptation.theta_hat0) == [3e7, 0.0, 0.05, 3.0]
    assert cfg.hydraulics.cap_dead_volume_m3 == 2.0e-4 and cfg.estimators.sample_time_s == 0.002


def test_yaml_gains_respect_the_documented_design_rules():
    cfg = load_controller_config(CONFIG)
    dt = cfg.estimators.sample_time_s
    for sm in (cfg.ncfs, cfg.ncfo):
        k, phi = sm.switching_gain_m_s3, sm.boundary_layer_m_s2
        assert k > 31.2 * 10          # eq. (19): k above the measured jerk mismatch (31 m/s^3) with margin
        assert (k / phi) * dt <= 1.0  # the sampled s-loop inside the layer: at most deadbeat
    # NCFS and NCFO share the law and its gains; they differ only in where F_d comes from
    for f in ("lambda_1_s", "boundary_layer_m_s2", "switching_gain_m_s3", "velocity_lead_s",
              "velocity_lead_source", "cavitation_clamp_pa", "dp_floor_pa"):
        assert getattr(cfg.ncfs, f) == getattr(cfg.ncfo, f), f
    import dataclasses
    import numpy as np
    for f in dataclasses.fields(cfg.ncfs.adaptation):
        a, b = getattr(cfg.ncfs.adaptation, f.name), getattr(cfg.ncfo.adaptation, f.name)
        assert (a is None and b is None) or np.array_equal(a, b), f.name
    assert cfg.pid.kp_v_per_m > 0 and cfg.pid.velocity_ff_gain > 0   # tuned (scripts/tune_pid.py)


def test_hydraulics_aliases():
    hc = HydraulicConstants.from_params({"A1": 4e-3, "A2": 2e-3, "V10": 1e-4, "V20": 3e-4, "L": 0.4,
                                         "P_s": 3e6, "P_r": 1e5, "m": 10.0})
    assert (hc.cap_area_m2, hc.rod_dead_volume_m3, hc.return_pressure_pa) == (4e-3, 3e-4, 1e5)


BAD = [
    (SlidingModeParams, {"lambda_1_s": 0.0}, "lambda_1_s"),
    (SlidingModeParams, {"lambda_1_s": -20.0}, "lambda_1_s"),
    (SlidingModeParams, {"boundary_layer_m_s2": 0.0}, "boundary_layer_m_s2"),
    (SlidingModeParams, {"switching_gain_m_s3": -1.0}, "switching_gain_m_s3"),
    (SlidingModeParams, {"switching_gain_m_s3": math.nan}, "switching_gain_m_s3"),
    (SlidingModeParams, {"u_max_v": math.inf}, "u_max_v"),
    (SlidingModeParams, {"dp_floor_pa": 0.0}, "dp_floor_pa"),
    (AdaptationParams, {"theta_min": [6e7, 0, 0.03, 1.5]}, "theta_min"),
    (AdaptationParams, {"theta_hat0": [1e7, 0, 0.05, 3.0]}, "theta_hat0"),
    (AdaptationParams, {"theta_hat0": [3e7, 0, 0.05, math.nan]}, "theta_hat0"),
    (AdaptationParams, {"theta_min": [2e7, 0, 0.03, 0.0]}, "theta_min"),
    (AdaptationParams, {"adaptation_gain": [1e7, -1, 1e3, 1e3]}, "adaptation_gain"),
    (AdaptationParams, {"adaptation_gain": [1e7, 1, 1e3]}, "adaptation_gain"),
    (AdaptationParams, {"start_time_s": -1.0}, "start_time_s"),
    (AdaptationParams, {"adaptation_gain_is_inverse": "yes"}, "adaptation_gain_is_inverse"),
    (SlidingModeParams, {"measured_velocity_weight": 1.5}, "measured_velocity_weight"),
    (SlidingModeParams, {"measured_velocity_weight": -0.1}, "measured_velocity_weight"),
    (SlidingModeParams, {"measured_velocity_weight": math.nan}, "measured_velocity_weight"),
    (EstimatorParams, {"velocity_bandwidth_hz": 300.0}, "velocity_bandwidth_hz"),
    (EstimatorParams, {"force_rate_bandwidth_hz": 250.0}, "force_rate_bandwidth_hz"),
    (EstimatorParams, {"acceleration_bandwidth_hz": -5.0}, "acceleration_bandwidth_hz"),
    (EstimatorParams, {"sample_time_s": 0.0}, "sample_time_s"),
    (EstimatorParams, {"velocity_damping": 0.0}, "velocity_damping"),
    (PIDParams, {"kp_v_per_m": -1.0}, "kp_v_per_m"),
    (PIDParams, {"ki_v_per_m_s": math.inf}, "ki_v_per_m_s"),
    (PIDParams, {"kd_v_s_per_m": -0.1}, "kd_v_s_per_m"),
    (PIDParams, {"derivative_tau_s": -0.01}, "derivative_tau_s"),
    (PIDParams, {"u_max_v": 0.0}, "u_max_v"),
    (PIDParams, {"derivative_on": "both"}, "derivative_on"),
    (PIDParams, {"anti_windup": "none"}, "anti_windup"),
    (PIDParams, {"velocity_ff_gain": -1.0}, "velocity_ff_gain"),
    (PIDParams, {"nominal_velocity_gain_m_s_per_v": 0.0}, "nominal_velocity_gain_m_s_per_v"),
    (HydraulicConstants, {"cap_area_m2": 0.0}, "cap_area_m2"),
    (HydraulicConstants, {"rod_area_m2": 5e-3}, "rod_area_m2"),
    (HydraulicConstants, {"cap_dead_volume_m3": -1e-4}, "cap_dead_volume_m3"),
    (HydraulicConstants, {"piston_mass_kg": math.nan}, "piston_mass_kg"),
    (HydraulicConstants, {"return_pressure_pa": 3e6}, "return_pressure_pa"),
]


@pytest.mark.parametrize("cls,kwargs,name", BAD, ids=[f"{c.__name__}-{n}" for c, _, n in BAD])
def test_invalid_parameter_refused_with_its_name(cls, kwargs, name):
    with pytest.raises(ValueError, match=name):
        cls(**kwargs)


def test_loader_names_section_and_refuses_unknown_keys():
    with pytest.raises(ValueError, match=r"ncfs\.lambda_1_s"):
        ControllerConfig.from_params({"ncfs": {"lambda_1_s": -1.0}})
    with pytest.raises(ValueError, match=r"ncfo\.adaptation\.theta_hat0"):
        ControllerConfig.from_params({"ncfo": {"adaptation": {"theta_hat0": [0, 0, 0, 0]}}})
    with pytest.raises(ValueError, match=r"pid\.kp: unknown"):
        ControllerConfig.from_params({"pid": {"kp": 1.0}})
    with pytest.raises(ValueError, match="bogus"):
        ControllerConfig.from_params({"bogus": {}})
