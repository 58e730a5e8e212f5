"""The controller's model of one single-rod cylinder and the regressors of eqs. (14)-(18).

Notation (Pi & Wang 2011): ``x1 = x_L`` piston displacement (m, 0 = retracted),
``x2 = x_L'`` (m/s), ``x3 = P1`` cap-side pressure (Pa), ``x4 = P2`` rod-side pressure
(Pa).  With viscous friction neglected (b = 0) the third derivative of the stroke is

    x_L''' = -theta1 phi1 x2 - theta2 phi2 (P1 - P2) - theta3 F_d' + theta4 phi4 u

with ``theta = [beta_e/m, beta_e C_t/m, 1/m, beta_e k_q k_a/m]`` and

    phi1 = A1^2/V1 + A2^2/V2            (m)
    phi2 = A1/V1 + A2/V2                (1/m)
    phi4 = A1/V1 sqrt(dP1) + A2/V2 sqrt(dP2)   (sqrt(Pa)/m)

``V1 = V10 + A1 x_L``, ``V2 = V20 + A2 (L - x_L)`` (eqs. 7-8).

Derivation of the sign of each term (re-done here, the extracted text lost them):
``x2' = (A1 P1 - A2 P2 - F_d)/m`` so ``x2'' = (A1 P1' - A2 P2' - F_d')/m``.  From
(5)-(6) with ``C_t`` the internal leakage,
``A1 P1' = (beta_e A1/V1)(-A1 x2 + Q1 - C_t (P1-P2))`` and
``A2 P2' = (beta_e A2/V2)( A2 x2 - Q2 + C_t (P1-P2))``.  Subtracting:
``A1 P1' - A2 P2' = -beta_e (A1^2/V1 + A2^2/V2) x2 - beta_e C_t (A1/V1 + A2/V2)(P1-P2)
+ beta_e (A1 Q1/V1 + A2 Q2/V2)``, and with ``Q_i = k_q k_a u sqrt(dP_i)`` the last term
is ``beta_e k_q k_a phi4 u``.  Dividing by ``m`` gives the law above: the velocity term
and the leakage term are damping (negative), the load-force rate enters with ``-1/m``
and the control gain ``g = theta4 phi4`` is positive.

Sign convention of the square roots (eqs. 9-10, ``P_r`` = return pressure):
``u >= 0`` (spool opens supply -> cap, rod -> return): ``dP1 = P_s - P1``,
``dP2 = P2 - P_r``; ``u < 0``: ``dP1 = P1 - P_r``, ``dP2 = P_s - P2``.  The controller
does not know ``u`` before computing it, so the branch is chosen by the sign of the
*intended* control, the numerator ``u_hat + v`` of eq. (28): since ``g_hat > 0`` the
sign of ``u = (u_hat + v)/g_hat`` equals the sign of the numerator whichever branch is
used, so the choice is exact, not a one-step-old guess.  Each ``dP`` is clipped at a
positive floor ``dp_floor_pa`` so that ``phi4 > 0`` and hence ``g_hat > 0`` always
(assumption 21); reverse flow (``dP < 0``, Remark 2) is thus never modelled by the
controller, it only keeps a small positive gain.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, NamedTuple

import numpy as np

from . import _validation as _v
from . import kernels as _k

_ALIASES = {
    "A1": "cap_area_m2", "A2": "rod_area_m2", "V10": "cap_dead_volume_m3",
    "V20": "rod_dead_volume_m3", "L": "stroke_m", "P_s": "supply_pressure_pa",
    "P_r": "return_pressure_pa", "tank_pressure_pa": "return_pressure_pa", "m": "piston_mass_kg",
}


@dataclass(frozen=True)
class HydraulicConstants:
    """The controller's model of the six identical cylinders (SI units).

    Parameters
    ----------
    cap_area_m2 : float
        ``A1``, cap-side (bore) piston area (m^2), > 0.  Table 1: 4.03e-3.
    rod_area_m2 : float
        ``A2``, rod-side annulus area (m^2), in (0, A1).  Table 1: 2.03e-3.
    cap_dead_volume_m3 : float
        ``V10``, cap chamber volume at ``x_L = 0`` (m^3), > 0.
    rod_dead_volume_m3 : float
        ``V20``, rod chamber volume at ``x_L = L`` (m^3), > 0.
    stroke_m : float
        ``L`` (m), > 0.  Table 1: 0.5.
    supply_pressure_pa : float
        Nominal ``P_s`` (Pa), > return pressure.  Used only when a measured supply
        pressure is not available.
    return_pressure_pa : float
        ``P_r`` (Pa), >= 0; the paper sets 0.
    piston_mass_kg : float
        ``m`` (kg), > 0: used by the acceleration estimate ``(A1 P1 - A2 P2 - F_d)/m``.

    Raises
    ------
    ValueError
        Naming the offending parameter.
    """

    cap_area_m2: float = 4.03e-3
    rod_area_m2: float = 2.03e-3
    cap_dead_volume_m3: float = 2.0e-4
    rod_dead_volume_m3: float = 2.0e-4
    stroke_m: float = 0.5
    supply_pressure_pa: float = 2.0e6
    return_pressure_pa: float = 0.0
    piston_mass_kg: float = 20.0

    def __post_init__(self) -> None:
        for name in ("cap_area_m2", "rod_area_m2", "cap_dead_volume_m3", "rod_dead_volume_m3",
                     "stroke_m", "supply_pressure_pa", "piston_mass_kg"):
            object.__setattr__(self, name, _v.positive(name, getattr(self, name)))
        object.__setattr__(self, "return_pressure_pa",
                           _v.nonnegative("return_pressure_pa", self.return_pressure_pa))
        if not self.rod_area_m2 < self.cap_area_m2:
            raise ValueError("rod_area_m2 must be smaller than cap_area_m2 (single-rod cylinder)")
        if not self.return_pressure_pa < self.supply_pressure_pa:
            raise ValueError("return_pressure_pa must be below supply_pressure_pa")

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None) -> "HydraulicConstants":
        """Build from a dict (e.g. the ``hydraulics`` section of a YAML file).

        Keys are the field names; the paper's symbols ``A1, A2, V10, V20, L, P_s, P_r, m``
        and the plant's ``tank_pressure_pa`` are accepted as aliases.  Unknown keys are
        refused (ValueError naming the key) so that typos are not silently ignored.
        """
        kwargs: dict[str, Any] = {}
        fields = set(cls.__dataclass_fields__)
        for key, value in dict(params or {}).items():
            name = _ALIASES.get(key, key)
            if name not in fields:
                raise ValueError(f"{key}: unknown hydraulics parameter")
            kwargs[name] = value
        return cls(**kwargs)

    def vector(self) -> np.ndarray:
        """The kernels' packing (8,): ``[A1, A2, V10, V20, L, P_s, P_r, m]`` (SI)."""
        return np.array([self.cap_area_m2, self.rod_area_m2, self.cap_dead_volume_m3, self.rod_dead_volume_m3,
                         self.stroke_m, self.supply_pressure_pa, self.return_pressure_pa, self.piston_mass_kg])


