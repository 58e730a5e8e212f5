"""Trajectories: formulas, analytic derivatives, ramp, validation, leg derivatives."""

import math

import numpy as np
import pytest

from hexapod_kinematics import Geometry, inverse_kinematics, is_reachable, leg_derivatives
from hexapod_kinematics.trajectories import TRAJECTORY_TYPES, Trajectory, make_trajectory, smoothstep7

G = Geometry()

SPECS = {
    "paper_sim": {"type": "paper_sim"},
    "paper_sim_ramped": {"type": "paper_sim", "ramp_s": 3.0},
    "circle": {"type": "circle"},
    "circle_ramped": {"type": "circle", "ramp_s": 4.0, "radius_m": 0.08, "period_s": 10.0},
    "rot_x_slow": {"type": "rot_x", "amplitude_deg": 2.0, "frequency_hz": 1.0 / 16.0},
    "rot_x_1hz": {"type": "rot_x", "amplitude_deg": 0.5, "frequency_hz": 1.0, "ramp_s": 1.0},
    "sum_of_sines": {
        "type": "sum_of_sines",
        "ramp_s": 2.0,
        "components": [
            {"axis": "x", "amplitude_m": 0.03, "frequency_hz": 0.3, "phase_rad": 0.4},
            {"axis": "z", "amplitude_m": 0.02, "frequency_hz": 0.7},
            {"axis": "psi_y", "amplitude_deg": 2.0, "frequency_hz": 0.5, "phase_rad": -1.0},
            {"axis": "psi_z", "amplitude_deg": 1.5, "frequency_hz": 1.1},
            {"axis": "x", "amplitude_m": 0.01, "frequency_hz": 1.3},
        ],
    },
    "hold": {"type": "hold"},
}
# Away from the ramp knots (t = 0 and t = ramp_s): there the reference is C^3 but not
# C^4, so a central difference of the third derivative across the knot is biased;
# the knots are tested by one-sided limits in test_ramp_knots_are_c3.
TIMES = [0.05, 0.37, 1.5, 2.9, 3.5, 4.07, 7.3, 12.0, 61.2]


def test_all_types_covered():
    assert {s["type"] for s in SPECS.values()} == set(TRAJECTORY_TYPES)


def test_paper_sim_formula():
    tr = make_trajectory({"type": "paper_sim"})
    for t in (0.0, 1.0, 5.5, 30.0):
        X, *_ = tr.evaluate(t)
        s = math.sin(math.pi * t / 8)
        np.testing.assert_allclose(X, [0.1 * s, 0.1 * s, 1.6] + [math.radians(5) * s] * 3, atol=1e-15)


def test_circle_formula_and_ramped_start():
    tr = make_trajectory({"type": "circle"})
    for t in (0.0, 2.0, 9.0):
        X, *_ = tr.evaluate(t)
        np.testing.assert_allclose(X, [0.1 * math.cos(math.pi * t / 8), 0.1 * math.sin(math.pi * t / 8), 1.6, 0, 0, 0], atol=1e-15)
    ramped = make_trajectory({"type": "circle", "ramp_s": 4.0})
    X, Xd, Xdd, Xddd = ramped.evaluate(0.0)
    np.testing.assert_array_equal(X, G.neutral_pose)
    assert not Xd.any() and not Xdd.any() and not Xddd.any()
    for t in (4.0, 4.5, 20.0):
        for a, b in zip(ramped.evaluate(t), tr.evaluate(t)):
            np.testing.assert_allclose(a, b, atol=1e-15)


def test_rot_x_formula():
    tr = make_trajectory({"type": "rot_x", "amplitude_deg": 0.5, "frequency_hz": 1.0})
    X, Xd, _, _ = tr.evaluate(0.1)
    assert X[3] == pytest.approx(math.radians(0.5) * math.sin(2 * math.pi * 0.1), abs=1e-16)
    assert Xd[3] == pytest.approx(math.radians(0.5) * 2 * math.pi * math.cos(2 * math.pi * 0.1), abs=1e-15)
    assert not np.delete(X - G.neutral_pose, 3).any()


