"""Hydraulic plant of the Pi & Wang (2011) 6-DOF Stewart platform (compiled kernels, no rclpy).

Public API::

    from hexapod_plant import HexapodPlant, load_profile, make_disturbance
    plant = HexapodPlant(geometry, inertia, load_profile("paper"), "paper", seed=0)
    plant.reset()                 # at rest, equilibrium pressures
    plant.step(u, 0.002)          # one control period, RK4 sub-steps
    m = plant.measure(); s = plant.truth()

Profiles and disturbance scenarios live in ``config/plant.yaml``.
"""
from .params import PlantParams, SensorParams, load_profile, params_from_dict, load_config, default_config_path
from .disturbance import Disturbance, DisturbanceSpec, make_disturbance, load_disturbance_spec
from .plant import HexapodPlant, Measurement, TrueState
from . import kernels

__all__ = ["PlantParams", "SensorParams", "load_profile", "params_from_dict", "load_config",
           "default_config_path", "Disturbance", "DisturbanceSpec", "make_disturbance",
           "load_disturbance_spec", "HexapodPlant", "Measurement", "TrueState", "kernels"]
