"""Forward kinematics internals: the LU kernels, chord/Newton step logic, the stateful
solver and the fast result constructor (the public contract is tested in
test_kinematics.py)."""

import dataclasses
import math

import numpy as np
import pytest

from hexapod_kinematics import FKResult, Geometry, inverse_kinematics, sample_reachable_poses
from hexapod_kinematics import kernels as _k
from hexapod_kinematics import kinematics as kin
from hexapod_kinematics.kinematics import ForwardKinematicsSolver, forward_kinematics
from hexapod_kinematics.trajectories import make_trajectory

G = Geometry()


def test_fast_result_constructor_matches_dataclass():
    # _result bypasses FKResult.__init__: it must set exactly the dataclass fields.
    pose = np.arange(6.0)
    fast = kin._result(pose, True, 2, 1e-13, "converged")
    slow = FKResult(pose, True, 2, 1e-13, "converged")
    names = [f.name for f in dataclasses.fields(FKResult)]
    assert sorted(vars(fast)) == sorted(names)
    for n in names:
        assert getattr(fast, n) is getattr(slow, n)
    assert type(fast) is FKResult
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.success = False
    assert repr(fast) == repr(slow)


@pytest.mark.parametrize("seed", range(5))
def test_lu_kernels_solve_linear_systems(seed):
    # Against the definition: P M = L U reassembled, and M x = b.
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(6, 6))
    b = rng.normal(size=6)
    LU, piv, x = M.copy(), np.empty(6), np.empty(6)
    ratio = _k.lu_factor(LU, piv)
    _k.lu_solve(LU, piv, b, x)
    np.testing.assert_allclose(M @ x, b, rtol=0, atol=1e-12 * np.abs(M).sum())
    L, U = np.tril(LU, -1) + np.eye(6), np.triu(LU)
    PM = M.copy()
    for k, p in enumerate(piv.astype(int)):
        PM[[k, p]] = PM[[p, k]]
    np.testing.assert_allclose(L @ U, PM, rtol=0, atol=1e-13 * np.abs(M).max())
    d = np.abs(np.diag(U))
    assert ratio == d.min() / d.max()
    assert np.abs(L).max() <= 1.0  # partial pivoting bounds the multipliers


def test_lu_pivot_ratio_flags_singular_matrices():
    rng = np.random.default_rng(4)
    A = rng.normal(size=(6, 6))
    assert _k.lu_factor(A.copy(), np.empty(6)) > 1e-3
    A[:, 5] = A[:, 4] * (1 + 1e-12)
    assert _k.lu_factor(A.copy(), np.empty(6)) < _k.FK_PIVOT_RATIO_MIN
    A[:, 5] = 0.0
    assert _k.lu_factor(A.copy(), np.empty(6)) == 0.0


def _traj(seconds=4.0):
    tr = make_trajectory({"type": "paper_sim"})
    ts = np.arange(0, int(round(seconds / 0.002)) + 1) * 0.002
    return np.array([tr.evaluate(t)[0] for t in ts])


def test_stateful_solver_tracks_trajectory_like_stateless():
    T = _traj()
    s = ForwardKinematicsSolver(G, tol_m=1e-12)
    prev = T[0]
    chord_only = 0
    for X in T[1:]:
        q = inverse_kinematics(G, X)
        had = s.has_factorization
        r = s.solve(q, prev)
        r0 = forward_kinematics(G, q, prev)
        assert r.success and r0.success, (r.message, r0.message)
        assert r.residual_m <= 1e-12
        np.testing.assert_allclose(r.pose, X, rtol=0, atol=1e-9)
        np.testing.assert_allclose(r.pose, r0.pose, rtol=0, atol=1e-11)
        # The reported residual is the one at the returned pose.
        assert np.abs(inverse_kinematics(G, r.pose) - q).max() == pytest.approx(r.residual_m, abs=1e-15)
        assert r.iterations <= 3
        if had and s.last_factorizations == 0:
            chord_only += 1
        prev = r.pose
    # The stored factorization is actually reused (solves with no refactorization).
    assert chord_only > 0


