"""Reference trajectories of the platform pose with analytic derivatives.

Every trajectory is ``X(t) = X_n + w(t) D(t)``: the neutral pose ``X_n`` plus an
offset ``D(t)`` (closed form, derivatives analytic) scaled by a ramp ``w``. With
``ramp_s = T > 0``, ``w`` is the septic smoothstep of ``s = t / T``::

    w(s) = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7,    w = 0 for t <= 0, 1 for t >= T

whose first three derivatives vanish at both ends, so a reference that does not start
at neutral (the circle) starts from rest with bounded jerk and joins the offset
smoothly. ``ramp_s = 0`` (default) gives ``w = 1``. Derivatives by the product rule
(``X''' = w''' D + 3 w'' D' + 3 w' D'' + w D'''``), all analytic: the sliding-mode
law needs the reference up to its third derivative.

Specifications (``make_trajectory(spec)``, e.g. loaded from YAML). SI everywhere
except fields named ``_deg``. Unknown keys, a missing required key, or a non-finite
or out-of-range value raise ``ValueError`` naming the field.

=============  ===============================================================
``type``       fields (defaults)
=============  ===============================================================
``paper_sim``  eq. (42): ``x = y = A sin(2 pi t / T)``, ``psi_x = psi_y = psi_z =
               B sin(2 pi t / T)``; ``amplitude_m`` (0.1), ``amplitude_deg`` (5.0),
               ``period_s`` (16.0, i.e. ``pi t / 8``).
``circle``     ``x = r cos(2 pi t / T)``, ``y = r sin(2 pi t / T)``;
               ``radius_m`` (0.1), ``period_s`` (16.0). Starts at ``x = r``: use
               ``ramp_s`` to start from rest at neutral.
``rot_x``      ``psi_x = A sin(2 pi f t)``; ``amplitude_deg`` (2.0) and
               ``frequency_hz`` (0.0625): the paper's rig test ``2 sin(pi t / 8)`` deg;
               its other one is 0.5 deg at 1 Hz.
``sum_of_sines``  ``components``: non-empty list of ``{axis, amplitude_m`` (x, y, z)
               or ``amplitude_deg`` (psi_x, psi_y, psi_z), ``frequency_hz``,
               ``phase_rad`` (0)}``; the offset is ``sum A sin(2 pi f t + phase)``.
``hold``       the neutral pose.
=============  ===============================================================

All types accept ``ramp_s`` (0.0, >= 0) and ``neutral_height_m`` (1.6, > 0), so
``{"type": T}`` alone is valid for every type except ``sum_of_sines``.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping

import numpy as np

from . import kernels as _k

__all__ = ["Trajectory", "make_trajectory", "smoothstep7", "AXES", "TRAJECTORY_TYPES"]

AXES = ("x", "y", "z", "psi_x", "psi_y", "psi_z")
_TRANSLATION = {"x", "y", "z"}

# Offset function: t -> (D, D', D'', D''') as a (4, 6) array.
OffsetFn = Callable[[float], np.ndarray]


def smoothstep7(t_s: float, ramp_s: float) -> tuple[float, float, float, float]:
    """Septic smoothstep ``w`` and its first three time derivatives.

    Parameters
    ----------
    t_s : float
        Time (s).
    ramp_s : float
        Ramp duration ``T`` (s); ``T <= 0`` means no ramp (``w = 1``).

    Returns
    -------
    (w, w', w'', w''') : tuple of float
        Dimensionless, 1/s, 1/s^2, 1/s^3. ``w', w'', w'''`` vanish at both ends.
    """
    return _k.smoothstep7(float(t_s), float(ramp_s))


class Trajectory:
    """A pose reference ``X(t)`` with analytic derivatives up to the third.

    Parameters
    ----------
    offset : callable
        ``t -> ndarray (4, 6)``: the offset from neutral and its three derivatives. The
        built-in types' offsets (sums of sines, :func:`make_trajectory`) carry their
        component table, and :meth:`evaluate` is then one compiled call
        (``kernels.trajectory_point``).
    neutral_pose : array_like, shape (6,)
        ``X_n`` (m, rad).
    ramp_s : float
        Septic ramp duration (s), >= 0.
    name : str
        Trajectory type, for logs.
    spec : mapping
        The validated specification (with defaults filled in).
    """

    def __init__(self, offset: OffsetFn, neutral_pose, ramp_s: float = 0.0, name: str = "", spec=None):
        self._offset = offset
        self.neutral_pose = np.array(neutral_pose, dtype=float)
        self.neutral_pose.setflags(write=False)
        self.ramp_s = float(ramp_s)
        self.name = name
        self.spec = dict(spec or {})
        self._table = getattr(offset, "table", None)
        self._prm = np.empty(_k.TRAJ_PRM)
        self._prm[_k.TRAJ_RAMP] = self.ramp_s
        self._prm[_k.TRAJ_NEUTRAL:] = self.neutral_pose

    def evaluate(self, t_s: float):
        """Pose and derivatives at time ``t_s``.

        Parameters
        ----------
        t_s : float
            Time (s), finite.

        Returns
        -------
        X, Xd, Xdd, Xddd : ndarray, shape (6,) each
            m and rad; per s, s^2, s^3 (the rows of one new (4, 6) array).
        """
        t = float(t_s)
        if not math.isfinite(t):
            raise ValueError(f"t_s must be finite, got {t_s!r}")
        if self._table is not None:
            out = np.empty((4, 6))
            _k.trajectory_point(self._table, self._prm, t, out)
        else:
            out = np.array(self._offset(t), dtype=np.float64)
            if out.shape != (4, 6):
                raise ValueError(f"offset({t}) must have shape (4, 6), got {out.shape}")
            _k.ramp_offset(self._prm, t, out)
        return out[0], out[1], out[2], out[3]

    def evaluate_many(self, t_s) -> np.ndarray:
        """:meth:`evaluate` at many times at once, bit for bit the same values.

        Parameters
        ----------
        t_s : array_like, shape (n,)
            Times (s), finite.

        Returns
        -------
        ndarray, shape (n, 4, 6)
            ``out[k]`` holds the four arrays of ``evaluate(t_s[k])`` as rows (m, rad per s^k).
        """
        ts = np.array(t_s, dtype=np.float64).reshape(-1)
        if not np.isfinite(ts).all():
            raise ValueError("t_s must be finite")
        if self._table is None:
            return np.array([np.stack(self.evaluate(t)) for t in ts.tolist()]).reshape(-1, 4, 6)
        out = np.empty((ts.shape[0], 4, 6))
        _k.trajectory_points(self._table, self._prm, ts, out)
        return out

    def __repr__(self) -> str:
        return f"Trajectory({self.name!r}, ramp_s={self.ramp_s})"


class _Sines:
    """Sum of ``amp_j sin(omega_j t + phase_j)`` on axis ``axis_idx_j`` (arrays (m,)): the
    offset callable of every built-in type, with its component table (m, SINE_COLS)
    (``kernels.SINE_*`` columns) for the compiled path."""

    def __init__(self, amp, omega, phase, axis_idx):
        amp, omega, phase = (np.asarray(v, dtype=float).reshape(-1) for v in (amp, omega, phase))
        k = np.arange(4)[None, :]
        table = np.empty((amp.size, _k.SINE_COLS))
        table[:, _k.SINE_AXIS] = np.asarray(axis_idx).reshape(-1)
        table[:, _k.SINE_OMEGA] = omega
        table[:, _k.SINE_GAIN:_k.SINE_GAIN + 4] = amp[:, None] * omega[:, None] ** k
        table[:, _k.SINE_SHIFT:_k.SINE_SHIFT + 4] = phase[:, None] + k * (math.pi / 2.0)
        self.table = table

    def __call__(self, t: float) -> np.ndarray:
        D = np.empty((4, 6))
        _k.sine_offset(self.table, float(t), D)
        return D


def _num(spec: Mapping[str, Any], key: str, default=None, *, positive=False, nonneg=False, where="") -> float:
    label = f"{where}{key}"
    if key not in spec:
        if default is None:
            raise ValueError(f"trajectory spec: missing required field '{label}'")
        return float(default)
    v = spec[key]
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
        raise ValueError(f"trajectory spec: field '{label}' must be a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"trajectory spec: field '{label}' must be finite, got {v!r}")
    if positive and v <= 0.0:
        raise ValueError(f"trajectory spec: field '{label}' must be > 0, got {v!r}")
    if nonneg and v < 0.0:
        raise ValueError(f"trajectory spec: field '{label}' must be >= 0, got {v!r}")
    return v


_COMMON = {"type", "ramp_s", "neutral_height_m"}
_FIELDS = {
    "paper_sim": {"amplitude_m", "amplitude_deg", "period_s"},
    "circle": {"radius_m", "period_s"},
    "rot_x": {"amplitude_deg", "frequency_hz"},
    "sum_of_sines": {"components"},
    "hold": set(),
}
TRAJECTORY_TYPES = tuple(_FIELDS)


def make_trajectory(spec: Mapping[str, Any]) -> Trajectory:
    """Build a :class:`Trajectory` from a specification dict (see module docstring).

    Parameters
    ----------
    spec : mapping
        Must contain ``type``; other fields depend on it.

    Returns
    -------
    Trajectory

    Raises
    ------
    ValueError
        Unknown type or key, missing required field, non-finite or out-of-range
        value; the message names the field.
    """
    if not isinstance(spec, Mapping):
        raise ValueError(f"trajectory spec must be a mapping, got {type(spec).__name__}")
    if "type" not in spec:
        raise ValueError("trajectory spec: missing required field 'type'")
    kind = spec["type"]
    if kind not in _FIELDS:
        raise ValueError(f"trajectory spec: unknown type {kind!r} in field 'type'; expected one of {list(_FIELDS)}")
    unknown = sorted(set(spec) - _COMMON - _FIELDS[kind])
    if unknown:
        raise ValueError(f"trajectory spec: unknown field(s) {unknown} for type {kind!r}")
    ramp = _num(spec, "ramp_s", 0.0, nonneg=True)
    z0 = _num(spec, "neutral_height_m", 1.6, positive=True)
    neutral = np.array([0.0, 0.0, z0, 0.0, 0.0, 0.0])
    filled: dict[str, Any] = {"type": kind, "ramp_s": ramp, "neutral_height_m": z0}

    if kind == "paper_sim":
        a = _num(spec, "amplitude_m", 0.1)
        b = _num(spec, "amplitude_deg", 5.0)
        T = _num(spec, "period_s", 16.0, positive=True)
        filled.update(amplitude_m=a, amplitude_deg=b, period_s=T)
        w = 2.0 * math.pi / T
        br = math.radians(b)
        offset = _Sines(np.array([a, a, br, br, br]), np.full(5, w), np.zeros(5), np.array([0, 1, 3, 4, 5]))
    elif kind == "circle":
        r = _num(spec, "radius_m", 0.1, nonneg=True)
        T = _num(spec, "period_s", 16.0, positive=True)
        filled.update(radius_m=r, period_s=T)
        w = 2.0 * math.pi / T
        # cos(wt) = sin(wt + pi/2)
        offset = _Sines(np.array([r, r]), np.array([w, w]), np.array([math.pi / 2.0, 0.0]), np.array([0, 1]))
    elif kind == "rot_x":
        a = _num(spec, "amplitude_deg", 2.0)
        f = _num(spec, "frequency_hz", 1.0 / 16.0, positive=True)
        filled.update(amplitude_deg=a, frequency_hz=f)
        offset = _Sines(np.array([math.radians(a)]), np.array([2.0 * math.pi * f]), np.zeros(1), np.array([3]))
    elif kind == "sum_of_sines":
        comps = spec.get("components")
        if comps is None:
            raise ValueError("trajectory spec: missing required field 'components'")
        if isinstance(comps, (str, bytes, Mapping)) or not hasattr(comps, "__iter__"):
            raise ValueError("trajectory spec: field 'components' must be a list of mappings")
        comps = list(comps)
        if not comps:
            raise ValueError("trajectory spec: field 'components' must not be empty")
        amp, om, ph, ax, filled_c = [], [], [], [], []
        for i, c in enumerate(comps):
            where = f"components[{i}]."
            if not isinstance(c, Mapping):
                raise ValueError(f"trajectory spec: field 'components[{i}]' must be a mapping")
            if "axis" not in c:
                raise ValueError(f"trajectory spec: missing required field '{where}axis'")
            axis = c["axis"]
            if axis not in AXES:
                raise ValueError(f"trajectory spec: field '{where}axis' must be one of {list(AXES)}, got {axis!r}")
            akey = "amplitude_m" if axis in _TRANSLATION else "amplitude_deg"
            allowed = {"axis", akey, "frequency_hz", "phase_rad"}
            bad = sorted(set(c) - allowed)
            if bad:
                raise ValueError(f"trajectory spec: unknown field(s) {[where + b for b in bad]} (axis {axis!r} takes '{akey}')")
            A = _num(c, akey, where=where)
            f = _num(c, "frequency_hz", nonneg=True, where=where)
            p = _num(c, "phase_rad", 0.0, where=where)
            amp.append(A if axis in _TRANSLATION else math.radians(A))
            om.append(2.0 * math.pi * f)
            ph.append(p)
            ax.append(AXES.index(axis))
            filled_c.append({"axis": axis, akey: A, "frequency_hz": f, "phase_rad": p})
        filled["components"] = filled_c
        offset = _Sines(np.array(amp), np.array(om), np.array(ph), np.array(ax))
    else:  # hold: no components
        offset = _Sines(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0))

    return Trajectory(offset, neutral, ramp, kind, filled)
