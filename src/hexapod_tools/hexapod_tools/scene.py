"""The platform as a 3-D scene, without ROS: joints, legs, force colours, end-stop warnings.

What the marker node (``markers_node``), the live Foxglove server (``foxglove_live``) and
the report's animation (``animation``) draw, computed once here from a pose and the six
leg forces. Every position comes from the kinematics (:func:`hexapod_kinematics.leg_vectors`),
so a leg drawn here is the leg the plant and the controller see: its length is the IK
leg length.

Colour scale of leg force (:func:`force_color`), linear in RGB: blue ``(0, 0, 1)`` at
``-F_max`` (tension), white ``(1, 1, 1)`` at 0, red ``(1, 0, 0)`` at ``+F_max`` (push),
clipped beyond; ``F_max`` defaults to :data:`DEFAULT_FORCE_MAX_N`, the load cells' 10 kN
range. A leg within ``margin_m`` of either end stop is flagged (:attr:`Scene.near_end_stop`).
The reference pose is drawn as a translucent ghost (:data:`GHOST_ALPHA`).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from hexapod_kinematics.geometry import Geometry
from hexapod_kinematics.kinematics import leg_vectors, quaternion_from_rotation, rotation_matrix

__all__ = ['DEFAULT_FORCE_MAX_N', 'DEFAULT_END_STOP_MARGIN_M', 'GHOST_ALPHA', 'WARNING_RGBA',
           'Scene', 'force_color', 'build_scene', 'StampDecimator', 'PoseHistory', 'ReferencePairing', 'SceneFeed']

#: Default |F| of the colour scale's ends (N): the load cells' range (config/plant.yaml).
DEFAULT_FORCE_MAX_N = 1.0e4
#: Default distance from an end stop that flags a leg (m): the kinematics node's margin.
DEFAULT_END_STOP_MARGIN_M = 0.01
#: Opacity of the reference pose's ghost.
GHOST_ALPHA = 0.3
#: Colour of a joint whose leg is near an end stop (RGBA, amber).
WARNING_RGBA = (1.0, 0.75, 0.0, 1.0)
#: How every view draws a scene: its frame, line widths and sphere sizes (m), colours (RGBA).
FRAME = 'base'
LEG_WIDTH_M = 0.05
OUTLINE_WIDTH_M = 0.02
JOINT_DIAMETER_M = 0.08
JOINT_RGBA = (0.6, 0.6, 0.6, 1.0)
BASE_RGBA = (0.35, 0.35, 0.35, 1.0)
PLATFORM_RGBA = (0.8, 0.8, 0.8, 1.0)
GHOST_RGBA = (0.2, 1.0, 0.4, GHOST_ALPHA)


def force_color(force_n, f_max_n: float = DEFAULT_FORCE_MAX_N) -> np.ndarray:
    """RGBA of leg forces on the blue-white-red scale.

    Parameters
    ----------
    force_n : array_like, shape (n,)
        Leg forces (N), push positive (as ``PlantTruth.load_force_n``).
    f_max_n : float
        Force at the scale's ends (N), > 0: ``-f_max_n`` is blue, ``+f_max_n`` red.

    Returns
    -------
    rgba : ndarray, shape (n, 4)
        Components in [0, 1]; alpha 1. Non-finite forces are grey (0.5, 0.5, 0.5).
    """
    if not np.isfinite(f_max_n) or f_max_n <= 0:
        raise ValueError(f'f_max_n must be a finite force > 0 (N), got {f_max_n!r}')
    f = np.atleast_1d(np.asarray(force_n, dtype=float))
    s = np.clip(f / f_max_n, -1.0, 1.0)
    rgba = np.ones((f.size, 4))
    neg = s < 0
    # tension: white -> blue by lowering red and green; push: white -> red by lowering green and blue
    rgba[neg, 0] = 1.0 + s[neg]
    rgba[neg, 1] = 1.0 + s[neg]
    pos = s > 0
    rgba[pos, 1] = 1.0 - s[pos]
    rgba[pos, 2] = 1.0 - s[pos]
    bad = ~np.isfinite(f)
    rgba[bad, :3] = 0.5
    return rgba


@dataclass(frozen=True)
class Scene:
    """The platform at one pose, in the base frame ``{B}`` (m).

    Attributes
    ----------
    pose : ndarray, shape (6,)
        ``X = [x, y, z, psi_x, psi_y, psi_z]`` (m, rad).
    base_joints_m : ndarray, shape (6, 3)
        ``a_i``: each leg's lower end.
    platform_joints_m : ndarray, shape (6, 3)
        ``p + R b_i``: each leg's upper end.
    leg_lengths_m : ndarray, shape (6,)
        Joint-to-joint distances (= the IK leg lengths ``q``).
    stroke_m : ndarray, shape (6,)
        ``x_L = q - q0``.
    near_end_stop : ndarray of bool, shape (6,)
        ``x_L < margin`` or ``x_L > L - margin``.
    force_n : ndarray, shape (6,)
        The leg forces drawn (N); NaN when none were given.
    leg_rgba : ndarray, shape (6, 4)
        :func:`force_color` of ``force_n``.
    orientation_xyzw : tuple of 4 float
        The platform's orientation as a unit quaternion (x, y, z, w).
    """

    pose: np.ndarray
    base_joints_m: np.ndarray
    platform_joints_m: np.ndarray
    leg_lengths_m: np.ndarray
    stroke_m: np.ndarray
    near_end_stop: np.ndarray
    force_n: np.ndarray
    leg_rgba: np.ndarray
    orientation_xyzw: tuple[float, float, float, float]

    @property
    def leg_segments_m(self) -> np.ndarray:
        """Leg endpoints, shape (6, 2, 3): ``[i, 0]`` the base joint, ``[i, 1]`` the platform joint (m)."""
        return np.stack([self.base_joints_m, self.platform_joints_m], axis=1)


def build_scene(geom: Geometry, pose, force_n=None, *, f_max_n: float = DEFAULT_FORCE_MAX_N,
                margin_m: float = DEFAULT_END_STOP_MARGIN_M) -> Scene:
    """The scene of pose ``pose`` with leg forces ``force_n``.

    Parameters
    ----------
    geom : Geometry
    pose : array_like, shape (6,)
        Platform pose X (m, rad).
    force_n : array_like, shape (6,), optional
        Leg forces (N), push positive; None draws the legs grey (NaN forces).
    f_max_n : float
        The colour scale's end (N), see :func:`force_color`.
    margin_m : float
        Distance from an end stop that flags a leg (m), >= 0.

    Returns
    -------
    Scene
    """
    X = np.asarray(pose, dtype=float).reshape(6)
    if not margin_m >= 0:
        raise ValueError(f'margin_m must be >= 0 (m), got {margin_m!r}')
    legs = leg_vectors(geom, X)                       # (6, 3) base joint -> platform joint
    base = np.array(geom.base_joints_m, dtype=float)
    lengths = np.linalg.norm(legs, axis=1)
    stroke = lengths - geom.q0_m
    near = (stroke < margin_m) | (stroke > geom.stroke_m - margin_m)
    f = np.full(6, np.nan) if force_n is None else np.asarray(force_n, dtype=float).reshape(6)
    return Scene(pose=X, base_joints_m=base, platform_joints_m=base + legs, leg_lengths_m=lengths,
                 stroke_m=stroke, near_end_stop=near, force_n=f, leg_rgba=force_color(f, f_max_n),
                 orientation_xyzw=quaternion_from_rotation(rotation_matrix(X[3:])))


class StampDecimator:
    """Picks about ``rate_hz`` samples a second out of a stream by their stamps.

    A sample is taken when its stamp is the first one at or past the next multiple of the
    period, so the same stream gives the same picks in lockstep (simulated stamps) and
    realtime (wall-clock stamps), whatever the arrival timing; samples going back in time
    (a restarted clock) restart the count.

    Parameters
    ----------
    rate_hz : float
        Samples per second of stamp time, > 0.
    """

    def __init__(self, rate_hz: float):
        if not np.isfinite(rate_hz) or rate_hz <= 0:
            raise ValueError(f'rate_hz must be > 0, got {rate_hz!r}')
        self.period_ns = int(round(1e9 / rate_hz))
        self._next_ns: int | None = None

    def take(self, stamp_ns: int) -> bool:
        """True if the sample stamped ``stamp_ns`` (integer ns) is to be used."""
        if self._next_ns is not None and self._next_ns - self.period_ns <= stamp_ns < self._next_ns:
            return False
        self._next_ns = (stamp_ns // self.period_ns + 1) * self.period_ns
        return True


class PoseHistory:
    """The last ``depth`` reference poses by stamp, to pair each true pose with its reference.

    Parameters
    ----------
    depth : int
        Poses kept (>= 1); at 500 Hz, 250 are 0.5 s.
    """

    def __init__(self, depth: int = 250):
        self._items: deque[tuple[int, np.ndarray]] = deque(maxlen=int(depth))

    def add(self, stamp_ns: int, pose) -> None:
        self._items.append((int(stamp_ns), np.asarray(pose, dtype=float).reshape(6)))

    @property
    def newest_ns(self) -> int | None:
        """The stamp of the pose added last (ns); None if empty."""
        return self._items[-1][0] if self._items else None

    def at(self, stamp_ns: int) -> np.ndarray | None:
        """The newest pose stamped at or before ``stamp_ns``, else the oldest one kept; None if empty."""
        best = None
        for t, pose in self._items:
            if t <= stamp_ns and (best is None or t >= best[0]):
                best = (t, pose)
        if best is None:
            return self._items[0][1] if self._items else None
        return best[1]


class ReferencePairing:
    """Pairs each picked sample with the reference pose of its stamp.

    The reference stream (setpoints) and the samples (truths) come on two topics, so
    either may arrive first. A sample is paired as soon as a reference stamped at or after
    it has arrived (the setpoints run ahead of the plant in lockstep, and at the same rate
    in realtime); until then it waits, at most until the next sample, which releases it
    with the newest reference there is (None if there is none).

    Parameters
    ----------
    depth : int
        Reference poses kept (:class:`PoseHistory`).
    """

    def __init__(self, depth: int = 250):
        self.references = PoseHistory(depth)
        self._pending: tuple[int, object] | None = None

    def _pair(self, t_ns: int, item) -> tuple[object, np.ndarray | None]:
        return item, self.references.at(t_ns)

    def add_reference(self, stamp_ns: int, pose) -> list[tuple[object, np.ndarray | None]]:
        """Add a reference pose; returns the waiting sample paired, if this releases it."""
        self.references.add(stamp_ns, pose)
        if self._pending is not None and stamp_ns >= self._pending[0]:
            t_ns, item = self._pending
            self._pending = None
            return [self._pair(t_ns, item)]
        return []

    def add_sample(self, stamp_ns: int, item) -> list[tuple[object, np.ndarray | None]]:
        """Add a picked sample; returns ``(item, reference pose or None)`` pairs ready now, in order."""
        out = []
        if self._pending is not None:
            out.append(self._pair(*self._pending))
            self._pending = None
        newest = self.references.newest_ns
        if newest is not None and newest >= stamp_ns:
            out.append(self._pair(stamp_ns, item))
        else:
            self._pending = (int(stamp_ns), item)
        return out


class SceneFeed:
    """The scenes a view shows, from the truth and reference streams.

    About ``rate_hz`` truths a second of their stamps (:class:`StampDecimator`), each
    paired with the reference pose of its stamp (:class:`ReferencePairing`) and built
    with :func:`build_scene`, the reference as a ghost without forces.

    Parameters
    ----------
    geom : Geometry
        Joint geometry.
    rate_hz : float
        Scenes per second of stamp time, > 0.
    f_max_n, margin_m : float
        The colour scale's end (N) and the end-stop flag's distance (m) of :func:`build_scene`.
    """

    def __init__(self, geom: Geometry, rate_hz: float, f_max_n: float = DEFAULT_FORCE_MAX_N,
                 margin_m: float = DEFAULT_END_STOP_MARGIN_M):
        self.geom, self.f_max_n, self.margin_m = geom, float(f_max_n), float(margin_m)
        self.decimator, self.pairing = StampDecimator(rate_hz), ReferencePairing()

    def _scenes(self, pairs) -> list[tuple[object, Scene, Scene | None]]:
        return [(truth, build_scene(self.geom, truth.pose, truth.load_force_n, f_max_n=self.f_max_n,
                                    margin_m=self.margin_m),
                 None if ref is None else build_scene(self.geom, ref, margin_m=self.margin_m))
                for truth, ref in pairs]

    def on_reference(self, stamp_ns: int, pose) -> list[tuple[object, Scene, Scene | None]]:
        """A reference pose (6,) stamped ``stamp_ns``: ``(truth, scene, ghost)`` it releases."""
        return self._scenes(self.pairing.add_reference(stamp_ns, pose))

    def on_truth(self, stamp_ns: int, truth) -> list[tuple[object, Scene, Scene | None]]:
        """A truth sample (``.pose`` (6,), ``.load_force_n`` (6,) N) stamped ``stamp_ns``:
        ``(truth, scene, ghost or None)`` ready now, in order (none if it is not picked)."""
        if not self.decimator.take(stamp_ns):
            return []
        return self._scenes(self.pairing.add_sample(stamp_ns, truth))
