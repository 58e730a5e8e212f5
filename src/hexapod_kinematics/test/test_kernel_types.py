"""Every public function hands the kernels one array type (float64, C-contiguous,
writable), whatever it is given, so no call compiles or loads another specialization
after the first (a node warms the kernels up before its loop starts)."""

import numpy as np
import pytest

import hexapod_kinematics as hk
from hexapod_kinematics.jit import JIT_DISABLED, compiled_signatures

G, P = hk.Geometry(), hk.PlatformInertia()


def _calls(X, Xd, q):
    s = hk.ForwardKinematicsSolver(G)
    return [
        hk.inverse_kinematics(G, X), hk.leg_vectors(G, X), hk.leg_jacobian(G, X),
        hk.is_reachable(G, X), *hk.leg_derivatives(G, X, Xd, Xd, Xd), *hk.leg_jdot_xdot(G, X, Xd),
        hk.forward_kinematics(G, q, X).pose, s.solve(q, X).pose, s.solve(q, X).pose,
        P.mass_matrix(X), P.bias_force(X, Xd), P.inverse_dynamics(X, Xd, Xd), P.gravity_vector(X),
        P.kinetic_energy(X, Xd), hk.rotation_matrix(X[3:]),
        hk.leg_series(G, np.vstack([X, Xd])), hk.rotation_series(np.zeros((4, 3))),
    ]


@pytest.mark.skipif(JIT_DISABLED, reason="no compiled signatures without the JIT")
def test_any_input_flavour_uses_the_one_specialization():
    X = np.array([0.01, -0.02, 1.62, 0.02, -0.01, 0.03])
    Xd = np.array([0.1, 0.0, -0.1, 0.2, 0.1, 0.0])
    q = hk.inverse_kinematics(G, X)
    ref = _calls(X, Xd, q)
    before = compiled_signatures()
    ro_X, ro_Xd, ro_q = X.copy(), Xd.copy(), q.copy()
    for a in (ro_X, ro_Xd, ro_q):
        a.setflags(write=False)
    strided = lambda a: np.repeat(a, 2)[::2]  # noqa: E731 - non-contiguous view
    flavours = [
        (ro_X, ro_Xd, ro_q),
        (strided(X), strided(Xd), strided(q)),
        (X.tolist(), Xd.tolist(), q.tolist()),
        (np.vstack([Xd, X])[1], np.vstack([X, Xd])[1], np.vstack([X, q])[1]),
    ]
    for args in flavours:
        for a, b in zip(_calls(*args), ref):
            np.testing.assert_array_equal(a, b)
    assert compiled_signatures() == before