def test_hold_is_neutral():
    X, Xd, Xdd, Xddd = make_trajectory({"type": "hold", "ramp_s": 1.0}).evaluate(0.5)
    np.testing.assert_array_equal(X, G.neutral_pose)
    assert not (Xd.any() or Xdd.any() or Xddd.any())


def test_sum_of_sines_superposes():
    spec = SPECS["sum_of_sines"]
    tr = make_trajectory({**spec, "ramp_s": 0.0})
    t = 1.7
    X, *_ = tr.evaluate(t)
    x = 0.03 * math.sin(2 * math.pi * 0.3 * t + 0.4) + 0.01 * math.sin(2 * math.pi * 1.3 * t)
    assert X[0] == pytest.approx(x, abs=1e-15)
    assert X[2] == pytest.approx(1.6 + 0.02 * math.sin(2 * math.pi * 0.7 * t), abs=1e-15)
    assert X[4] == pytest.approx(math.radians(2.0) * math.sin(math.pi * t - 1.0), abs=1e-15)


@pytest.mark.parametrize("T", [0.5, 3.0])
def test_smoothstep_endpoints_and_fd(T):
    assert smoothstep7(0.0, T) == (0.0, 0.0, 0.0, 0.0)
    assert smoothstep7(T, T) == (1.0, 0.0, 0.0, 0.0)
    # Interior formula evaluated at the ends gives the same: continuity of w..w'''.
    eps = 1e-9 * T
    for v, e in zip(smoothstep7(eps, T), (0, 0, 0, 0)):
        assert abs(v - e) < 1e-6 / T**3
    for v, e in zip(smoothstep7(T - eps, T), (1, 0, 0, 0)):
        assert abs(v - e) < 1e-6 / T**3
    h = 1e-5 * T
    for t in np.linspace(0.05, 0.95, 7) * T:
        w = [smoothstep7(t + d, T) for d in (-h, h)]
        for k in range(3):
            assert (w[1][k] - w[0][k]) / (2 * h) == pytest.approx(smoothstep7(t, T)[k + 1], rel=1e-6, abs=1e-8)
    assert smoothstep7(0.5 * T, T)[0] == pytest.approx(0.5)
    assert smoothstep7(-1.0, T)[0] == 0.0 and smoothstep7(1.0, 0.0)[0] == 1.0


@pytest.mark.parametrize("name", sorted(SPECS))
@pytest.mark.parametrize("t", TIMES)
def test_derivatives_match_finite_differences(name, t):
    tr = make_trajectory(SPECS[name])
    h = 1e-4
    lo, mid, hi = (tr.evaluate(t + d) for d in (-h, 0.0, h))
    for k in range(3):
        fd = (hi[k] - lo[k]) / (2 * h)
        # Truncation h^2/6 * (two orders higher) ~ 1e-7 |value| for <= 1.3 Hz content.
        np.testing.assert_allclose(mid[k + 1], fd, rtol=0, atol=1e-6 * max(1.0, np.abs(mid[k + 1]).max()))


@pytest.mark.parametrize("name", sorted(SPECS))
def test_trajectories_are_reachable(name):
    tr = make_trajectory(SPECS[name])
    for t in np.linspace(0.0, 32.0, 321):
        assert is_reachable(G, tr.evaluate(t)[0], margin_m=0.05)


