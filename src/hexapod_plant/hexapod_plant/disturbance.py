"""External load scenarios: a per-leg force d(t) (N, push positive), ``tau_r = J^T d``.

* ``none``: d = 0.
* ``paper`` (eq. 43): 0 for t < onset_s (60 s), ``amplitude_n sin(omega t)`` with
  2500 N and omega = pi rad/s for t >= onset_s, the same in every actuator.
* ``payload_step``: a point mass ``mass_kg`` set on the platform origin (its centre of
  mass) at ``t0_s``.  Only its weight is modelled (its inertia is not: the plant's
  mass matrix stays the platform's), so ``tau_r = [0, 0, m g, 0, 0, 0]`` and the leg
  forces are ``d = J^{-T} tau_r`` at the current pose.  An optional ``ramp_s`` > 0
  blends it in linearly (0 = a true step).
* ``random``: seeded band-limited noise, each leg an independent sum of
  ``n_components`` sinusoids with frequencies uniform in ``[0, bandwidth_hz]`` and
  random phases, scaled to standard deviation ``std_n``; analytic in t (so the
  integrator sees a smooth function), identical for the same seed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from typing import Mapping

import numpy as np

from . import kernels as _k

G0 = 9.80665


@dataclass(frozen=True)
class DisturbanceSpec:
    kind: str = "none"
    onset_s: float = 60.0
    amplitude_n: float = 2500.0
    omega_rad_s: float = math.pi
    mass_kg: float = 0.0
    t0_s: float = 0.0
    ramp_s: float = 0.0
    std_n: float = 0.0
    bandwidth_hz: float = 5.0
    n_components: int = 32
    seed: int = 0

    def __post_init__(self):
        if self.kind not in ("none", "paper", "payload_step", "random"):
            raise ValueError(f"DisturbanceSpec.kind must be none|paper|payload_step|random, got {self.kind!r}")
        for n in ("onset_s", "amplitude_n", "omega_rad_s", "mass_kg", "t0_s", "ramp_s", "std_n", "bandwidth_hz"):
            v = getattr(self, n)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"DisturbanceSpec.{n} must be finite, got {v!r}")
        for n in ("mass_kg", "ramp_s", "std_n", "bandwidth_hz"):
            if getattr(self, n) < 0:
                raise ValueError(f"DisturbanceSpec.{n} must be >= 0")
        if not isinstance(self.n_components, int) or self.n_components < 1:
            raise ValueError("DisturbanceSpec.n_components must be an int >= 1")


class Disturbance:
    """Evaluates d(t, J) for a :class:`DisturbanceSpec`."""

    needs_jacobian = False

    def __init__(self, spec: DisturbanceSpec | None = None, g: float = G0):
        self.spec = spec or DisturbanceSpec()
        s = self.spec
        self.kind = s.kind
        self._zero = np.zeros(6)
        self.needs_jacobian = s.kind == "payload_step"
        self._g = g
        dist = np.zeros((2, 6, 1))
        rand_amp = 0.0
        if s.kind == "random":
            rng = np.random.default_rng(s.seed)
            n = s.n_components
            dist = np.empty((2, 6, n))
            dist[0] = 2 * math.pi * rng.uniform(0.0, s.bandwidth_hz, size=(6, n))
            dist[1] = rng.uniform(0.0, 2 * math.pi, size=(6, n))
            rand_amp = s.std_n * math.sqrt(2.0 / n)
        self._kind_code = {"none": _k.D_NONE, "paper": _k.D_PAPER, "payload_step": _k.D_PAYLOAD,
                           "random": _k.D_RANDOM}[s.kind]
        dprm = np.zeros(_k.N_DPRM)
        dprm[[_k.DP_KIND, _k.DP_ONSET, _k.DP_AMP, _k.DP_OMEGA, _k.DP_MASS, _k.DP_T0, _k.DP_RAMP, _k.DP_G,
              _k.DP_RAND_AMP]] = (self._kind_code, s.onset_s, s.amplitude_n, s.omega_rad_s, s.mass_kg, s.t0_s,
                                  s.ramp_s, g, rand_amp)
        dprm.setflags(write=False)
        dist.setflags(write=False)
        self._dprm, self._dist = dprm, dist

    def packed(self):
        """(dprm (N_DPRM,), dist (2, 6, n)) for :func:`hexapod_plant.kernels.disturbance_force`."""
        return self._dprm, self._dist

    def __call__(self, t: float, J: np.ndarray | None = None) -> np.ndarray:
        """Per-leg load d (6,) N at time t (s); J (6, 6) the leg Jacobian (needed by payload_step)."""
        if self._kind_code == _k.D_NONE:
            return self._zero
        Jm = np.eye(6) if J is None else np.ascontiguousarray(J, dtype=float)
        if self.needs_jacobian and J is None:
            raise ValueError("Disturbance: payload_step needs the leg Jacobian J")
        d = np.empty(6)
        _k.disturbance_force(float(t), Jm, self._dprm, self._dist, d)
        return d


def onset_s(spec: DisturbanceSpec) -> float | None:
    """When the disturbance starts (s): the split of reported errors into before/after.

    None for ``none``; ``onset_s`` for ``paper``; ``t0_s`` for ``payload_step``; 0 for
    ``random`` (it acts from the start).
    """
    if spec.kind == "none":
        return None
    if spec.kind == "paper":
        return float(spec.onset_s)
    if spec.kind == "payload_step":
        return float(spec.t0_s)
    return 0.0


def make_disturbance(spec) -> Disturbance:
    """From a Disturbance, a DisturbanceSpec, a dict (``kind`` + fields), a name, or None."""
    if spec is None:
        return Disturbance(DisturbanceSpec())
    if isinstance(spec, Disturbance):
        return spec
    if isinstance(spec, DisturbanceSpec):
        return Disturbance(spec)
    if isinstance(spec, str):
        return Disturbance(load_disturbance_spec(spec))
    if isinstance(spec, Mapping):
        return Disturbance(DisturbanceSpec(**spec))
    raise ValueError(f"cannot make a disturbance from {type(spec).__name__}")


def load_disturbance_spec(name: str, path: str | None = None) -> DisturbanceSpec:
    """A named scenario from the ``disturbances`` section of ``config/plant.yaml``."""
    import os

    from .params import default_config_path, load_config
    path = path or default_config_path()
    table = load_config(path).get("disturbances", {}) if os.path.exists(path) else {}
    if name in table:
        return DisturbanceSpec(**table[name])
    if name in ("none", "paper", "payload_step", "random"):
        return DisturbanceSpec(kind=name)
    raise ValueError(f"unknown disturbance scenario {name!r}")
