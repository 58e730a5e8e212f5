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
interpreter overhead, not arithmetic, so the solver works on Python floats (``math``
trig and scalar products; each numpy call has a ~1 us fixed cost that would
dominate), with the six legs unrolled in code generated at import from per-leg
templates (``_FK_CORE_TEMPLATE``; the source is kept in ``_FK_CORE_SOURCE``). The
6x6 system is packed straight into a LAPACK-ready buffer (``struct.pack_into``) and
solved with ``dgesv`` called directly (about 4x cheaper than ``numpy.linalg.solve``);
it is formed from the leg lines' Plucker coordinates about the base origin (fewer
flops than forming ``J``; the same step). Chord steps reuse the last factorization
(``dgetrs``) when predicted to finish (see ``_fk_solve``), and
:class:`ForwardKinematicsSolver` carries it across solves. The convergence test is
always on the residual evaluated at the returned pose. numpy's solver (with an SVD
condition check) is the fallback if SciPy is absent. The vectorized
:func:`inverse_kinematics` / :func:`leg_jacobian` are the reference the tests hold
the solver to.
"""

from __future__ import annotations

import functools
import linecache
import math
import struct
from dataclasses import dataclass

import numpy as np

from .geometry import Geometry

try:  # pragma: no cover - exercised implicitly
    from scipy.linalg.lapack import dgesv as _dgesv, dgetrs as _dgetrs
except Exception:  # pragma: no cover
    _dgesv = _dgetrs = None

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


# Reciprocal LU pivot ratio (a cheap by-product of the factorization; roughly
# 1/cond(J)) below which the Jacobian is treated as singular. Near a singularity the
# leg lengths stop determining the pose: double-precision lengths (~1e-16 relative)
# pin it only to ~cond * 1e-16, so beyond cond ~1e7 the 1e-9 accuracy this module
# promises is gone and several distinct poses fit the lengths to rounding (seen in
# tests at cond 1e5-1e7).
_PIVOT_RATIO_MIN = 1e-7
# |psi_y| beyond this is within ~1 deg of gimbal lock and far outside the workspace.
_PSI_Y_MAX = math.radians(89.0)
# |x|, |y| beyond this cannot fit legs of a few metres; bounds the iterate (a NaN fails
# every comparison) so a non-finite residual cannot occur.
_XY_MAX_M = 100.0
# Step choice: a chord step (reusing the last LU factorization: one dgetrs, ~1/3 of
# the cost of building and factoring the matrix) is taken when it is predicted to
# finish, i.e. when the residual 2-norm after it, estimated as r_k * (r_k / r_{k-1})
# (the last contraction ratio, which is also the chord contraction rate in Newton's
# quadratic regime), is <= tol; otherwise a Newton step (new factorization at the
# current iterate). A chord step that increases the residual, or leaves the plausible
# pose region, is undone and replaced by a Newton step from where it started. The
# convergence test is always on the residual freshly evaluated at the iterate.
# The stateful solver reuses its stored factorization only for warm starts within
# this distance (max over the 6 pose coordinates, m or rad) of the pose it was
# computed at; farther away a fresh Newton step is cheaper than a poor chord step.
_CHORD_REUSE_MAX = 0.02
_NAN6 = (math.nan,) * 6


# The solver core is one function on Python floats, generated here from the per-leg
# templates below with the six legs unrolled: at six legs the cost is interpreter
# overhead, and unrolling removes the loop, tuple packing and subscripting (~2x
# faster per residual than a loop over legs). The generated source is kept in
# ``_FK_CORE_SOURCE`` (and registered with linecache, so tracebacks show it).
#
# Per iteration, with R = Rz Ry Rx (only its first two columns: the joint rings are
# planar, a_z = b_z = 0):
#   l_i = p + R b_i - a_i,  L_i = |l_i|,  e_i = L_i - q_i.
# Converged when every |e_i| <= tol. Otherwise a step on the linear system
#   K [dp; dw] = D e,   row i of K = [l_i, l_i x (p - a_i)] = [l_i, (R b_i) x l_i],
# the Plucker coordinates of leg line i (K = D J diag(I, Q^-1), D = diag(L)); the
# Euler step is dpsi = Q^-1 dw. This is J dX = e with fewer flops than forming J.
# The coordinates are taken about the base origin, [l_i, a_i x l_i] (a_i lies on the
# line; a_z = 0 makes a_i x l_i = (ay l2, -ax l2, ax l1 - ay l0), cheaper than
# l_i x (p - a_i)), which changes the unknowns to [v; dw] with v = dp + p x dw, so
# dp = v - p x dw. The sign of column 5 is flipped (ax l2), i.e. it solves for -dw_y.
# A Newton step factors K at the current iterate (LAPACK dgesv); a chord step reuses
# the stored factorization and its D (dgetrs).
_FK_LEG_RESIDUAL = """\
        l0_{i} = r00 * bx{i} + r01 * by{i} + x - ax{i}
        l1_{i} = r10 * bx{i} + r11 * by{i} + y - ay{i}
        l2_{i} = r20 * bx{i} + r21 * by{i} + z
        L{i} = hypot(l0_{i}, l1_{i}, l2_{i})
        e{i} = L{i} - q{i}
