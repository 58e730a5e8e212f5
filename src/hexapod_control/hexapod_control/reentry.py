"""The rate-limited way back onto the reference after a safe state or a restart (no rclpy).

While the valves were held at u = 0 (watchdog, missing reference, a killed node) the
reference went on and the legs did not, so on resuming the law would close the gap at
the valves' full speed. Instead, from the resume at ``t0`` (``tau = t - t0``), the law
tracks the convex blend

    x_p(tau) = (1 - w(tau / T)) x_h + w(tau / T) x_d(t0 + tau),

``x_h`` the legs at ``t0`` (at rest: a held valve holds them), ``w`` the septic smoothstep
(:func:`hexapod_kinematics.smoothstep7`, flat to third order at both ends). The path
starts at the legs with zero velocity, joins the reference with every derivative to jerk
continuous, and lies between the held legs and the reference at every instant, so inside
the stroke wherever both are. For a reference at rest or at a constant velocity ``V``,
the path minus the reference is a gap part ``(1 - w) (x_h - x_d(t0))`` and a velocity
part ``-(1 - w) V tau``; ``T`` is the shortest duration keeping each part's velocity,
acceleration and jerk within the limits, from the closed-form peaks of the two shapes'
derivatives (:data:`GAP_PEAKS`, :data:`RATE_PEAKS`). The path's own speed then peaks at
most :data:`SPEED_OVERSHOOT` ``V`` plus the gap part's. Gaps below ``min_gap_m`` are
joined at once (a normal start).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from hexapod_kinematics import smoothstep7

from .interface import LegReference

#: max |d^n/ds^n (1 - w(s))| on [0, 1], n = 1, 2, 3.
GAP_PEAKS = (35.0 / 16.0, 7.513188404, 52.5)
#: max |d^n/ds^n s (1 - w(s))| on [0, 1], n = 2, 3 (n = 1: 1, at s = 0).
RATE_PEAKS = (5.811189766, 38.79181134)
#: max d/ds (s w(s)) on [0, 1]: the path's peak speed over a constant reference speed.
SPEED_OVERSHOOT = 1.883506775


@dataclass(frozen=True)
class ReentryLimits:
    """How fast the re-entry path may close the gap and match the reference's velocity.

    Parameters
    ----------
    max_leg_velocity_m_s : float
        Largest |x'| of the gap part of the path minus the reference (m/s), > 0.
    max_leg_acceleration_m_s2, max_leg_jerk_m_s3 : float
        Largest |x''|, |x'''| of each part (gap, velocity) of the path minus the
        reference, > 0.
    min_gap_m : float
        A largest leg gap below this (m, >= 0; inf: never) needs no path.
    """

    max_leg_velocity_m_s: float = 0.02
    max_leg_acceleration_m_s2: float = 0.5
    max_leg_jerk_m_s3: float = 50.0
    min_gap_m: float = 5e-4

    def __post_init__(self) -> None:
        for name in ('max_leg_velocity_m_s', 'max_leg_acceleration_m_s2', 'max_leg_jerk_m_s3'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
                raise ValueError(f'reentry.{name} must be > 0, got {v!r}')
        if not self.min_gap_m >= 0.0:     # inf: never a path
            raise ValueError(f'reentry.min_gap_m must be >= 0, got {self.min_gap_m!r}')

    @classmethod
    def from_parameters(cls, p) -> 'ReentryLimits':
        """The limits from the node's ``reentry.*`` parameters ``p`` (by name)."""
        return cls(*(p[f'reentry.{f.name}'] for f in fields(cls)))

    def gap_duration_s(self, gap_m: float) -> float:
        """The shortest ``T`` (s) closing ``gap_m`` (m) within the three limits."""
        g = abs(gap_m)
        return max(GAP_PEAKS[0] * g / self.max_leg_velocity_m_s,
                   math.sqrt(GAP_PEAKS[1] * g / self.max_leg_acceleration_m_s2),
                   (GAP_PEAKS[2] * g / self.max_leg_jerk_m_s3) ** (1.0 / 3.0))

    def rate_duration_s(self, rate_m_s: float) -> float:
        """The shortest ``T`` (s) taking up a velocity ``rate_m_s`` (m/s) within the
        acceleration and jerk limits."""
        r = abs(rate_m_s)
        return max(RATE_PEAKS[0] * r / self.max_leg_acceleration_m_s2,
                   math.sqrt(RATE_PEAKS[1] * r / self.max_leg_jerk_m_s3))




class ReentryPath:
    """The blend from the held legs onto the reference, until it has joined it.

    Parameters
    ----------
    limits : ReentryLimits

    Attributes
    ----------
    gap_m : float
        The largest leg gap (m) at the last path's start.
    gap_s, rate_s : float
        The durations (s) its gap and the reference's velocity there need.
    """

    def __init__(self, limits: ReentryLimits = ReentryLimits()) -> None:
        self.limits = limits
        self._held: np.ndarray | None = None
        self._t0 = 0.0
        self.gap_m = self.gap_s = self.rate_s = 0.0

    @property
    def active(self) -> bool:
        return self._held is not None

    @property
    def duration_s(self) -> float:
        """``T`` (s): the longer of what the gap (:attr:`gap_s`) and the reference's velocity
        at the start (:attr:`rate_s`) need."""
        return max(self.gap_s, self.rate_s)

    def start(self, t_s: float, stroke_m, ref: LegReference) -> float:
        """Resume at ``t_s`` (s) with the legs at rest at ``stroke_m`` (m, (6,)); returns the
        duration (s), 0 when the gap is below ``min_gap_m`` (no path)."""
        held = np.array(stroke_m, dtype=float).reshape(6)
        g = float(np.max(np.abs(held - ref.stroke_m)))
        if not math.isfinite(g) or g < self.limits.min_gap_m:
            self._held, self.gap_s, self.rate_s = None, 0.0, 0.0
            return 0.0
        self._held, self._t0, self.gap_m = held, float(t_s), g
        self.gap_s = self.limits.gap_duration_s(g)
        self.rate_s = self.limits.rate_duration_s(float(np.max(np.abs(ref.velocity_m_s))))
        return self.duration_s

    def apply(self, t_s: float, ref: LegReference) -> LegReference:
        """The path at ``t_s`` (s), with its derivatives to jerk, for the reference ``ref``
        there; ``ref`` itself when no path is active, and once the path has joined it."""
        if self._held is None:
            return ref
        T = self.duration_s
        if t_s - self._t0 >= T:
            self._held = None
            return ref
        w, w1, w2, w3 = smoothstep7(t_s - self._t0, T)
        e = self._held - ref.stroke_m          # x_p = x_d + (1 - w) e; Leibniz for its rates
        v, a = ref.velocity_m_s, ref.acceleration_m_s2
        return LegReference(ref.stroke_m + (1.0 - w) * e, w * v - w1 * e, w * a + 2.0 * w1 * v - w2 * e,
                            w * ref.jerk_m_s3 + 3.0 * (w1 * a + w2 * v) - w3 * e)