def test_stateful_solver_far_jump_and_bad_input_recover():
    s = ForwardKinematicsSolver(G)
    X = G.neutral_pose + [0.01, 0, 0, 0, 0, 0.01]
    assert s.solve(inverse_kinematics(G, X), G.neutral_pose).success
    assert s.has_factorization
    # A jump far outside the reuse radius: the stale factorization is not used.
    Y = np.array([0.1, -0.1, 1.7, 0.1, -0.1, 0.1])
    r = s.solve(inverse_kinematics(G, Y), X)
    assert r.success and np.abs(r.pose - Y).max() <= 1e-9
    # Failures are explicit and drop the state; the next good solve works.
    bad = s.solve([math.nan] * 6, Y)
    assert not bad.success and "non-finite" in bad.message and not s.has_factorization
    bad = s.solve(inverse_kinematics(G, Y), [0, 0, math.inf, 0, 0, 0])
    assert not bad.success and "non-finite initial guess" in bad.message
    r = s.solve(inverse_kinematics(G, Y), Y + 1e-4)
    assert r.success and np.abs(r.pose - Y).max() <= 1e-9
    with pytest.raises(ValueError):
        ForwardKinematicsSolver(G, tol_m=0.0)
    with pytest.raises(ValueError):
        s.solve(np.ones(5), Y)


def test_stale_factorization_chord_steps_are_guarded():
    # Force chord steps with a factorization from a distant pose (its pose row moved to
    # the guess, bypassing the reuse radius): undone when they do not contract, so the
    # result stays correct.
    poses = sample_reachable_poses(G, 60, np.random.default_rng(11))
    far = G.neutral_pose + [0.12, -0.12, 0.1, 0.15, -0.15, 0.15]
    A, B, q_min, q_max = G._kernel
    W = np.empty((_k.FK_WORK_ROWS, 6))
    _k.fk_workspace(A, B, q_min, q_max, 1e-12, 30, W)
    X = np.empty(6)
    status, _, _ = _k.fk_solve(inverse_kinematics(G, far), far + 1e-3, X, W)
    assert status == _k.FK_CONVERGED and W[_k.W_STATE, 0] == 1.0
    stale = W.copy()
    stale[_k.W_XLU] = G.neutral_pose
    for Y in poses:
        q = inverse_kinematics(G, Y)
        W[:] = stale
        status, it, res = _k.fk_solve(q, G.neutral_pose.copy(), X, W)
        assert status == _k.FK_CONVERGED, status
        assert W[_k.W_STATE, 2] >= 1  # the stale chord steps were replaced by Newton steps
        assert np.abs(X - Y).max() <= 1e-9
        assert np.abs(inverse_kinematics(G, X) - q).max() <= 1e-12 and res <= 1e-12


def test_warm_start_uses_at_most_one_refactorization_on_smooth_motion():
    # Along the paper trajectory from the previous pose, a chord step is predicted to
    # finish after the first Newton step: 2 updates, mostly Newton + chord.
    T = _traj(1.0)
    its = [forward_kinematics(G, inverse_kinematics(G, X), P).iterations for P, X in zip(T[:-1], T[1:])]
    assert max(its) <= 3 and np.mean(its) <= 2.1


def test_overflowing_but_finite_guess_fails_explicitly():
    q = inverse_kinematics(G, G.neutral_pose)
    r = forward_kinematics(G, q, [1e308, 1e308, 1.6, 0, 0, 0])
    assert not r.success and "plausible pose region" in r.message


def test_kernel_signature_refuses_other_types_and_wrappers_convert():
    # The FK kernels have one explicit signature: other array types are refused, not
    # compiled; the public functions convert them (and check the shapes).
    q = inverse_kinematics(G, G.neutral_pose)
    X = np.empty(6)
    W = np.zeros((_k.FK_WORK_ROWS, 6))
    if not kin.JIT_DISABLED:
        with pytest.raises(TypeError):
            _k.fk_solve(q.tolist(), G.neutral_pose.copy(), X, W)
    assert _k.fk_solve(q[:5].copy(), G.neutral_pose.copy(), X, W)[0] == _k.FK_BAD_SHAPE
    s = ForwardKinematicsSolver(G)
    for args in ((q.tolist(), G.neutral_pose), (q.astype(np.float32), list(G.neutral_pose)),
                 (np.repeat(q, 2)[::2], G.neutral_pose)):
        for r in (s.solve(*args), forward_kinematics(G, *args)):
            assert r.success and np.abs(r.pose - G.neutral_pose).max() <= 1e-9
    for bad in (np.ones(5), np.ones((6, 1)), [1.7] * 7):
        with pytest.raises(ValueError, match="shape"):
            s.solve(bad, G.neutral_pose)
        with pytest.raises(ValueError, match="shape"):
            forward_kinematics(G, bad, G.neutral_pose)
