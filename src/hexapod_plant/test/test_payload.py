"""``plant.payload_mass_kg`` of a scenario: a point mass at the platform's centre carried
by the true plant only (its mass and weight), nothing else of the plant changed."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hexapod_kinematics.scenario import DisturbanceSection, PlantSection, load_scenario
from hexapod_plant.scenario import build_plant, plant_from_scenario, with_payload


def test_the_payload_adds_to_the_platform_mass_and_not_to_its_moments(geom, inertia):
    heavy = with_payload(inertia, 250.0)
    assert heavy.mass_kg == pytest.approx(inertia.mass_kg + 250.0, abs=0.0)
    assert tuple(heavy.inertia_diag_kg_m2) == tuple(inertia.inertia_diag_kg_m2)
    assert with_payload(inertia, 0.0) is inertia


def test_a_payload_scenario_builds_a_heavier_plant_holding_its_weight(geom, inertia):
    sc = load_scenario("paper_sim")
    light = plant_from_scenario(sc, geometry=geom, inertia=inertia)
    loaded = dataclasses.replace(sc, plant=dataclasses.replace(sc.plant, payload_mass_kg=500.0))
    heavy = plant_from_scenario(loaded, geometry=geom, inertia=inertia)
    assert light.platform_mass_kg == pytest.approx(550.3, abs=1e-12)
    assert heavy.platform_mass_kg == pytest.approx(1050.3, abs=1e-12)
    # At rest the legs carry the extra weight: the summed net piston force grows by
    # about m g (the legs lean a little, so a bit more than m g).
    p, q = light.params, heavy.params
    f_light = light.measure().cap_pressure_pa * p.cap_area_m2 - light.measure().rod_pressure_pa * p.rod_area_m2
    f_heavy = heavy.measure().cap_pressure_pa * q.cap_area_m2 - heavy.measure().rod_pressure_pa * q.rod_area_m2
    extra_n = float(np.sum(f_heavy - f_light))
    assert 500.0 * 9.80665 <= extra_n < 1.1 * 500.0 * 9.80665


def test_no_payload_leaves_the_plant_as_it_was(geom, inertia):
    a = build_plant(PlantSection("paper"), DisturbanceSection("paper"), 0, geometry=geom, inertia=inertia)
    b = build_plant(PlantSection("paper", payload_mass_kg=0.0), DisturbanceSection("paper"), 0,
                    geometry=geom, inertia=inertia)
    assert a.platform_mass_kg == b.platform_mass_kg == inertia.mass_kg
    np.testing.assert_array_equal(a.measure().cap_pressure_pa, b.measure().cap_pressure_pa)
