"""Joint layout of the 6-6 Stewart platform of Pi & Wang (2011).

Conventions (see ``docs/DESIGN.md``): SI units; base frame ``{B}`` at the centre of
the base joint circle, z up; platform frame ``{P}`` at the centre of the platform
joint circle (also the platform centre of mass). Angles in this module's *parameters*
are in degrees and named ``_deg``; every stored quantity is SI.

Layout choices (the paper gives only the radii and "120 degrees between the centres
of the two pairs of joints"; everything else here is a documented design decision):

* Base joints on a circle of radius ``base_radius_m`` (paper: 1.0 m), in three
  pairs centred at 0, 120 and 240 deg about ``z_B``.
* Platform joints on a circle of radius ``platform_radius_m`` (paper: 0.8 m), in three
  pairs centred at 60, 180 and 300 deg about ``z_P`` (offset by 60 deg from the base,
  the standard 6-6 "semi-regular hexagon" arrangement).
* The two joints of a pair are ``pair_spacing_deg`` apart, symmetric about the
  pair centre.
* Each leg joins a base joint to the *nearest* joint of the adjacent platform pair:
  base joint at ``c - sb/2`` goes to the platform joint at ``c - 60 + sp/2`` and
  base joint at ``c + sb/2`` to ``c + 60 - sp/2`` (``c`` = 0, 120, 240 deg). The
  legs are numbered ``2k`` and ``2k + 1`` for the pair centred at ``c = 120 k``, so
  the order is counter-clockwise around the base starting just below 0 deg.
* Default spacing 20 deg for both base and platform. Measured at the neutral pose
  (condition number of ``J diag(1, 1, 1, 1/r_p, 1/r_p, 1/r_p)``, rotation columns
  scaled by the platform radius to make the units commensurate), with equal base
  and platform spacing: 2.8 at 5 deg, 3.0 at 10, 3.5 at 20, 4.5 at 30, 6.6 at 40,
  13 at 50, diverging as ``sb + sp -> 120 deg``, where each leg's base and platform
  joints sit at the same azimuth: all six legs then lie in vertical planes through
  the z axis, exert no moment about it, and psi_z is uncontrolled (an architecture
  singularity).
  Towards 0 deg the layout tends to the octahedral 3-3 platform (best conditioned,
  but its joint pairs coincide, which cannot be built). 20 deg keeps the Jacobian
  well conditioned (3.5; pinned by a test) while leaving about 0.35 m between the
  base joints and 0.28 m between the platform joints of a pair for joint hardware,
  and gives q0 = 1.4746 m, neutral leg length 1.7246 m.
* Stroke ``stroke_m`` (paper: 0.5 m); neutral pose ``[0, 0, neutral_height_m, 0, 0, 0]``
  (paper reference (42): z = 1.6 m). ``q0_m`` is the fully retracted leg length,
  derived so that at the neutral pose every leg (equal by symmetry) is at
  mid-stroke: ``q0 = |l_neutral| - stroke / 2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

__all__ = ["Geometry", "DEFAULT_PARAMS"]

#: Defaults, keyed as in the YAML parameter files (units in the key names).
DEFAULT_PARAMS: dict[str, float] = {
    "base_radius_m": 1.0,
    "platform_radius_m": 0.8,
    "base_pair_spacing_deg": 20.0,
    "platform_pair_spacing_deg": 20.0,
    "stroke_m": 0.5,
    "neutral_height_m": 1.6,
}


def _ring(radius_m: float, angles_rad: np.ndarray) -> np.ndarray:
    out = np.zeros((angles_rad.size, 3))
    out[:, 0] = radius_m * np.cos(angles_rad)
    out[:, 1] = radius_m * np.sin(angles_rad)
    return out


@dataclass(frozen=True)
class Geometry:
    """Validated joint geometry of the hexapod.

    Parameters
    ----------
    base_radius_m : float
        Radius of the base joint circle (m), > 0.
    platform_radius_m : float
        Radius of the platform joint circle (m), > 0.
    base_pair_spacing_deg : float
        Angle between the two base joints of a pair (deg), in (0, 60).
    platform_pair_spacing_deg : float
        Angle between the two platform joints of a pair (deg), in (0, 60).
    stroke_m : float
        Piston stroke ``L`` (m), > 0.
    neutral_height_m : float
        Height of ``{P}`` above ``{B}`` at the neutral pose (m), > 0.

    Attributes
    ----------
    base_joints_m : ndarray, shape (6, 3)
        Base joint positions ``a_i`` in ``{B}`` (m).
    platform_joints_m : ndarray, shape (6, 3)
        Platform joint positions ``b_i`` in ``{P}`` (m).
    q0_m : float
        Fully retracted leg length (m): ``q = q0 + x_L``.
    neutral_pose : ndarray, shape (6,)
        ``[0, 0, neutral_height_m, 0, 0, 0]`` (m, rad).
    neutral_leg_length_m : float
        Leg length at the neutral pose (m), ``q0 + stroke/2``.

    Raises
    ------
    ValueError
        If a parameter is non-finite or out of range; the message names it. Also if
        the derived ``q0_m`` would not be positive.
    """

    base_radius_m: float = DEFAULT_PARAMS["base_radius_m"]
    platform_radius_m: float = DEFAULT_PARAMS["platform_radius_m"]
    base_pair_spacing_deg: float = DEFAULT_PARAMS["base_pair_spacing_deg"]
    platform_pair_spacing_deg: float = DEFAULT_PARAMS["platform_pair_spacing_deg"]
    stroke_m: float = DEFAULT_PARAMS["stroke_m"]
    neutral_height_m: float = DEFAULT_PARAMS["neutral_height_m"]

    base_joints_m: np.ndarray = field(init=False, repr=False, compare=False)
    platform_joints_m: np.ndarray = field(init=False, repr=False, compare=False)
    q0_m: float = field(init=False, compare=False)
    neutral_pose: np.ndarray = field(init=False, repr=False, compare=False)
    neutral_leg_length_m: float = field(init=False, repr=False, compare=False)
    # What the compiled kernels take, packed once: (A, B, q_min, q_max) with A, B
    # writable C-ordered float64 copies of the joints (one kernel specialization for
    # every caller; the public arrays are read-only) and the plausible leg-length range
    # (m) forward_kinematics accepts, (max(0, q0 - L), q0 + 2 L].
    _kernel: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in DEFAULT_PARAMS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ValueError(f"Geometry: {name} must be a real number, got {value!r}")
            if not math.isfinite(float(value)):
                raise ValueError(f"Geometry: {name} must be finite, got {value!r}")
            object.__setattr__(self, name, float(value))
        for name in ("base_radius_m", "platform_radius_m", "stroke_m", "neutral_height_m"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"Geometry: {name} must be > 0, got {getattr(self, name)!r}")
        for name in ("base_pair_spacing_deg", "platform_pair_spacing_deg"):
            v = getattr(self, name)
            # 0 makes the two joints of a pair coincide; at >= 60 a joint is as close
            # to the neighbouring pair as to its own mate, so "pairs" lose meaning and
            # sb + sp approaches the psi_z architecture singularity at 120.
            if not 0.0 < v < 60.0:
                raise ValueError(f"Geometry: {name} must be in (0, 60) deg, got {v!r}")

        sb = math.radians(self.base_pair_spacing_deg)
        sp = math.radians(self.platform_pair_spacing_deg)
        centres = np.radians([0.0, 120.0, 240.0])
        base_ang = np.empty(6)
        plat_ang = np.empty(6)
        third = math.radians(60.0)
        base_ang[0::2] = centres - sb / 2.0
        base_ang[1::2] = centres + sb / 2.0
        plat_ang[0::2] = centres - third + sp / 2.0
        plat_ang[1::2] = centres + third - sp / 2.0
        a = _ring(self.base_radius_m, base_ang)
        b = _ring(self.platform_radius_m, plat_ang)
        a.setflags(write=False)
        b.setflags(write=False)
        neutral = np.array([0.0, 0.0, self.neutral_height_m, 0.0, 0.0, 0.0])
        neutral.setflags(write=False)
        legs = neutral[:3] + b - a
        lengths = np.sqrt(np.einsum("ij,ij->i", legs, legs))
        ln = float(lengths[0])
        q0 = ln - self.stroke_m / 2.0
        if q0 <= 0.0:
            raise ValueError(
                f"Geometry: stroke_m={self.stroke_m} too long for the neutral leg length "
                f"{ln:.4f} m (derived q0_m would be {q0:.4f} <= 0)"
            )
        object.__setattr__(self, "base_joints_m", a)
        object.__setattr__(self, "platform_joints_m", b)
        object.__setattr__(self, "q0_m", q0)
        object.__setattr__(self, "neutral_pose", neutral)
        object.__setattr__(self, "neutral_leg_length_m", ln)
        object.__setattr__(self, "_kernel", (
            np.array(a, dtype=np.float64, order="C"), np.array(b, dtype=np.float64, order="C"),
            max(0.0, q0 - self.stroke_m), q0 + 2.0 * self.stroke_m,
        ))

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None) -> "Geometry":
        """Build from a YAML-style dict; missing keys take the defaults.

        Parameters
        ----------
        params : mapping or None
            Keys among ``DEFAULT_PARAMS`` (``base_radius_m``, ``platform_radius_m``,
            ``base_pair_spacing_deg``, ``platform_pair_spacing_deg``, ``stroke_m``,
            ``neutral_height_m``).

        Raises
        ------
        ValueError
            On an unknown key (a typo would otherwise be silently ignored) or an
            invalid value; the message names the key.
        """
        params = {} if params is None else dict(params)
        unknown = sorted(set(params) - set(DEFAULT_PARAMS))
        if unknown:
            raise ValueError(
                f"Geometry.from_params: unknown parameter(s) {unknown}; "
                f"expected keys among {sorted(DEFAULT_PARAMS)}"
            )
        return cls(**params)

    def to_params(self) -> dict[str, float]:
        """Inverse of :meth:`from_params` (plain floats, YAML-ready)."""
        return {k: float(getattr(self, k)) for k in DEFAULT_PARAMS}