"""
_FK_LEG_K_COLUMNS = (
    "l0_{i}", "l1_{i}", "l2_{i}",
    # a_i x l_i with column 5 negated (see above)
    "ay{i} * l2_{i}", "ax{i} * l2_{i}", "ax{i} * l1_{i} - ay{i} * l0_{i}",
)
_FK_CORE_TEMPLATE = """\
{header}
    q = asarray(q, float)
    X_guess = asarray(X_guess, float)
    if q.shape != SHAPE6 or X_guess.shape != SHAPE6:
        bad_shape(q, X_guess)
    qs = q.tolist()
    x, y, z, px, py, pz = xg = X_guess.tolist()
    if not 0.0 < tol < INF:
        bad_tol(tol)
    # Validation on Python floats (numpy reductions cost ~2 us each at this size).
    qmax = geom.q0_m
    qmin = qmax - geom.stroke_m
    qmax += 2.0 * geom.stroke_m
    if qmin < 0.0:
        qmin = 0.0
    {q_names} = qs
    # Chained comparisons also reject NaN; the diagnosis runs only on failure. A sum
    # of finite values of this size is finite; the exact test runs only on failure.
    if not ({q_range}) or not isfinite(x + y + z + px + py + pz):
        return bad_input(qs, xg, qmin, qmax){ret}
    ({joints}) = geom._fk_legs
    if Ls is not None:
        {m_names} = Ls
    ntol = -tol
    tol2 = tol * tol
    it = 0
    newton = lu is None
    back = None  # iterate before the last chord step (None: last step was Newton)
    ss_prev = INF  # the first step is a chord step iff a factorization was given
    while True:
        if not (z > 0.0 and -PSI_Y_MAX < py < PSI_Y_MAX and -PI < px < PI
                and -TWO_PI < pz < TWO_PI and -XY_MAX < x < XY_MAX and -XY_MAX < y < XY_MAX):
            if back is None:
                return failed(1, (x, y, z, px, py, pz), it, INF, lu, max_iter, tol){ret}
            x, y, z, px, py, pz = back
            back = None
            newton = True
            continue
        cx = cos(px)
        sx = sin(px)
        cy = cos(py)
        sy = sin(py)
        cz = cos(pz)
        sz = sin(pz)
        r00 = cz * cy
        r01 = cz * sy * sx - sz * cx
        r10 = sz * cy
        r11 = sz * sy * sx + cz * cx
        r20 = -sy
        r21 = cy * sx
{residuals}
        if {converged}:
            res = max({abs_e})
            # Conditioning matters at the solution; the last factorization was made
            # within the chord-contraction region of it.
            if lu is not None and lu is not lu_checked and near_singular(lu):
                return failed(5, (x, y, z, px, py, pz), it, res, lu, max_iter, tol){ret}
            return result(array((x, y, z, px, py, pz)), True, it, res, "converged"){ret}
        ss = {sum_sq}
        if back is not None and ss > ss_prev:
            # The chord step made things worse: undo it, take a Newton step there.
            x, y, z, px, py, pz = back
            back = None
            newton = True
            continue
        # Chord iff predicted to finish: (r^2 / r_prev)^2 <= tol^2 (2-norms, ss = r^2).
        newton = lu is None or ss * ss > ss_prev * tol2
        if it >= max_iter:
            return failed(3, (x, y, z, px, py, pz), it, max({abs_e}), lu, max_iter, tol){ret}
        if newton:
            A = empty66()
            PACK36(A, 0, {k_columns})
            b = empty6(6)
            PACK6(b, 0, {rhs_newton})
            lu, piv, step, info = GESV(A.T, b, 1, 1)
            if info != 0:
                return failed(4, (x, y, z, px, py, pz), it, max({abs_e}), lu, max_iter, tol){ret}
            {m_names} = Ls = ({L_names})
            back = None
        else:
            b = empty6(6)
            PACK6(b, 0, {rhs_chord})
            step, info = GETRS(lu, piv, b, 0, 1)
            back = (x, y, z, px, py, pz)
        ss_prev = ss
        v0, v1, v2, w0, w1, w2 = step.tolist()
        w1 = -w1
        # dp = v - p x dw; dpsi = Q^-1 dw with Q = [[cy cz, -sz, 0], [cy sz, cz, 0], [-sy, 0, 1]].
        t = (cz * w0 + sz * w1) / cy
        d0 = v0 - y * w2 + z * w1
        d1 = v1 - z * w0 + x * w2
        z -= v2 - x * w1 + y * w0
        x -= d0
        y -= d1
        px -= t
        py -= cz * w1 - sz * w0
        pz -= w2 + sy * t
        it += 1
