"""The rate-limited way back onto the reference after a safe state or a restart (no rclpy).

While the valves were held at u = 0 (watchdog, missing reference, a killed node) the
reference went on and the legs did not, so on resuming the law would close the gap at
the valves' full speed. Instead, from the resume at ``t0`` (``tau = t - t0``), the law
tracks ``x_d(t) + o(tau)``,

    o(tau) = o0 (1 - w(tau / T)) + o1 tau (1 - w(tau / T_v)),

``o0`` the legs minus the reference and ``o1`` minus its velocity at ``t0`` (the legs at
rest: a held valve holds them), ``w`` the septic smoothstep
(:func:`hexapod_kinematics.smoothstep7`, flat to third order at both ends): the path
starts at the legs with zero velocity and joins the reference with every derivative to
jerk continuous. The gap closes over ``T`` within ``max_leg_velocity_m_s`` and the
acceleration and jerk limits; the velocity is matched over ``T_v`` within the
acceleration and jerk limits. The durations follow from the closed-form peaks of the
two shapes' derivatives (:data:`GAP_PEAKS`, :data:`RATE_PEAKS`). Gaps below
``min_gap_m`` are joined at once (a normal start).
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


@dataclass(frozen=True)
class ReentryLimits:
    """How fast the re-entry path may close the gap and match the reference's velocity.

    Parameters
    ----------
    max_leg_velocity_m_s : float
        Largest |x'| of the gap-closing part of the offset (m/s), > 0.
    max_leg_acceleration_m_s2, max_leg_jerk_m_s3 : float
        Largest |x''|, |x'''| of each part of the offset, > 0.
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
        """The shortest ``T_v`` (s) matching a velocity ``rate_m_s`` (m/s) within the
        acceleration and jerk limits."""
        r = abs(rate_m_s)
        return max(RATE_PEAKS[0] * r / self.max_leg_acceleration_m_s2,
                   math.sqrt(RATE_PEAKS[1] * r / self.max_leg_jerk_m_s3))


class ReentryPath:
    """The offset the law adds to the reference until it has joined it.

    Parameters
    ----------
    limits : ReentryLimits
    """

    def __init__(self, limits: ReentryLimits = ReentryLimits()) -> None:
        self.limits = limits
        self._o0: np.ndarray | None = None
        self._o1 = np.zeros(6)
        self._t0 = 0.0
        self.gap_s = self.rate_s = 0.0

    @property
    def active(self) -> bool:
        return self._o0 is not None

    @property
    def duration_s(self) -> float:
        """How long the path lasts from its start (s)."""
        return max(self.gap_s, self.rate_s)

    def start(self, t_s: float, stroke_m, ref: LegReference) -> float:
        """Resume at ``t_s`` (s) with the legs at rest at ``stroke_m`` (m, (6,)); returns the
        duration (s), 0 when the gap is below ``min_gap_m`` (no path)."""
        gap = np.asarray(stroke_m, dtype=float).reshape(6) - ref.stroke_m
        g = float(np.max(np.abs(gap)))
        if not math.isfinite(g) or g < self.limits.min_gap_m:
            self._o0, self.gap_s, self.rate_s = None, 0.0, 0.0
            return 0.0
        self._o0, self._o1, self._t0 = gap, -ref.velocity_m_s, float(t_s)
        self.gap_s = self.limits.gap_duration_s(g)
        self.rate_s = self.limits.rate_duration_s(float(np.max(np.abs(self._o1))))
        return self.duration_s

    def apply(self, t_s: float, ref: LegReference) -> LegReference:
        """``ref`` with the offset at ``t_s`` (s) added (its derivatives too); ``ref`` itself
        when no path is active, and once the path has joined it."""
        if self._o0 is None:
            return ref
        tau = t_s - self._t0
        if tau >= self.duration_s:
            self._o0 = None
            return ref
        w = smoothstep7(tau, self.gap_s)
        o0 = self._o0
        o = [o0 * (1.0 - w[0]), -o0 * w[1], -o0 * w[2], -o0 * w[3]]
        if tau < self.rate_s:
            v = smoothstep7(tau, self.rate_s)   # the derivatives of tau (1 - v) by Leibniz
            o1 = self._o1
            o[0] = o[0] + o1 * tau * (1.0 - v[0])
            o[1] = o[1] + o1 * ((1.0 - v[0]) - tau * v[1])
            o[2] = o[2] - o1 * (2.0 * v[1] + tau * v[2])
            o[3] = o[3] - o1 * (3.0 * v[2] + tau * v[3])
        return LegReference(ref.stroke_m + o[0], ref.velocity_m_s + o[1], ref.acceleration_m_s2 + o[2],
                            ref.jerk_m_s3 + o[3])