@pytest.mark.parametrize("name", sorted(SPECS))
@pytest.mark.parametrize("t", [0.05, 1.3, 3.7, 10.0])
def test_leg_derivatives_along_trajectory_match_fd_of_ik(name, t):
    tr = make_trajectory(SPECS[name])
    q, qd, qdd, qddd = leg_derivatives(G, *tr.evaluate(t))
    f = lambda s: inverse_kinematics(G, tr.evaluate(s)[0])  # noqa: E731
    np.testing.assert_allclose(q, f(t), atol=1e-15)
    h = 1e-4
    np.testing.assert_allclose(qd, (f(t + h) - f(t - h)) / (2 * h), atol=1e-8)
    h = 2e-4  # truncation h^2 q''''/12 ~ 4e-7 at 1.3 Hz content; rounding ~1e-8
    np.testing.assert_allclose(qdd, (f(t + h) - 2 * f(t) + f(t - h)) / h**2, atol=1e-6)
    h = 2e-3  # truncation ~(2 pi f h)^2 / 4 relative; rounding ~eps q / h^3 ~ 4e-8
    fd3 = (f(t + 2 * h) - 2 * f(t + h) + 2 * f(t - h) - f(t - 2 * h)) / (2 * h**3)
    np.testing.assert_allclose(qddd, fd3, atol=2e-4 * max(1.0, np.abs(qddd).max()))


@pytest.mark.parametrize("name", ["circle_ramped", "sum_of_sines", "rot_x_1hz", "paper_sim_ramped"])
def test_ramp_knots_are_c3(name):
    tr = make_trajectory(SPECS[name])
    for knot in (0.0, tr.ramp_s):
        lo = tr.evaluate(knot - 1e-9)
        hi = tr.evaluate(knot + 1e-9)
        for k in range(4):
            np.testing.assert_allclose(lo[k], hi[k], atol=1e-6)
    # At the start the reference is exactly at rest at neutral.
    X, Xd, Xdd, Xddd = tr.evaluate(0.0)
    np.testing.assert_array_equal(X, G.neutral_pose)
    assert not (Xd.any() or Xdd.any() or Xddd.any())


BAD_SPECS = [
    ({"type": "spiral"}, "type"),
    ({}, "type"),
    ({"type": "rot_x", "frequency_hz": "1 Hz"}, "frequency_hz"),
    ({"type": "rot_x", "amplitude_deg": [1.0]}, "amplitude_deg"),
    ({"type": "rot_x", "amplitude_deg": float("nan"), "frequency_hz": 1.0}, "amplitude_deg"),
    ({"type": "rot_x", "amplitude_deg": 1.0, "frequency_hz": 0.0}, "frequency_hz"),
    ({"type": "circle", "radius_m": float("inf")}, "radius_m"),
    ({"type": "circle", "period_s": -1.0}, "period_s"),
    ({"type": "circle", "radius": 0.1}, "radius"),
    ({"type": "paper_sim", "ramp_s": -1.0}, "ramp_s"),
    ({"type": "paper_sim", "ramp_s": float("nan")}, "ramp_s"),
    ({"type": "hold", "neutral_height_m": "high"}, "neutral_height_m"),
    ({"type": "sum_of_sines"}, "components"),
    ({"type": "sum_of_sines", "components": []}, "components"),
    ({"type": "sum_of_sines", "components": [{"amplitude_m": 0.1, "frequency_hz": 1}]}, "components[0].axis"),
    ({"type": "sum_of_sines", "components": [{"axis": "w", "amplitude_m": 0.1, "frequency_hz": 1}]}, "axis"),
    ({"type": "sum_of_sines", "components": [{"axis": "x", "frequency_hz": 1}]}, "components[0].amplitude_m"),
    ({"type": "sum_of_sines", "components": [{"axis": "psi_x", "amplitude_m": 0.1, "frequency_hz": 1}]}, "amplitude_deg"),
    ({"type": "sum_of_sines", "components": [{"axis": "x", "amplitude_m": 0.1, "frequency_hz": float("nan")}]}, "frequency_hz"),
    ({"type": "sum_of_sines", "components": [{"axis": "x", "amplitude_m": 0.1, "frequency_hz": 1, "phase_rad": None}]}, "phase_rad"),
]


@pytest.mark.parametrize("spec, field", BAD_SPECS)
def test_validation_names_the_field(spec, field):
    with pytest.raises(ValueError, match=field.replace("[", r"\[").replace("]", r"\]").replace(".", r"\.")):
        make_trajectory(spec)


