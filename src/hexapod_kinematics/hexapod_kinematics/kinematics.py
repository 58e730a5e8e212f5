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

Implementation: the math is the compiled kernels of :mod:`hexapod_kinematics.kernels`
(``leg_lengths``, ``leg_vectors``, ``leg_kinematics``, ``rotation``,
``fk_solve``). The functions here validate their arguments (the kernels do
not check shapes), take the joint arrays packed once on the :class:`Geometry`
(``Geometry._kernel``), allocate the outputs and call the kernel; forward kinematics
turns the kernel's status code into an :class:`FKResult` with a message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import kernels as _k
from .geometry import Geometry
from .jit import JIT_DISABLED

__all__ = [
    "rotation_matrix",
    "quaternion_from_rotation",
    "angular_velocity_matrix",
    "inverse_kinematics",
    "leg_vectors",
    "leg_jacobian",
    "force_jacobian",
    "stroke_positions",
    "is_reachable",
    "FKResult",
    "forward_kinematics",
    "ForwardKinematicsSolver",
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
    R = np.empty((3, 3))
    _k.rotation(px, py, pz, R)
    return R


def quaternion_from_rotation(R) -> tuple[float, float, float, float]:
    """Unit quaternion ``(x, y, z, w)`` of a rotation matrix (Shepperd's method).

    Parameters
    ----------
    R : array_like, shape (3, 3)
        A rotation matrix, e.g. :func:`rotation_matrix` (platform -> base).

    Returns
    -------
    q : tuple of 4 float
        ``(x, y, z, w)`` (geometry_msgs order); ``w > 0`` when the trace is positive
        (q and -q are the same rotation).  Near 180 deg, where the trace form would
        divide by ~0, it starts from the largest diagonal element instead.
    """
    R = np.asarray(R, dtype=float)
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0.0:
        s = 2.0 * math.sqrt(1.0 + t)
        return ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s)
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
    q = [0.0, 0.0, 0.0]
    q[i] = 0.25 * s
    q[j] = (R[j, i] + R[i, j]) / s
    q[k] = (R[k, i] + R[i, k]) / s
    return (q[0], q[1], q[2], (R[k, j] - R[j, k]) / s)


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


_ndarray = np.ndarray
_F64 = np.dtype(np.float64)


def _f64(v) -> np.ndarray:
    """``v`` as the one array type the kernels are compiled for: float64, C-contiguous,
    writable (passed through if it already is, else copied), so no call compiles or
    loads another specialization."""
    if type(v) is _ndarray and v.dtype is _F64 and v.flags.carray:
        return v
    return np.array(v, dtype=np.float64)


def _vec6(v, name: str = "pose X") -> np.ndarray:
    # The kernels index six entries unchecked: the shape is checked here.
    a = _f64(v)
    if a.shape != (6,):
        raise ValueError(f"{name} must have shape (6,), got {a.shape}")
    return a


