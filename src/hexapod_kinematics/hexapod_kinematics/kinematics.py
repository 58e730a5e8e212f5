"""Inverse/forward kinematics and Jacobians of the 6-6 Stewart platform.

Conventions (binding, from ``docs/DESIGN.md``):

* SI units everywhere: metres, radians, seconds.
* Base frame ``{B}``: origin at the centre of the base joint circle, z up
  (gravity is ``-g e_z``).
* Platform frame ``{P}``: origin at the centre of the platform joint circle, which
  is also the platform's centre of mass.
* Pose ``X = [x, y, z, psi_x, psi_y, psi_z]``: position of ``{P}``'s origin in
  ``{B}`` and Z-Y-X Euler angles, ``R = Rz(psi_z) @ Ry(psi_y) @ Rx(psi_x)`` maps
  platform to base coordinates. Neutral pose ``X_n = [0, 0, 1.6, 0, 0, 0]``.
* ``X'`` is the time derivative of ``X`` (Euler-angle rates, *not* the angular
  velocity). The world angular velocity is ``omega = Q(psi) psi'`` with
  ``Q = [Rz Ry e_x, Rz e_y, e_z]`` (see :func:`angular_velocity_matrix`).
* Leg length ``q_i = |p + R b_i - a_i|`` (``a_i`` base joint in ``{B}``, ``b_i``
  platform joint in ``{P}``), ``q = q0 + x_L`` with ``x_L`` in ``[0, L]``.
* ``J(X)``: ``q' = J X'`` (6x6). Force Jacobian ``J_f = J`` in these coordinates:
  by virtual work the generalized force of the leg forces ``F`` (push positive,
  along the leg from base to platform) is ``J_f^T F``.

The Euler parametrisation is singular at ``|psi_y| = pi/2`` (gimbal lock); the
workspace of this machine is a few degrees, so this never matters in practice, but
:func:`forward_kinematics` refuses poses near it rather than returning garbage.

Performance notes: :func:`forward_kinematics` runs at 500 Hz. At six legs the cost is
interpreter overhead, not arithmetic, so its Newton loop works on Python floats
(``math`` trig and scalar products; each numpy call has a ~1 us fixed cost that
would dominate), solves the 6x6 system with LAPACK ``dgesv`` called directly
(about 4x cheaper than ``numpy.linalg.solve``, which goes through the gufunc
machinery), and forms the Newton matrix from the leg lines' Plucker coordinates
in world angular coordinates (fewer flops than forming ``J``; the same step).
Python code generation with the joints as literals was tried and was not faster.
numpy's solver (with an SVD condition check) is the fallback if SciPy is absent.
The vectorized :func:`inverse_kinematics` / :func:`leg_jacobian` are the reference
the tests hold the loop to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import Geometry

try:  # pragma: no cover - exercised implicitly
    from scipy.linalg.lapack import dgesv as _dgesv
except Exception:  # pragma: no cover
    _dgesv = None

__all__ = [
    "rotation_matrix",
    "angular_velocity_matrix",
    "inverse_kinematics",
    "leg_vectors",
    "leg_jacobian",
    "force_jacobian",
    "stroke_positions",
    "is_reachable",
    "FKResult",
    "forward_kinematics",
    "sample_reachable_poses",
]


def rotation_matrix(angles) -> np.ndarray:
    """Rotation ``R = Rz(psi_z) @ Ry(psi_y) @ Rx(psi_x)`` (platform -> base).

    Parameters
    ----------
    angles : array_like, shape (3,)
        ``[psi_x, psi_y, psi_z]`` in rad.

    Returns
    -------
    R : ndarray, shape (3, 3)
    """
    px, py, pz = (float(v) for v in np.asarray(angles, dtype=float).reshape(3))
    return np.array(_rot_tuple(px, py, pz)).reshape(3, 3)


def _rot_tuple(px: float, py: float, pz: float):
    cx, sx = math.cos(px), math.sin(px)
    cy, sy = math.cos(py), math.sin(py)
    cz, sz = math.cos(pz), math.sin(pz)
    return (
        cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx,
        sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx,
        -sy, cy * sx, cy * cx,
    )


def angular_velocity_matrix(angles) -> np.ndarray:
    """``Q(psi)`` with world angular velocity ``omega = Q psi'``.

    Parameters
    ----------
    angles : array_like, shape (3,)
        ``[psi_x, psi_y, psi_z]`` in rad.

    Returns
    -------
    Q : ndarray, shape (3, 3)
        Columns ``Rz Ry e_x``, ``Rz e_y``, ``e_z``. Singular at ``cos(psi_y) = 0``.
    """
    _, py, pz = (float(v) for v in np.asarray(angles, dtype=float).reshape(3))
    cy, sy = math.cos(py), math.sin(py)
    cz, sz = math.cos(pz), math.sin(pz)
    return np.array([[cy * cz, -sz, 0.0], [cy * sz, cz, 0.0], [-sy, 0.0, 1.0]])


def _pose(X) -> np.ndarray:
    X = np.asarray(X, dtype=float)
    if X.shape != (6,):
        raise ValueError(f"pose X must have shape (6,), got {X.shape}")
    return X


def _legs_T(geom: Geometry, X: np.ndarray):
    """Leg vectors (3, 6), ``R b`` (3, 6), psi_y and psi_z (for ``Q``) at pose X."""
    x, y, z, px, py, pz = X.tolist()
    R = np.array(_rot_tuple(px, py, pz)).reshape(3, 3)
    Rb = R @ geom.platform_joints_m.T
    l = Rb - geom.base_joints_m.T
    l[0] += x
    l[1] += y
    l[2] += z
    return l, Rb, py, pz


def leg_vectors(geom: Geometry, X) -> np.ndarray:
    """Leg vectors ``l_i = p + R b_i - a_i`` in ``{B}``.

    Parameters
    ----------
    geom : Geometry
    X : array_like, shape (6,)
        Pose (m, rad).

    Returns
    -------
    l : ndarray, shape (6, 3)
        One row per leg (m), pointing from base joint to platform joint.
    """
    l, _, _, _ = _legs_T(geom, _pose(X))
    return l.T.copy()


def inverse_kinematics(geom: Geometry, X) -> np.ndarray:
    """Leg lengths ``q_i = |p + R b_i - a_i|``.

    Parameters
    ----------
    geom : Geometry
    X : array_like, shape (6,)
        Pose ``[x, y, z, psi_x, psi_y, psi_z]`` (m, rad).

    Returns
    -------
    q : ndarray, shape (6,)
        Joint-to-joint leg lengths (m).
    """
    l, _, _, _ = _legs_T(geom, _pose(X))
    return np.sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2])


def _jac_from(l: np.ndarray, Rb: np.ndarray, q: np.ndarray, py: float, pz: float, out: np.ndarray) -> np.ndarray:
    # q_i' = n_i . (p' + omega x R b_i) = n_i . p' + (R b_i x n_i) . Q psi'
    n = l / q
    c0 = Rb[1] * n[2] - Rb[2] * n[1]
    c1 = Rb[2] * n[0] - Rb[0] * n[2]
    c2 = Rb[0] * n[1] - Rb[1] * n[0]
    cy, sy = math.cos(py), math.sin(py)
    cz, sz = math.cos(pz), math.sin(pz)
    out[:, 0] = n[0]
    out[:, 1] = n[1]
    out[:, 2] = n[2]
    out[:, 3] = (cy * cz) * c0 + (cy * sz) * c1 - sy * c2
    out[:, 4] = cz * c1 - sz * c0
    out[:, 5] = c2
    return out


def leg_jacobian(geom: Geometry, X) -> np.ndarray:
    """Jacobian ``J`` with ``q' = J X'`` (``X'`` = Euler-angle rates).

    Parameters
    ----------
    geom : Geometry
    X : array_like, shape (6,)
        Pose (m, rad).

    Returns
    -------
    J : ndarray, shape (6, 6)
        Row ``i`` is ``[n_i^T, (R b_i x n_i)^T Q(psi)]`` with ``n_i`` the unit leg
        vector; columns 0-2 dimensionless, 3-5 in m/rad.
    """
    l, Rb, py, pz = _legs_T(geom, _pose(X))
    q = np.sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2])
    return _jac_from(l, Rb, q, py, pz, np.empty((6, 6)))


def force_jacobian(geom: Geometry, X) -> np.ndarray:
    """Force Jacobian ``J_f`` (equal to :func:`leg_jacobian` in these coordinates).

    The generalized force (in the ``X`` coordinates, N and N m/rad) produced by leg
    forces ``F`` (N, push positive) is ``J_f.T @ F``.

    Parameters
    ----------
    geom : Geometry
    X : array_like, shape (6,)

    Returns
    -------
    J_f : ndarray, shape (6, 6)
    """
    return leg_jacobian(geom, X)


def stroke_positions(geom: Geometry, q) -> np.ndarray:
    """Piston displacements ``x_L = q - q0`` (m), shape (6,)."""
    return np.asarray(q, dtype=float) - geom.q0_m


def is_reachable(geom: Geometry, X, margin_m: float = 0.0) -> bool:
    """True if every leg of pose X is inside ``[margin_m, L - margin_m]`` of stroke.

    Parameters
    ----------
    geom : Geometry
    X : array_like, shape (6,)
        Pose (m, rad).
    margin_m : float
        Clearance kept from both stroke ends (m), >= 0.

    Returns
    -------
    bool
        False also for a non-finite pose.
    """
    X = _pose(X)
    if not np.all(np.isfinite(X)):
        return False
    xl = inverse_kinematics(geom, X) - geom.q0_m
    return bool(np.all(xl >= margin_m) and np.all(xl <= geom.stroke_m - margin_m))


@dataclass(frozen=True)
class FKResult:
    """Outcome of :func:`forward_kinematics`.

    Attributes
    ----------
    pose : ndarray, shape (6,)
        Last Newton iterate (m, rad). Meaningful only if ``success``; NaN-filled when
        the failure makes the iterate worthless (non-finite input).
    success : bool
        True iff ``max |IK(pose) - q| <= tol_m`` was reached with a sound Jacobian.
    iterations : int
        Newton updates performed.
    residual_m : float
        ``max |IK(pose) - q|`` at ``pose`` (m); ``inf`` if not evaluated.
    message : str
        Human-readable reason, always set.
    """

    pose: np.ndarray
    success: bool
    iterations: int
    residual_m: float
    message: str


# Reciprocal LU pivot ratio (a cheap, free by-product of dgesv; roughly 1/cond(J))
# below which the Jacobian is treated as singular. Near a singularity the leg lengths
# stop determining the pose: double-precision lengths (~1e-16 relative) pin it only to
# ~cond * 1e-16, so beyond cond ~1e7 the 1e-9 accuracy this module promises is gone
# and several distinct poses fit the lengths to rounding (seen in tests at cond 1e5-1e7).
_PIVOT_RATIO_MIN = 1e-7
# |psi_y| beyond this is within ~1 deg of gimbal lock and far outside the workspace.
_PSI_Y_MAX = math.radians(89.0)
_NAN6 = (math.nan,) * 6


def _fail(pose, it, res, msg) -> FKResult:
    return FKResult(np.array(pose, dtype=float), False, int(it), float(res), msg)


def forward_kinematics(
    geom: Geometry,
    q,
    X_guess,
    tol_m: float = 1e-12,
    max_iter: int = 20,
) -> FKResult:
    """Pose from leg lengths by Newton-Raphson with a warm start.

    Solves ``IK(X) = q`` with the analytic Jacobian: ``X <- X - J(X)^-1 (IK(X) - q)``.
    Converged when ``max_i |IK_i(X) - q_i| <= tol_m``. Every failure is explicit
    (``success=False`` with a message), never a silently wrong pose.

    Parameters
    ----------
    geom : Geometry
    q : array_like, shape (6,)
        Measured leg lengths (m).
    X_guess : array_like, shape (6,)
        Warm start (m, rad), typically the previous solution.
    tol_m : float
        Residual tolerance on leg lengths (m). Values below ~1e-15 m are below
        double-precision resolution of ~2 m legs and will not converge.
    max_iter : int
        Maximum Newton updates.

    Returns
    -------
    FKResult
        Failure cases: non-finite ``q``/``X_guess``; ``q`` outside the plausible range
        ``(0, q0 + 2 L]`` and ``>= q0 - L`` (one stroke of slack either side of the
        mechanical range, to tolerate sensor offsets); singular or near-singular
        Jacobian; iterate non-finite, below the base (``z <= 0``) or near gimbal lock;
        no convergence within ``max_iter``.
    """
    q = np.asarray(q, dtype=float)
    Xg = np.asarray(X_guess, dtype=float)
    if q.shape != (6,) or Xg.shape != (6,):
        raise ValueError(f"q and X_guess must have shape (6,), got {q.shape}, {Xg.shape}")
    if not (math.isfinite(tol_m) and tol_m > 0.0):
        raise ValueError(f"tol_m must be finite and > 0, got {tol_m!r}")
    # Validation on Python floats: numpy reductions cost ~2 us each at this size.
    ql = q.tolist()
    xg = Xg.tolist()
    isfinite = math.isfinite
    if not all(map(isfinite, ql)):
        return _fail(_NAN6, 0, math.inf, "non-finite leg lengths q")
    if not all(map(isfinite, xg)):
        return _fail(_NAN6, 0, math.inf, "non-finite initial guess X_guess")
    qmin = max(geom.q0_m - geom.stroke_m, 0.0)
    qmax = geom.q0_m + 2.0 * geom.stroke_m
    qlo = min(ql)
    qhi = max(ql)
    if qlo <= qmin or qhi > qmax:
        return _fail(
            xg, 0, math.inf,
            f"leg lengths outside the plausible range ({qmin:.4f}, {qmax:.4f}] m: "
            f"min {qlo:.6g}, max {qhi:.6g}",
        )
    legs = geom._fk_legs
    x, y, z, px, py, pz = xg
    cos, sin, sqrt = math.cos, math.sin, math.sqrt
    array = np.array
    it = 0
    res = math.inf
    lu = None
    while True:
        if not (z > 0.0 and -_PSI_Y_MAX < py < _PSI_Y_MAX and -math.pi < px < math.pi
                and -2.0 * math.pi < pz < 2.0 * math.pi):
            return _fail((x, y, z, px, py, pz), it, res, _fk_message(1, lu, max_iter, res, tol_m))
        # Scalar code on purpose: 6 legs x ~30 flops cost less in Python floats than
        # the ~1 us fixed cost of each of the ~15 numpy calls they replace.
        cx = cos(px)
        sx = sin(px)
        cy = cos(py)
        sy = sin(py)
        cz = cos(pz)
        sz = sin(pz)
        # Only the first two columns of R: the joint rings are planar (b_z = a_z = 0).
        r00 = cz * cy
        r01 = cz * sy * sx - sz * cx
        r10 = sz * cy
        r11 = sz * sy * sx + cz * cx
        r20 = -sy
        r21 = cy * sx
        legs_now = []
        res = 0.0
        for (ax, ay, bx, by), qi in zip(legs, ql):
            u0 = r00 * bx + r01 * by
            u1 = r10 * bx + r11 * by
            u2 = r20 * bx + r21 * by
            l0 = u0 + x - ax
            l1 = u1 + y - ay
            l2 = u2 + z
            L = sqrt(l0 * l0 + l1 * l1 + l2 * l2)
            e = L - qi
            if abs(e) > res:
                res = abs(e)
            elif e != e:
                res = math.nan
            legs_now.append((l0, l1, l2, u0, u1, u2, L, e))
        if res <= tol_m:
            # Conditioning matters at the solution; the last factorization was made
            # within one tiny Newton step of it.
            if lu is not None and _near_singular(lu):
                return _fail((x, y, z, px, py, pz), it, res, _fk_message(5, lu, max_iter, res, tol_m))
            return FKResult(array((x, y, z, px, py, pz)), True, it, res, "converged")
        if not res < math.inf:
            return _fail((x, y, z, px, py, pz), it, res, _fk_message(2, lu, max_iter, res, tol_m))
        if it >= max_iter:
            return _fail((x, y, z, px, py, pz), it, res, _fk_message(3, lu, max_iter, res, tol_m))
        # K (row-major, flat): row i = L_i J_i diag(I, Q^-1) = [l_i, u_i x l_i], the
        # Plucker coordinates of leg line i; rhs_i = L_i e_i. Solving K [dp; dw] = rhs
        # in world angular coordinates and mapping dpsi = Q^-1 dw is the Newton step
        # J dX = e with fewer flops per leg than forming J itself.
        K = []
        rhs = []
        for l0, l1, l2, u0, u1, u2, L, e in legs_now:
            K += (l0, l1, l2, u1 * l2 - u2 * l1, u2 * l0 - u0 * l2, u0 * l1 - u1 * l0)
            rhs.append(e * L)
        # A flat list converts faster than nested ones; dgesv makes its own Fortran copy.
        lu, _, step, info = _solve(array(K).reshape(6, 6), array(rhs))
        if info != 0:
            return _fail((x, y, z, px, py, pz), it, res, _fk_message(4, lu, max_iter, res, tol_m))
        s0, s1, s2, w0, w1, w2 = step.tolist()
        # dpsi = Q^-1 dw with Q = [[cy cz, -sz, 0], [cy sz, cz, 0], [-sy, 0, 1]].
        t = (cz * w0 + sz * w1) / cy
        x -= s0
        y -= s1
        z -= s2
        px -= t
        py -= cz * w1 - sz * w0
        pz -= w2 + sy * t
        it += 1


_FK_MESSAGES = {
    1: "iterate left the plausible pose region (z > 0, |psi_y| < 89 deg, |psi_x| < pi, |psi_z| < 2 pi)",
    2: "non-finite residual",
    4: "singular Jacobian (exact zero pivot)",
    5: "near-singular Jacobian (LU pivot ratio of the leg-line matrix below 1e-7: "
       "pose not determined by q)",
}


def _fk_message(status: int, lu, max_iter: int, res: float, tol_m: float) -> str:
    # A failure right after a near-singular factorization is reported as such: that
    # is the root cause (the step was meaningless), whatever symptom followed.
    if status in (1, 2, 3) and lu is not None and _near_singular(lu):
        status = 5
    if status == 3:
        return f"no convergence in {max_iter} iterations (residual {res:.3e} m > tol {tol_m:.1e} m)"
    return _FK_MESSAGES[status]


def _near_singular(lu) -> bool:
    # On the hot path (every successful solve): Python min/max over 6 floats is ~4x
    # cheaper than numpy's abs + two reductions.
    d = [abs(v) for v in lu.diagonal().tolist()]
    return min(d) < _PIVOT_RATIO_MIN * max(d)


def _solve_fallback(A, b):  # pragma: no cover - only without SciPy
    # Same contract as LAPACK dgesv's (lu, piv, x, info); the "pivots" returned are
    # the singular values, so the pivot-ratio test becomes the exact 1/cond test.
    sv = np.linalg.svd(A, compute_uv=False)
    if sv[-1] == 0.0:
        return np.diag(sv), None, None, 1
    return np.diag(sv), None, np.linalg.solve(A, b), 0


_solve = _dgesv if _dgesv is not None else _solve_fallback


def sample_reachable_poses(
    geom: Geometry,
    n: int,
    rng: np.random.Generator,
    max_translation_m: float = 0.15,
    max_heave_m: float = 0.15,
    max_angle_rad: float = math.radians(10.0),
    margin_m: float = 0.0,
) -> np.ndarray:
    """Uniform random poses in a box around neutral, kept if inside the stroke.

    Parameters
    ----------
    geom : Geometry
    n : int
        Number of poses wanted.
    rng : numpy.random.Generator
        Source of randomness (pass a seeded one for reproducibility).
    max_translation_m, max_heave_m, max_angle_rad : float
        Half-widths of the box in x/y (m), z about the neutral height (m) and
        each Euler angle (rad).
    margin_m : float
        Stroke clearance required by :func:`is_reachable` (m).

    Returns
    -------
    poses : ndarray, shape (n, 6)

    Raises
    ------
    RuntimeError
        If fewer than ``n`` poses are found after ``200 n`` draws (box mostly
        unreachable).
    """
    half = np.array([max_translation_m, max_translation_m, max_heave_m] + [max_angle_rad] * 3)
    out = []
    draws = 0
    while len(out) < n:
        if draws > 200 * max(n, 1):
            raise RuntimeError(f"only {len(out)} reachable poses in {draws} draws")
        X = geom.neutral_pose + rng.uniform(-1.0, 1.0, 6) * half
        draws += 1
        if is_reachable(geom, X, margin_m):
            out.append(X)
    return np.array(out).reshape(n, 6)
