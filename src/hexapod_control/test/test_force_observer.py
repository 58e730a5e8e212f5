"""Force observer (3) and NCFO: exact when tau_r = 0, blind to tau_r by design."""
import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from control_testutils import reference, sensors  # noqa: E402

hk = pytest.importorskip("hexapod_kinematics")
PlatformInertia = getattr(hk, "PlatformInertia", None)
if PlatformInertia is None:  # pragma: no cover - kinematics package not finished
    pytest.skip("hexapod_kinematics.PlatformInertia not available", allow_module_level=True)

from hexapod_control import (EstimatorParams, ForceObserver, HydraulicConstants, NCFOController,  # noqa: E402
                             SlidingModeParams)

GEOM = hk.Geometry()
INERTIA = PlatformInertia()
HC = HydraulicConstants()
DEG = np.pi / 180


def _motion(t):
    """The paper's reference (42) about the neutral pose: X, X', X'' analytic."""
    w = np.pi / 8
    amp = np.array([0.1, 0.1, 0.0, 5 * DEG, 5 * DEG, 5 * DEG])
    X = GEOM.neutral_pose + amp * np.sin(w * t)
    return X, amp * w * np.cos(w * t), -amp * w ** 2 * np.sin(w * t)


def _truth(t, tau_r=np.zeros(6)):
    X, Xd, Xdd = _motion(t)
    q, qd, qdd, _ = hk.leg_derivatives(GEOM, X, Xd, Xdd, np.zeros(6))
    Jf = hk.force_jacobian(GEOM, X)
    rhs = INERTIA.mass_matrix(X) @ Xdd + INERTIA.coriolis_matrix(X, Xd) @ Xd + INERTIA.gravity_vector(X)
    F = np.linalg.solve(Jf.T, rhs + tau_r)            # the true leg forces, eq. (1)
    return X, Xd, Xdd, q - GEOM.q0_m, qd, qdd, F, Jf


@pytest.mark.parametrize("t", [0.0, 1.3, 4.0, 9.7, 13.0])
def test_observer_exact_when_tau_r_zero(t):
    X, Xd, Xdd, x_L, qd, qdd, F, _ = _truth(t)
    obs = ForceObserver(GEOM, INERTIA, HC)
    obs.reset(x_L)
    np.testing.assert_allclose(obs.pose, X, atol=1e-9)
    np.testing.assert_allclose(obs.estimate(X, Xd, Xdd), F, rtol=1e-10, atol=1e-7)
    np.testing.assert_allclose(obs.from_legs(x_L, qd, qdd), F, rtol=1e-7, atol=1e-4)
    # pressures consistent with the force balance (2): A1 P1 - A2 P2 = m q'' + F
    P2 = np.full(6, 0.8e6)
    P1 = (HC.piston_mass_kg * qdd + F + HC.rod_area_m2 * P2) / HC.cap_area_m2
    F_hat, acc = obs.from_pressures(x_L, qd, P1, P2)
    np.testing.assert_allclose(F_hat, F, rtol=1e-7, atol=1e-4)
    np.testing.assert_allclose(acc, qdd, atol=1e-6)


def test_observer_blind_to_external_load():
    tau_r = np.array([0.0, 0.0, 2500.0, 100.0, -50.0, 0.0])
    X, Xd, Xdd, x_L, qd, qdd, F, Jf = _truth(2.0, tau_r)
    obs = ForceObserver(GEOM, INERTIA, HC)
    obs.reset(x_L)
    err = F - obs.from_legs(x_L, qd, qdd)
    np.testing.assert_allclose(err, np.linalg.solve(Jf.T, tau_r), rtol=1e-6, atol=1e-4)
    assert np.max(np.abs(err)) > 100.0


def test_ncfo_uses_observed_force_not_load_cells():
    X, Xd, Xdd, x_L, qd, qdd, F, _ = _truth(3.0)
    P2 = np.full(6, 0.8e6)
    P1 = (HC.piston_mass_kg * qdd + F + HC.rod_area_m2 * P2) / HC.cap_area_m2
    ctl = NCFOController(SlidingModeParams(), HC, EstimatorParams(), ForceObserver(GEOM, INERTIA, HC))
    ctl.reset(x_L)
    out = ctl.step(0.0, 0.002, sensors(x_L, P1, P2, F + 1e4, stroke_velocity_m_s=qd),   # load cells wrong
                   reference(x_L, qd, qdd, 0.0))
    assert out.mode == "ncfo" and not out.safe_state
    np.testing.assert_allclose(out.load_force_used_n, F, rtol=1e-6, atol=1e-3)
    assert np.all(np.isfinite(out.u)) and np.all(np.abs(out.u) <= 10.0)


def test_ncfo_survives_garbage_strokes():
    X, Xd, Xdd, x_L, qd, qdd, F, _ = _truth(0.0)
    ctl = NCFOController(SlidingModeParams(), HC, EstimatorParams(), ForceObserver(GEOM, INERTIA, HC))
    ctl.reset(x_L)
    for bad in (np.full(6, 1e8), np.full(6, -1e8), x_L):
        out = ctl.step(0.0, 0.002, sensors(bad, 1e6, 0.8e6, 0.0), reference(x_L))
        assert np.all(np.isfinite(out.u)) and np.all(np.abs(out.u) <= 10.0)


def test_ncfo_keeps_last_pose_when_forward_kinematics_fails():
    """FK inside the step kernel: finite strokes beyond the plausible leg range fail (FK_Q_RANGE);
    the observer keeps the last good pose (fk_ok False), the step still returns a finite
    bounded u, and the next good sample solves again from that pose."""
    from hexapod_kinematics import kernels as kk

    X, Xd, Xdd, x_L, qd, qdd, F, _ = _truth(1.3)
    obs = ForceObserver(GEOM, INERTIA, HC)
    ctl = NCFOController(SlidingModeParams(), HC, EstimatorParams(), obs)
    ctl.reset(x_L)
    good = obs.pose
    np.testing.assert_allclose(good, X, atol=1e-9)
    assert obs.fk_ok and obs.fk_status == kk.FK_CONVERGED
    P2 = np.full(6, 0.8e6)
    P1 = (HC.piston_mass_kg * qdd + F + HC.rod_area_m2 * P2) / HC.cap_area_m2
    bad = x_L + 10.0 * GEOM.stroke_m                    # q > q0 + 2 L: outside (q_min, q_max]
    out = ctl.step(0.0, 0.002, sensors(bad, P1, P2, 0.0, stroke_velocity_m_s=qd), reference(x_L, qd, qdd, 0.0))
    assert not out.safe_state and not obs.fk_ok and obs.fk_status == kk.FK_Q_RANGE
    np.testing.assert_array_equal(obs.pose, good)       # the last good pose, used by the observer
    assert np.all(np.isfinite(out.u)) and np.all(np.abs(out.u) <= 10.0)
    np.testing.assert_allclose(out.load_force_used_n, F, rtol=1e-6, atol=1e-3)   # observed at that pose
    ctl.step(0.002, 0.002, sensors(x_L, P1, P2, 0.0, stroke_velocity_m_s=qd), reference(x_L, qd, qdd, 0.0))
    assert obs.fk_ok
    np.testing.assert_allclose(obs.pose, X, atol=1e-9)
    # the public path is the same kernel
    assert not np.array_equal(obs.pose_from_strokes(bad), bad) and not obs.fk_ok
    np.testing.assert_allclose(obs.pose_from_strokes(np.full(6, np.nan)), X, atol=1e-9)
    assert obs.fk_status == kk.FK_Q_NONFINITE