"""


# Two functions are generated from the template: the public stateless
# forward_kinematics (no factorization in or out, and one call layer less: ~1 us of a
# ~25 us solve), and _fk_solve, which takes and returns the factorization (for
# ForwardKinematicsSolver).
_FK_HEADERS = {
    "forward_kinematics": (
        "def forward_kinematics(geom, q, X_guess, tol_m=1e-12, max_iter=20):\n"
        "    tol = tol_m\n"
        "    lu = piv = Ls = lu_checked = None",
        "",
    ),
    "_fk_solve": (
        "def _fk_solve(geom, q, X_guess, tol, max_iter, lu, piv, Ls, lu_checked=None):\n"
        "    # lu, piv, Ls: a factorization to start with chord steps (or Nones);\n"
        "    # lu_checked: a factorization known not to be near-singular. Returns\n"
        "    # (FKResult, lu, piv, Ls), the factorization last used (or Nones).",
        ", lu, piv, Ls",
    ),
}


def _build_fk_core(name):
    r = range(6)
    header, ret = _FK_HEADERS[name]
    src = _FK_CORE_TEMPLATE.format(
        header=header,
        ret=ret,
        joints=", ".join(f"(ax{i}, ay{i}, bx{i}, by{i})" for i in r),
        q_names=", ".join(f"q{i}" for i in r),
        m_names=", ".join(f"m{i}" for i in r),
        L_names=", ".join(f"L{i}" for i in r),
        residuals="".join(_FK_LEG_RESIDUAL.format(i=i) for i in r),
        converged=" and ".join(f"ntol <= e{i} <= tol" for i in r),
        q_range=" and ".join(f"qmin < q{i} <= qmax" for i in r),
        abs_e=", ".join(f"e{i}, -e{i}" for i in r),
        sum_sq=" + ".join(f"e{i} * e{i}" for i in r),
        # Column-major, packed straight into a fresh C-ordered 6x6 buffer whose
        # transpose is K, Fortran-ordered (no conversion or copy on the way to LAPACK).
        k_columns=",\n                ".join(
            ", ".join(c.format(i=i) for i in r) for c in _FK_LEG_K_COLUMNS),
        rhs_newton=", ".join(f"e{i} * L{i}" for i in r),
        rhs_chord=", ".join(f"e{i} * m{i}" for i in r),
    )
    namespace = {
        "cos": math.cos, "sin": math.sin, "hypot": math.hypot, "INF": math.inf,
        "PSI_Y_MAX": _PSI_Y_MAX, "PI": math.pi, "TWO_PI": 2.0 * math.pi, "XY_MAX": _XY_MAX_M,
        "empty66": functools.partial(np.empty, (6, 6)), "empty6": np.empty,
        "PACK36": struct.Struct("36d").pack_into, "PACK6": struct.Struct("6d").pack_into,
        "GESV": _gesv, "GETRS": _getrs,
        "asarray": np.asarray, "array": np.array, "SHAPE6": (6,), "isfinite": math.isfinite,
        "bad_shape": _bad_shape, "bad_tol": _bad_tol, "bad_input": _bad_input,
        "failed": _failed, "result": _result, "near_singular": _near_singular,
    }
    filename = f"<hexapod_kinematics.{name}>"
    linecache.cache[filename] = (len(src), None, src.splitlines(True), filename)
    exec(compile(src, filename, "exec"), namespace)  # noqa: S102 - our own template
    fn = namespace[name]
    fn.__module__ = __name__
    return fn, src


def _gesv_fallback(A, b, *_):  # pragma: no cover - only without SciPy
    # dgesv's (lu, piv, x, info) contract; the "LU" kept is the matrix itself (its
    # singular values give the exact 1/cond test in _near_singular_fallback).
    A = np.array(A)
    sv = np.linalg.svd(A, compute_uv=False)
    if sv[-1] == 0.0:
        return A, None, None, 1
    return A, None, np.linalg.solve(A, np.asarray(b, dtype=float)), 0


def _getrs_fallback(lu, piv, b, *_):  # pragma: no cover - only without SciPy
    return np.linalg.solve(lu, np.asarray(b, dtype=float)), 0


# The 6 diagonal entries of a C-contiguous 6x6 float64 buffer (stride 7 doubles).
_unpack_diagonal = struct.Struct("d" + "48xd" * 5).unpack_from


def _near_singular_lapack(lu) -> bool:
    # lu is Fortran-ordered (LAPACK), so lu.T is C-contiguous with the same diagonal.
    # On Python floats: ~4x cheaper than numpy's abs + two reductions.
    d = sorted(map(abs, _unpack_diagonal(lu.T)))
    return d[0] < _PIVOT_RATIO_MIN * d[-1]


def _near_singular_fallback(lu) -> bool:  # pragma: no cover - only without SciPy
    sv = np.linalg.svd(lu, compute_uv=False)
    return sv[-1] < _PIVOT_RATIO_MIN * sv[0]


if _dgesv is not None:
    _gesv, _getrs, _near_singular = _dgesv, _dgetrs, _near_singular_lapack
else:  # pragma: no cover
    _gesv, _getrs, _near_singular = _gesv_fallback, _getrs_fallback, _near_singular_fallback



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
    # object.__setattr__ calls (~0.8 us of a ~15 us solve). Fields are the class's
    # own (test_fk_result_fast_constructor_matches_dataclass guards the list).
    r = _new_object(FKResult)
    d = r.__dict__
    d["pose"] = pose
    d["success"] = success
    d["iterations"] = it
    d["residual_m"] = res
    d["message"] = msg
    return r


def _fail(pose, it, res, msg) -> FKResult:
    return _result(np.array(pose, dtype=float), False, int(it), float(res), msg)


_FK_MESSAGES = {
    1: "iterate left the plausible pose region (z > 0, |psi_y| < 89 deg, |psi_x| < pi, "
       "|psi_z| < 2 pi, |x|, |y| < 100 m)",
    4: "singular Jacobian (exact zero pivot)",
    5: "near-singular Jacobian (LU pivot ratio of the leg-line matrix below 1e-7: "
       "pose not determined by q)",
}


def _fk_message(status: int, lu, max_iter: int, res: float, tol_m: float) -> str:
    # A failure right after a near-singular factorization is reported as such: that
    # is the root cause (the step was meaningless), whatever symptom followed.
    if status in (1, 3) and lu is not None and _near_singular(lu):
        status = 5
    if status == 3:
        return f"no convergence in {max_iter} iterations (residual {res:.3e} m > tol {tol_m:.1e} m)"
    return _FK_MESSAGES[status]


def _asarray6(v, name):
    a = np.asarray(v, dtype=float)
    if a.shape != (6,):
        raise ValueError(f"{name} must have shape (6,), got {a.shape}")
    return a.tolist()


def _bad_shape(q, X_guess):
    raise ValueError(f"q and X_guess must have shape (6,), got {q.shape}, {X_guess.shape}")


def _bad_tol(tol_m):
    raise ValueError(f"tol_m must be finite and > 0, got {tol_m!r}")


def _bad_input(ql, xg, qmin, qmax) -> FKResult:
    if not all(map(math.isfinite, ql)):
        return _fail(_NAN6, 0, math.inf, "non-finite leg lengths q")
    if not (qmin < min(ql) and max(ql) <= qmax):
        return _fail(
            xg, 0, math.inf,
            f"leg lengths outside the plausible range ({qmin:.4f}, {qmax:.4f}] m: "
            f"min {min(ql):.6g}, max {max(ql):.6g}",
        )
    if not all(map(math.isfinite, xg)):
        return _fail(_NAN6, 0, math.inf, "non-finite initial guess X_guess")
    return _fail(xg, 0, math.inf, _FK_MESSAGES[1])  # finite, but its sum overflows


def _failed(status, pose, it, res, lu, max_iter, tol_m) -> FKResult:
    return _fail(pose, it, res, _fk_message(status, lu, max_iter, res, tol_m))


_fk_solve, _FK_CORE_SOURCE = _build_fk_core("_fk_solve")




forward_kinematics, _ = _build_fk_core("forward_kinematics")
forward_kinematics.__doc__ = (
    """Pose from leg lengths by Newton-Raphson (with chord steps) from a warm start.

    Solves ``IK(X) = q`` with the analytic Jacobian. The first step is a Newton step
    ``X <- X - J(X)^-1 (IK(X) - q)``; a later step reuses the last factorization of
    ``J`` (a chord step, ~1/3 of the cost) when the last contraction ratio predicts
    it will reach the tolerance, and is a Newton step otherwise; a chord step that
    increases the residual is undone. Converged when ``max_i |IK_i(X) - q_i| <=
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
        ``(0, q0 + 2 L]`` and ``>= q0 - L`` (one stroke of slack either side of the
        mechanical range, to tolerate sensor offsets); singular or near-singular
        Jacobian; iterate below the base (``z <= 0``), near gimbal lock or absurdly
        far; no convergence within ``max_iter``.

    See Also
    --------
    ForwardKinematicsSolver : the same solver keeping its factorization between
        calls (chord steps from the first one), for a sequence of nearby solves.
    """
)


class ForwardKinematicsSolver:
    """Forward kinematics for a sequence of nearby solves (e.g. 500 Hz estimation).

    Same results contract as :func:`forward_kinematics` (same convergence test on a
    freshly evaluated residual, same failures), but the last LU factorization of the
    Jacobian is kept between calls: when the warm start is within 0.02 (m or rad) of
    the pose it was computed at, even the first step is a chord step, so a solve
    along a smooth trajectory often needs no factorization at all. The step choice
    and safeguards are those of :func:`forward_kinematics` (a Newton step whenever a
    chord step is not predicted to finish; a chord step that increases the residual
    is undone).

    Parameters
    ----------
    geom : Geometry
    tol_m : float
        Residual tolerance on leg lengths (m), as in :func:`forward_kinematics`.
    max_iter : int
        Maximum updates per solve.

    Notes
    -----
    Not thread-safe: use one instance per thread.
    """

    def __init__(self, geom: Geometry, tol_m: float = 1e-12, max_iter: int = 20):
        if not 0.0 < tol_m < math.inf:
            raise ValueError(f"tol_m must be finite and > 0, got {tol_m!r}")
        if int(max_iter) < 0:
            raise ValueError(f"max_iter must be >= 0, got {max_iter!r}")
        self.geom = geom
        self.tol_m = float(tol_m)
        self.max_iter = int(max_iter)
        self.reset()

    def reset(self) -> None:
        """Forget the stored factorization (the next solve starts with Newton)."""
        self._lu = self._piv = self._Ls = None
        self._X_lu = None  # pose (list) the factorization belongs to
        self._lu_checked = None  # the stored LU once known not near-singular

    def solve(self, q, X_guess) -> FKResult:
        """Pose from leg lengths ``q`` (m), warm-started at ``X_guess`` (m, rad)."""
        lu, piv, Ls = self._lu, self._piv, self._Ls
        if lu is not None:
            a0, a1, a2, a3, a4, a5 = self._X_lu
            b0, b1, b2, b3, b4, b5 = _asarray6(X_guess, "X_guess")
            # NaN fails the comparisons, dropping the factorization; _fk_solve then
            # reports the non-finite guess.
            if not (max(abs(b0 - a0), abs(b1 - a1), abs(b2 - a2), abs(b3 - a3),
                        abs(b4 - a4), abs(b5 - a5)) <= _CHORD_REUSE_MAX):
                lu = piv = Ls = None
        r, lu2, piv2, Ls2 = _fk_solve(self.geom, q, X_guess, self.tol_m, self.max_iter,
                                      lu, piv, Ls, self._lu_checked)
        if not r.success:
            self.reset()
        elif lu2 is not lu:
            # Refactorized during this solve, at an iterate within the chord region
            # of the solution (and checked for near-singularity on success).
            self._lu, self._piv, self._Ls = lu2, piv2, Ls2
            self._X_lu = r.pose.tolist()
            self._lu_checked = lu2
        return r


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