def test_evaluate_rejects_non_finite_time():
    with pytest.raises(ValueError, match="t_s"):
        make_trajectory({"type": "hold"}).evaluate(float("nan"))


@pytest.mark.parametrize("kind", [t for t in TRAJECTORY_TYPES if t != "sum_of_sines"])
def test_type_alone_is_a_valid_spec(kind):
    X, *_ = make_trajectory({"type": kind, "ramp_s": 2.0}).evaluate(5.0)
    assert is_reachable(G, X)


def test_rot_x_defaults_are_the_paper_rig_test():
    tr = make_trajectory({"type": "rot_x"})
    assert tr.evaluate(4.0)[0][3] == pytest.approx(math.radians(2.0), abs=1e-15)  # sin(pi/2)


def test_spec_defaults_are_recorded():
    tr = make_trajectory({"type": "paper_sim"})
    assert tr.spec == {"type": "paper_sim", "ramp_s": 0.0, "neutral_height_m": 1.6,
                       "amplitude_m": 0.1, "amplitude_deg": 5.0, "period_s": 16.0}


@pytest.mark.parametrize("name", sorted(SPECS))
def test_evaluate_many_is_evaluate_bit_for_bit(name):
    # The offline simulator evaluates a chunk of steps at once, the lockstep graph one per
    # step: the two must agree exactly (t_k = k * dt as both compute it).
    tr = make_trajectory(SPECS[name])
    ts = np.arange(3000) * 0.002
    many = tr.evaluate_many(ts)
    assert many.shape == (3000, 4, 6)
    for k in list(range(0, 3000, 37)) + [999, 1000, 1001, 1500, 2000, 2999]:
        np.testing.assert_array_equal(np.stack(tr.evaluate(k * 0.002)), many[k], err_msg=f"step {k}")


def test_evaluate_matches_the_closed_form_product_rule():
    # X''' = w''' D + 3 w'' D' + 3 w' D'' + w D''' on paper_sim's sines, written out here
    tr = make_trajectory(SPECS["paper_sim_ramped"])
    om, A, B = 2 * math.pi / 16.0, 0.1, math.radians(5.0)
    amp = np.array([A, A, 0.0, B, B, B])
    for t in (0.4, 1.7, 2.95, 5.0):
        D = [amp * om**k * math.sin(om * t + k * math.pi / 2) for k in range(4)]
        w = smoothstep7(t, 3.0)
        ref = [G.neutral_pose + w[0] * D[0], w[1] * D[0] + w[0] * D[1],
               w[2] * D[0] + 2 * w[1] * D[1] + w[0] * D[2],
               w[3] * D[0] + 3 * w[2] * D[1] + 3 * w[1] * D[2] + w[0] * D[3]]
        for a, b in zip(tr.evaluate(t), ref):
            np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-17)


def test_a_custom_offset_callable_is_ramped_the_same_way():
    builtin = make_trajectory(SPECS["circle_ramped"])
    custom = Trajectory(builtin._offset.__call__, G.neutral_pose, 4.0, "custom")   # no table: Python offset path
    assert custom._table is None
    ts = [0.0, 0.5, 2.0, 3.99, 4.0, 7.5]
    for t in ts:
        for a, b in zip(custom.evaluate(t), builtin.evaluate(t)):
            np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(custom.evaluate_many(ts), builtin.evaluate_many(ts))
    bad = Trajectory(lambda t: np.zeros((3, 6)), G.neutral_pose)
    with pytest.raises(ValueError, match="shape"):
        bad.evaluate(0.0)


def test_evaluate_refuses_non_finite_times():
    tr = make_trajectory(SPECS["paper_sim"])
    with pytest.raises(ValueError, match="finite"):
        tr.evaluate(float("nan"))
    with pytest.raises(ValueError, match="finite"):
        tr.evaluate_many([0.0, float("inf")])