# X' = 0 for leg_kinematics when only J is wanted (the kernel never writes it; left
# writable so every call uses the kernels' one specialization).
_ZERO6 = np.zeros(6)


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
    X = _vec6(X)
    A, B = geom._kernel[:2]
    L = np.empty((6, 3))
    _k.leg_vectors(A, B, X, L)
    return L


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
    X = _vec6(X)
    A, B = geom._kernel[:2]
    q = np.empty(6)
    _k.leg_lengths(A, B, X, q)
    return q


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
    X = _vec6(X)
    A, B = geom._kernel[:2]
    q, qd, qdd, J = np.empty(6), np.empty(6), np.empty(6), np.empty((6, 6))
    _k.leg_kinematics(A, B, X, _ZERO6, q, qd, J, qdd)
    return J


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
    X = _vec6(X)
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
        Last iterate (m, rad). Meaningful only if ``success``; NaN-filled when the
        failure makes the iterate worthless (non-finite input).
    success : bool
        True iff ``max |IK(pose) - q| <= tol_m`` was reached with a sound Jacobian.
    iterations : int
        Updates performed (Newton and chord steps).
    residual_m : float
        ``max |IK(pose) - q|`` at ``pose`` (m); ``inf`` if not evaluated there.
    message : str
        Human-readable reason, always set.
    """

    pose: np.ndarray
    success: bool
    iterations: int
    residual_m: float
    message: str


_new_object = object.__new__


def _result(pose, success: bool, it: int, res: float, msg: str) -> FKResult:
    # Same object as FKResult(...), built without the frozen dataclass's five
    # object.__setattr__ calls (a sizeable part of a solve at this speed). Fields are
    # the class's own (test_fast_result_constructor_matches_dataclass guards the list).
    r = _new_object(FKResult)
    d = r.__dict__
    d["pose"] = pose
    d["success"] = success
    d["iterations"] = it
    d["residual_m"] = res
    d["message"] = msg
    return r


_FK_MESSAGES = {
    _k.FK_LEFT_REGION: "iterate left the plausible pose region (z > 0, |psi_y| < 89 deg, |psi_x| < pi, "
                       "|psi_z| < 2 pi, |x|, |y| < 100 m)",
    _k.FK_SINGULAR: "singular Jacobian (exact zero pivot)",
    _k.FK_NEAR_SINGULAR: "near-singular Jacobian (LU pivot ratio of J below 1e-7: pose not determined by q)",
    _k.FK_Q_NONFINITE: "non-finite leg lengths q",
    _k.FK_GUESS_NONFINITE: "non-finite initial guess X_guess",
}


def _fk_message(status: int, q, X_guess, res: float, tol_m: float, max_iter: int, q_min: float,
                q_max: float) -> str:
    if status == _k.FK_BAD_SHAPE:
        _bad_shape(q, X_guess)
    if status == _k.FK_MAX_ITER:
        return f"no convergence in {max_iter} iterations (residual {res:.3e} m > tol {tol_m:.1e} m)"
    if status == _k.FK_Q_RANGE:
        return (f"leg lengths outside the plausible range ({q_min:.4f}, {q_max:.4f}] m: "
                f"min {q.min():.6g}, max {q.max():.6g}")
    return _FK_MESSAGES[status]


def _check_tol(tol_m) -> float:
    if not 0.0 < tol_m < math.inf:
        raise ValueError(f"tol_m must be finite and > 0, got {tol_m!r}")
    return float(tol_m)


def _bad_shape(q, X_guess):
    raise ValueError(f"q and X_guess must have shape (6,), got {np.shape(q)}, {np.shape(X_guess)}")


def _vec6_pair(q, X_guess):
    q, X_guess = _f64(q), _f64(X_guess)
    if q.shape != (6,) or X_guess.shape != (6,):
        _bad_shape(q, X_guess)
    return q, X_guess


def forward_kinematics(geom: Geometry, q, X_guess, tol_m: float = 1e-12, max_iter: int = 20) -> FKResult:
    """Pose from leg lengths by Newton-Raphson (with chord steps) from a warm start.

    Solves ``IK(X) = q`` with the analytic Jacobian. The first step is a Newton step
    ``X <- X - J(X)^-1 (IK(X) - q)`` (LU with partial pivoting); a later step reuses
    the last factorization of ``J`` (a chord step) when the last contraction ratio
    predicts it will reach the tolerance, and is a Newton step otherwise; a chord step
    that increases the residual is undone. Converged when ``max_i |IK_i(X) - q_i| <=
    tol_m``, evaluated afresh at the returned pose. Every failure is explicit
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
        Maximum updates (Newton plus chord steps).

    Returns
    -------
    FKResult
        Failure cases: non-finite ``q``/``X_guess``; ``q`` outside the plausible range
        ``(max(0, q0 - L), q0 + 2 L]`` (one stroke of slack either side of the
        mechanical range, to tolerate sensor offsets); singular or near-singular
        Jacobian (LU pivot ratio below 1e-7, also checked at the solution); iterate
        below the base (``z <= 0``), near gimbal lock or absurdly far; no convergence
        within ``max_iter``.

    Raises
    ------
    ValueError
        On a wrong shape of ``q`` or ``X_guess``, or ``tol_m`` not finite and > 0.

    See Also
    --------
    ForwardKinematicsSolver : the same solver keeping its factorization between
        calls (chord steps from the first one), for a sequence of nearby solves.
    """
    if not 0.0 < tol_m < math.inf:
        _check_tol(tol_m)
    A, B, q_min, q_max = geom._kernel
    X = np.empty(6)
    tol_m, max_iter = float(tol_m), int(max_iter)
    try:
        if JIT_DISABLED:
            raise TypeError
        status, it, res = _k.forward_kinematics(A, B, q, X_guess, q_min, q_max, tol_m, max_iter, X)
    except TypeError:
        # not float64 C-contiguous writable 1-D arrays (the kernel's signature): convert
        q, X_guess = _vec6_pair(q, X_guess)
        status, it, res = _k.forward_kinematics(A, B, q, X_guess, q_min, q_max, tol_m, max_iter, X)
    if status == 0:
        return _result(X, True, it, res, "converged")
    return _result(X, False, it, res, _fk_message(status, q, X_guess, res, tol_m, max_iter, q_min, q_max))


class ForwardKinematicsSolver:
    """Forward kinematics for a sequence of nearby solves (e.g. 500 Hz estimation).

    Same results contract as :func:`forward_kinematics` (same convergence test on a
    freshly evaluated residual, same failures), but the last LU factorization of the
    Jacobian is kept between calls in a workspace array the kernel updates: when the
    warm start is within 0.02 (m or rad) of the pose it was computed at, even the first
    step is a chord step, so a solve along a smooth trajectory often needs no
    factorization at all. The step choice and safeguards are those of
    :func:`forward_kinematics`; a failed solve drops the stored factorization.

    Parameters
    ----------
    geom : Geometry
    tol_m : float
        Residual tolerance on leg lengths (m), as in :func:`forward_kinematics`.
    max_iter : int
        Maximum updates per solve (Newton plus chord steps), >= 0.

    Notes
    -----
    Not thread-safe: use one instance per thread.
    """

    def __init__(self, geom: Geometry, tol_m: float = 1e-12, max_iter: int = 20):
        self.tol_m = _check_tol(tol_m)
        if int(max_iter) < 0:
            raise ValueError(f"max_iter must be >= 0, got {max_iter!r}")
        self.geom = geom
        self.max_iter = int(max_iter)
        A, B, q_min, q_max = geom._kernel
        self._q_range = (q_min, q_max)
        # The kernel's workspace: joints and settings, then the stored factorization.
        self._work = np.empty((_k.FK_WORK_ROWS, 6))
        _k.fk_workspace(A, B, q_min, q_max, self.tol_m, self.max_iter, self._work)

    def reset(self) -> None:
        """Forget the stored factorization (the next solve starts with a Newton step)."""
        self._work[_k.W_STATE] = 0.0

    @property
    def has_factorization(self) -> bool:
        """True if a factorization is stored for the next solve."""
        return bool(self._work[_k.W_STATE, 0] != 0.0)

    @property
    def last_factorizations(self) -> int:
        """Jacobian factorizations made by the last solve (0: chord steps only)."""
        return int(self._work[_k.W_STATE, 2])

    def solve(self, q, X_guess) -> FKResult:
        """Pose from leg lengths ``q`` (m, (6,)), warm-started at ``X_guess`` (m, rad, (6,))."""
        X = np.empty(6)
        try:
            if JIT_DISABLED:
                raise TypeError
            status, it, res = _k.fk_solve(q, X_guess, X, self._work)
        except TypeError:
            # not float64 C-contiguous writable 1-D arrays (the kernel's signature): convert
            q, X_guess = _vec6_pair(q, X_guess)
            status, it, res = _k.fk_solve(q, X_guess, X, self._work)
        if status == 0:
            return _result(X, True, it, res, "converged")
        return _result(X, False, it, res,
                       _fk_message(status, q, X_guess, res, self.tol_m, self.max_iter, *self._q_range))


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
