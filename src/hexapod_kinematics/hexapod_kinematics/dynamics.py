"""Rigid-body dynamics of the moving platform in pose coordinates.

Equations of motion (``docs/DESIGN.md``, paper eq. (1)), generalized coordinates
``X = [p, psi]`` (position of the platform origin, Z-Y-X Euler angles, see
:mod:`hexapod_kinematics.kinematics`)::

    M(X) X'' + V(X, X') X' + G(X) + tau_r = J_f^T F

Derivation. The platform origin is its centre of mass (documented choice; Table 1
gives no offset), so translation and rotation decouple. With body angular velocity
``omega_b = Q_b(psi) psi'``, ``Q_b = R^T Q``, which for ``R = Rz Ry Rx`` is::

    Q_b = [[1,   0,    -sin(psi_y)          ],
           [0,  cos(psi_x), sin(psi_x) cos(psi_y)],
           [0, -sin(psi_x), cos(psi_x) cos(psi_y)]]

(independent of ``psi_z``), the kinetic energy is
``T = 1/2 m |p'|^2 + 1/2 psi'^T Q_b^T I_b Q_b psi'`` with ``I_b`` the constant body
inertia. Hence ``M = blockdiag(m I_3, Q_b^T I_b Q_b)``; ``Q_b^T I_b Q_b`` equals
``Q^T R I_b R^T Q`` (world angular velocity ``omega = Q psi'``).

``V`` is built from the Christoffel symbols of the first kind,
``V_ij = sum_k 1/2 (dM_ij/dX_k + dM_ik/dX_j - dM_jk/dX_i) X'_k``, using the analytic
``dQ_b/dpsi``. This is the unique choice with ``V`` linear in ``X'`` and symmetric
Christoffel structure, and it makes ``M' - 2V`` skew-symmetric (passivity, used by
energy arguments). ``V X'`` equals the Newton-Euler form
``Q_b^T (I_b Q_b' psi' + omega_b x I_b omega_b)`` (tested). The translational block
of ``V`` is zero (constant mass matrix).

Gravity ``-g e_z`` acts at the centre of mass: ``G = [0, 0, m g, 0, 0, 0]``
(no moment). Generalized rotational forces are ``Q^T tau_world = Q_b^T tau_body``
(N m, conjugate to the Euler angles).

Implementation: ``M``, ``V X' + G`` (Newton-Euler form) and the inverse dynamics are
the compiled kernels ``mass_matrix``, ``bias_force`` and ``inverse_dynamics`` of
:mod:`hexapod_kinematics.kernels`, which the plant and the controllers call too.
:meth:`PlatformInertia.coriolis_matrix` (the Christoffel matrix ``V`` itself, with
:meth:`PlatformInertia.mass_matrix_partials`) stays in numpy: it is the other
derivation, used for the passivity property and to test the kernels' ``V X'``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from . import kernels as _k
from .kinematics import _vec6

__all__ = ["PlatformInertia", "body_rate_matrix"]


def _qb_and_derivs(px: float, py: float):
    cx, sx = math.cos(px), math.sin(px)
    cy, sy = math.cos(py), math.sin(py)
    Qb = np.array([[1.0, 0.0, -sy], [0.0, cx, sx * cy], [0.0, -sx, cx * cy]])
    dQ = np.zeros((3, 3, 3))  # dQ[k] = d Q_b / d psi_k; psi_z does not appear.
    dQ[0] = [[0.0, 0.0, 0.0], [0.0, -sx, cx * cy], [0.0, -cx, -sx * cy]]
    dQ[1] = [[0.0, 0.0, -cy], [0.0, 0.0, -sx * sy], [0.0, 0.0, -cx * sy]]
    return Qb, dQ


def body_rate_matrix(angles) -> np.ndarray:
    """``Q_b(psi)`` with body angular velocity ``omega_b = Q_b psi'`` (= ``R^T Q``).

    Parameters
    ----------
    angles : array_like, shape (3,)
        ``[psi_x, psi_y, psi_z]`` (rad).

    Returns
    -------
    Q_b : ndarray, shape (3, 3)
    """
    a = np.asarray(angles, dtype=float).reshape(3)
    return _qb_and_derivs(float(a[0]), float(a[1]))[0]


def _state(X, name="X") -> np.ndarray:
    return _vec6(X, name)


@dataclass(frozen=True)
class PlatformInertia:
    """Mass properties of the moving platform (paper Table 1) and its dynamics.

    Parameters
    ----------
    mass_kg : float
        Platform mass ``m`` (kg), > 0. Paper: 550.3.
    inertia_diag_kg_m2 : tuple of 3 floats
        Principal moments about the body axes of ``{P}`` at its origin, which is the
        centre of mass (kg m^2), each > 0 and satisfying the triangle inequality.
        Paper: (78.5, 108.25, 185.26).
    gravity_m_s2 : float
        Gravitational acceleration (m/s^2), >= 0; gravity is ``-g e_z``.
    """

    mass_kg: float = 550.3
    inertia_diag_kg_m2: tuple = (78.5, 108.25, 185.26)
    gravity_m_s2: float = 9.80665
    # The principal moments as a float64 array, the form the kernels take (packed once).
    _inertia: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        m = self.mass_kg
        if isinstance(m, bool) or not isinstance(m, (int, float, np.floating, np.integer)) or not (math.isfinite(m) and m > 0):
            raise ValueError(f"PlatformInertia: mass_kg must be finite and > 0, got {m!r}")
        g = self.gravity_m_s2
        if isinstance(g, bool) or not isinstance(g, (int, float, np.floating, np.integer)) or not (math.isfinite(g) and g >= 0):
            raise ValueError(f"PlatformInertia: gravity_m_s2 must be finite and >= 0, got {g!r}")
        try:
            inertia = tuple(float(v) for v in self.inertia_diag_kg_m2)
        except (TypeError, ValueError):
            raise ValueError(
                f"PlatformInertia: inertia_diag_kg_m2 must be 3 numbers, got {self.inertia_diag_kg_m2!r}"
            ) from None
        if len(inertia) != 3 or not all(math.isfinite(v) and v > 0 for v in inertia):
            raise ValueError(f"PlatformInertia: inertia_diag_kg_m2 must be 3 finite values > 0, got {inertia!r}")
        a, b, c = inertia
        # A physical rigid body's principal moments obey the triangle inequality.
        if a > b + c or b > a + c or c > a + b:
            raise ValueError(f"PlatformInertia: inertia_diag_kg_m2 violates the triangle inequality: {inertia!r}")
        object.__setattr__(self, "mass_kg", float(m))
        object.__setattr__(self, "gravity_m_s2", float(g))
        object.__setattr__(self, "inertia_diag_kg_m2", inertia)
        object.__setattr__(self, "_inertia", np.array(inertia, dtype=np.float64))

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None) -> "PlatformInertia":
        """Build from a YAML-style dict (keys ``mass_kg``, ``inertia_diag_kg_m2``,
        ``gravity_m_s2``); unknown keys raise ValueError naming them."""
        params = {} if params is None else dict(params)
        allowed = {"mass_kg", "inertia_diag_kg_m2", "gravity_m_s2"}
        unknown = sorted(set(params) - allowed)
        if unknown:
            raise ValueError(f"PlatformInertia.from_params: unknown parameter(s) {unknown}")
        if "inertia_diag_kg_m2" in params and isinstance(params["inertia_diag_kg_m2"], (list, np.ndarray)):
            params["inertia_diag_kg_m2"] = tuple(params["inertia_diag_kg_m2"])
        return cls(**params)

    def mass_matrix(self, X) -> np.ndarray:
        """Generalized mass matrix ``M(X)``.

        Parameters
        ----------
        X : array_like, shape (6,)
            Pose (m, rad).

        Returns
        -------
        M : ndarray, shape (6, 6)
            ``blockdiag(m I_3, Q_b^T I_b Q_b)``; kg in the translational block,
            kg m^2 (per rad^2) in the rotational block. Symmetric positive definite
            away from gimbal lock (``cos psi_y != 0``).
        """
        X = _state(X)
        M = np.empty((6, 6))
        _k.mass_matrix(self.mass_kg, self._inertia, X, M)
        return M

    def mass_matrix_partials(self, X) -> np.ndarray:
        """``dM/dX_k`` for k = 0..5, shape (6, 6, 6) (index k first)."""
        X = _state(X)
        Qb, dQ = _qb_and_derivs(float(X[3]), float(X[4]))
        IQ = np.asarray(self.inertia_diag_kg_m2)[:, None] * Qb
        out = np.zeros((6, 6, 6))
        for k in range(2):
            A = dQ[k].T @ IQ
            out[3 + k, 3:, 3:] = A + A.T
        return out

    def coriolis_matrix(self, X, Xd) -> np.ndarray:
        """Coriolis/centripetal matrix ``V(X, X')`` (Christoffel form).

        Parameters
        ----------
        X : array_like, shape (6,)
            Pose (m, rad).
        Xd : array_like, shape (6,)
            Pose rate (m/s, rad/s; Euler-angle rates).

        Returns
        -------
        V : ndarray, shape (6, 6)
            ``V X'`` is the velocity-product generalized force (N, N m);
            ``M' - 2V`` is skew-symmetric.
        """
        X = _state(X)
        Xd = _state(Xd, "Xd")
        dM = self.mass_matrix_partials(X)[3:, 3:, 3:]  # [k, i, j]
        w = Xd[3:]
        Mdot = np.tensordot(w, dM, axes=(0, 0))  # sum_k dM[k, i, j] w_k
        A = np.einsum("jik,k->ij", dM, w)  # sum_k dM_ik / dq_j w_k
        B = np.einsum("ijk,k->ij", dM, w)  # sum_k dM_jk / dq_i w_k
        V = np.zeros((6, 6))
        V[3:, 3:] = 0.5 * (Mdot + A - B)
        return V

    def bias_force(self, X, Xd) -> np.ndarray:
        """Velocity-product and gravity force ``V(X, X') X' + G`` (N, N m), shape (6,).

        The Newton-Euler form ``[0, 0, m g, Q_b^T (I_b omega_b' + omega_b x I_b
        omega_b)]`` with ``omega_b'`` at ``X'' = 0`` (kernel ``bias_force``).
        """
        X = _state(X)
        Xd = _state(Xd, "Xd")
        out = np.empty(6)
        _k.bias_force(self.mass_kg, self.gravity_m_s2, self._inertia, X, Xd, out)
        return out

    def gravity_vector(self, X) -> np.ndarray:
        """Gravity generalized force ``G = [0, 0, m g, 0, 0, 0]`` (N), shape (6,).

        Independent of the pose because gravity acts at the origin of ``{P}``
        (the centre of mass), so it exerts no moment: :meth:`bias_force` at rest.
        """
        return self.bias_force(X, np.zeros(6))

    def inverse_dynamics(self, X, Xd, Xdd) -> np.ndarray:
        """Generalized force ``M X'' + V X' + G`` (N, N m), shape (6,).

        This is ``J_f^T F`` when ``tau_r = 0``; the leg forces follow as
        ``F = solve(J_f.T, inverse_dynamics(...))``.
        """
        X = _state(X)
        Xd = _state(Xd, "Xd")
        Xdd = _state(Xdd, "Xdd")
        out = np.empty(6)
        _k.inverse_dynamics(self.mass_kg, self.gravity_m_s2, self._inertia, X, Xd, Xdd, out)
        return out

    def kinetic_energy(self, X, Xd) -> float:
        """``T = 1/2 X'^T M(X) X'`` (J)."""
        Xd = _state(Xd, "Xd")
        return 0.5 * float(Xd @ self.mass_matrix(X) @ Xd)
