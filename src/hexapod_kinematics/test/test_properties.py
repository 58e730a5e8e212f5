"""Property-based checks (hypothesis) of the IK/FK/Taylor consistency."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hexapod_kinematics import (
    Geometry,
    forward_kinematics,
    inverse_kinematics,
    is_reachable,
    leg_derivatives,
    leg_jacobian,
)

G = Geometry()
DEG10 = math.radians(10.0)

poses = st.tuples(
    st.floats(-0.15, 0.15), st.floats(-0.15, 0.15), st.floats(1.45, 1.75),
    st.floats(-DEG10, DEG10), st.floats(-DEG10, DEG10), st.floats(-DEG10, DEG10),
).map(np.array).filter(lambda X: is_reachable(G, X))
steps = st.lists(st.floats(-3e-4, 3e-4), min_size=6, max_size=6).map(np.array)
rates = st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6).map(np.array)


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(poses, steps)
def test_fk_inverts_ik_from_a_2ms_warm_start(X, dX):
    r = forward_kinematics(G, inverse_kinematics(G, X), X + dX)
    assert r.success, r.message
    assert np.abs(r.pose - X).max() <= 1e-9
    assert r.iterations <= 3


@settings(max_examples=100, deadline=None, derandomize=True, database=None)
@given(poses, rates)
def test_taylor_velocity_is_jacobian_times_rate(X, Xd):
    z = np.zeros(6)
    q, qd, _, _ = leg_derivatives(G, X, Xd, z, z)
    np.testing.assert_allclose(q, inverse_kinematics(G, X), atol=1e-15)
    np.testing.assert_allclose(qd, leg_jacobian(G, X) @ Xd, atol=1e-13)