class Regressors(NamedTuple):
    """Regressors of eqs. (17)-(18), each shape (6,).

    Attributes
    ----------
    phi1 : ndarray  (m)
    phi2 : ndarray  (1/m)
    phi4 : ndarray  (sqrt(Pa)/m), > 0 always (floored square roots)
    direction : ndarray  (+1 for the ``u >= 0`` branch, -1 for ``u < 0``)
    dp1, dp2 : ndarray  floored pressure drops (Pa) used in ``phi4``
    """

    phi1: np.ndarray
    phi2: np.ndarray
    phi4: np.ndarray
    direction: np.ndarray
    dp1: np.ndarray
    dp2: np.ndarray


def _legs(a) -> np.ndarray:
    return np.array(np.broadcast_to(np.asarray(a, dtype=float), (6,)))


def chamber_volumes(hc: HydraulicConstants, x_L) -> tuple[np.ndarray, np.ndarray]:
    """Chamber volumes of eqs. (7)-(8) (:func:`hexapod_control.kernels.chamber_volumes`).

    Parameters
    ----------
    hc : HydraulicConstants
    x_L : array_like, shape (6,)
        Piston displacement (m); clipped into ``[0, L]`` so both volumes stay >= the
        dead volumes (a measured stroke slightly outside the range is noise).

    Returns
    -------
    V1, V2 : ndarray, shape (6,)
        Cap and rod chamber volumes (m^3).
    """
    V1, V2 = np.empty(6), np.empty(6)
    _k.chamber_volumes6(hc.vector(), _legs(x_L), V1, V2)
    return V1, V2


def regressors(hc: HydraulicConstants, x_L, P1, P2, direction, dp_floor_pa: float,
               supply_pressure_pa=None, clamp_pressure_pa=None) -> Regressors:
    """``phi1, phi2, phi4`` of eqs. (14)-(18) for the six legs
    (:func:`hexapod_control.kernels.regressor`).

    Parameters
    ----------
    hc : HydraulicConstants
    x_L, P1, P2 : array_like, shape (6,)
        Stroke (m), cap and rod pressures (Pa).
    direction : array_like, shape (6,)
        Sign of the intended valve input; ``>= 0`` selects the ``u >= 0`` branch of
        eqs. (9)-(10), ``< 0`` the other.
    dp_floor_pa : float
        Floor (Pa, > 0) applied to both pressure drops before the square root.
    supply_pressure_pa : float or array_like (6,), optional
        Supply pressure to use (measured); default ``hc.supply_pressure_pa``.
    clamp_pressure_pa : float, optional
        Cavitation handling (off by default).  A chamber whose pressure is at or below
        this value is held at the tank pressure by the anti-cavitation check valve
        (the rig's, and the plant's ``min_pressure_pa``): its pressure no longer
        follows (5)/(6) (``P' = 0``, oil drawn from tank), so its terms ``A_i/V_i`` are
        dropped from ``phi1, phi2, phi4``.  Without this, the law keeps cancelling the
        chamber's stiffness ``A1^2/V1 x2`` that the clamped chamber no longer has: a
        positive velocity feedback that runs away (seen under the paper's 2500 N
        tension at P_s = 2 MPa, where extending under tension cavitates the cap side:
        ``P1 = P_s - (A1/A2)^2 P2 < 0``).

    Returns
    -------
    Regressors
    """
    ps = hc.supply_pressure_pa if supply_pressure_pa is None else supply_pressure_pa
    out = np.empty((6, 6))
    use_clamp = clamp_pressure_pa is not None
    _k.regressors6(hc.vector(), _legs(x_L), _legs(P1), _legs(P2), _legs(direction), float(dp_floor_pa),
                   _legs(ps), float(clamp_pressure_pa) if use_clamp else 0.0, use_clamp, out)
    return Regressors(*out)


def raw_leg_acceleration(hc: HydraulicConstants, P1, P2, F_d) -> np.ndarray:
    """Piston acceleration from the force balance (2) with b = 0 (m/s^2), shape (6,).

    ``x_L'' = (A1 P1 - A2 P2 - F_d) / m`` (:func:`hexapod_control.kernels.raw_acceleration`).
    """
    out = np.empty(6)
    _k.raw_acceleration6(hc.vector(), _legs(P1), _legs(P2), _legs(F_d), out)
    return out
