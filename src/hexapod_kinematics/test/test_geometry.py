"""Geometry: layout, derived q0, validation messages, YAML parameters."""

import dataclasses
import math

import numpy as np
import pytest

from hexapod_kinematics import DEFAULT_PARAMS, Geometry, inverse_kinematics, leg_jacobian


def _azimuth_deg(points):
    return np.degrees(np.arctan2(points[:, 1], points[:, 0])) % 360.0


def test_defaults_match_paper_and_design():
    g = Geometry()
    assert g.base_radius_m == 1.0
    assert g.platform_radius_m == 0.8
    assert g.stroke_m == 0.5
    np.testing.assert_array_equal(g.neutral_pose, [0, 0, 1.6, 0, 0, 0])
    np.testing.assert_allclose(np.linalg.norm(g.base_joints_m, axis=1), 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(g.platform_joints_m, axis=1), 0.8, rtol=0, atol=1e-15)
    assert np.all(g.base_joints_m[:, 2] == 0.0) and np.all(g.platform_joints_m[:, 2] == 0.0)


@pytest.mark.parametrize("sb, sp", [(20.0, 20.0), (10.0, 30.0), (35.0, 5.0)])
def test_pair_layout_and_nearest_pairing(sb, sp):
    g = Geometry(base_pair_spacing_deg=sb, platform_pair_spacing_deg=sp)
    base = _azimuth_deg(g.base_joints_m)
    plat = _azimuth_deg(g.platform_joints_m)
    for k in range(3):
        c = 120.0 * k
        np.testing.assert_allclose(sorted([base[2 * k], base[2 * k + 1]]), sorted([(c - sb / 2) % 360, c + sb / 2]), atol=1e-12)
        # Platform pair centres at 60/180/300: leg 2k+1 and leg 2k+2 share the pair at c+60.
        centre = (plat[2 * k + 1] + ((plat[(2 * k + 2) % 6] - plat[2 * k + 1]) % 360) / 2) % 360
        np.testing.assert_allclose(centre, (c + 60.0) % 360, atol=1e-9)
    # Each leg goes to the nearest joint of the adjacent platform pair, which is the
    # nearest platform joint overall: azimuth offset -(60 - (sb + sp)/2), +, -, ...
    off = (plat - base + 180.0) % 360.0 - 180.0
    expect = 60.0 - (sb + sp) / 2.0
    np.testing.assert_allclose(off, [-expect, expect] * 3, atol=1e-9)
    for i in range(6):
        dist = np.abs((plat - base[i] + 180.0) % 360.0 - 180.0)
        assert abs(off[i]) == pytest.approx(dist.min(), abs=1e-9)
        assert np.sum(dist < dist.min() + 1e-9) == 1


def test_q0_puts_neutral_at_mid_stroke():
    g = Geometry()
    q = inverse_kinematics(g, g.neutral_pose)
    np.testing.assert_allclose(q, q.mean(), rtol=0, atol=1e-14)  # symmetry
    np.testing.assert_allclose(q - g.q0_m, g.stroke_m / 2.0, rtol=0, atol=1e-14)
    # Hand value: |(0.8 cos 50 - cos 10, 0.8 sin 50 - sin 10, 1.6)|.
    a = np.radians(10.0)
    b = np.radians(50.0)
    ln = math.sqrt((0.8 * math.cos(b) - math.cos(a)) ** 2 + (0.8 * math.sin(b) + math.sin(-a)) ** 2 + 1.6**2)
    assert g.neutral_leg_length_m == pytest.approx(ln, abs=1e-14)
    assert g.q0_m == pytest.approx(ln - 0.25, abs=1e-14)


def test_default_spacing_is_well_conditioned():
    g = Geometry()
    J = leg_jacobian(g, g.neutral_pose)
    scale = np.diag([1, 1, 1, 1 / g.platform_radius_m, 1 / g.platform_radius_m, 1 / g.platform_radius_m])
    assert np.linalg.cond(J @ scale) < 4.0


def test_conditioning_degrades_towards_the_psi_z_singularity():
    conds = []
    for s in (20.0, 40.0, 59.0):
        g = Geometry(base_pair_spacing_deg=s, platform_pair_spacing_deg=s)
        conds.append(np.linalg.cond(leg_jacobian(g, g.neutral_pose)))
    assert conds[0] < conds[1] < conds[2] and conds[2] > 50.0


BAD = [
    ("base_radius_m", 0.0), ("base_radius_m", -1.0), ("base_radius_m", float("nan")),
    ("platform_radius_m", 0.0), ("platform_radius_m", float("inf")),
    ("base_pair_spacing_deg", 0.0), ("base_pair_spacing_deg", 60.0), ("base_pair_spacing_deg", -5.0),
    ("platform_pair_spacing_deg", 0.0), ("platform_pair_spacing_deg", 75.0),
    ("stroke_m", 0.0), ("stroke_m", float("nan")),
    ("neutral_height_m", -1.6), ("neutral_height_m", 0.0),
    ("base_radius_m", "1.0"), ("stroke_m", True), ("neutral_height_m", None),
]


@pytest.mark.parametrize("name, value", BAD)
def test_validation_names_the_parameter(name, value):
    with pytest.raises(ValueError, match=name):
        Geometry(**{name: value})
    with pytest.raises(ValueError, match=name):
        Geometry.from_params({name: value})


def test_stroke_longer_than_twice_the_leg_is_rejected():
    with pytest.raises(ValueError, match="stroke_m"):
        Geometry(stroke_m=4.0)


def test_from_params_roundtrip_and_unknown_key():
    g = Geometry.from_params({"base_radius_m": 1.1, "stroke_m": 0.4})
    assert g.base_radius_m == 1.1 and g.stroke_m == 0.4
    assert Geometry.from_params(g.to_params()) == g
    assert Geometry.from_params(None) == Geometry()
    assert set(g.to_params()) == set(DEFAULT_PARAMS)
    with pytest.raises(ValueError, match="base_radius"):
        Geometry.from_params({"base_radius": 1.0})


def test_frozen_and_read_only_arrays():
    g = Geometry()
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.stroke_m = 1.0
    with pytest.raises(ValueError):
        g.base_joints_m[0, 0] = 5.0
    with pytest.raises(ValueError):
        g.neutral_pose[2] = 0.0
