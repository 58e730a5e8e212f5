"""The platform's motion from a run record: a GIF and one summary figure (matplotlib).

Each frame (:class:`PlatformFrame`) shows the platform at step k in 3-D, its legs
coloured by the true leg force on the scale of :func:`hexapod_tools.scene.force_color`
(blue tension, white 0, red push, at +-``f_max_n``), joints of a leg near an end stop
amber, the desired pose as a translucent green ghost, and below it the six legs' tracking
errors ``x_L - x_Ld`` (true stroke minus reference, mm) over the run with a cursor at
``t_k``. :func:`write_animation` writes frames evenly spread over the run with
matplotlib's PillowWriter; :func:`write_summary_figure` one frame, at the step of the
largest leg error. The report writes both with ``--animation``.
"""
from __future__ import annotations

import os
import pathlib

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hexapod_kinematics.geometry import Geometry

from .results import RunRecord
from .scene import DEFAULT_END_STOP_MARGIN_M, DEFAULT_FORCE_MAX_N, GHOST_ALPHA, WARNING_RGBA, build_scene

__all__ = ['PlatformFrame', 'frame_steps', 'write_animation', 'write_summary_figure',
           'ANIMATION_NAME', 'SUMMARY_NAME']

ANIMATION_NAME = 'platform.gif'
SUMMARY_NAME = 'platform.png'
_RING = [0, 1, 2, 3, 4, 5, 0]
_JOINT_RGBA = (0.45, 0.45, 0.45, 1.0)
_GHOST_RGBA = (0.1, 0.7, 0.3, GHOST_ALPHA)


def frame_steps(n_steps: int, max_frames: int) -> np.ndarray:
    """Steps of the frames: at most ``max_frames`` (>= 2), evenly spread, first and last included."""
    if n_steps < 1 or max_frames < 2:
        raise ValueError(f'need n_steps >= 1 and max_frames >= 2, got {n_steps}, {max_frames}')
    return np.unique(np.round(np.linspace(0, n_steps - 1, min(n_steps, max_frames))).astype(int))


class PlatformFrame:
    """A figure of the platform (top) and the leg tracking errors (bottom), redrawn per step.

    Parameters
    ----------
    record : RunRecord
        ``pose_true``, ``pose_desired``, ``load_force_n``, ``stroke_true_m``,
        ``stroke_desired_m`` and ``t_s`` are drawn.
    geom : Geometry
    f_max_n : float
        End of the force colour scale (N).
    margin_m : float
        End-stop warning distance (m).
    size_in : (float, float)
        Figure size (inches).
    """

    def __init__(self, record: RunRecord, geom: Geometry, *, f_max_n: float = DEFAULT_FORCE_MAX_N,
                 margin_m: float = DEFAULT_END_STOP_MARGIN_M, size_in=(5.0, 6.0)):
        self.record, self.geom, self.f_max_n, self.margin_m = record, geom, f_max_n, margin_m
        self.fig = Figure(figsize=size_in, layout='constrained')
        FigureCanvasAgg(self.fig)
        grid = self.fig.add_gridspec(2, 1, height_ratios=(3.0, 1.2))
        ax = self.ax3d = self.fig.add_subplot(grid[0], projection='3d')
        base = np.asarray(geom.base_joints_m)
        r = float(np.max(np.linalg.norm(base[:, :2], axis=1))) * 1.1
        ax.set(xlim=(-r, r), ylim=(-r, r), zlim=(0.0, float(geom.neutral_pose[2]) + 0.5),
               xlabel='x (m)', ylabel='y (m)', zlabel='z (m)')
        ax.set_box_aspect((1.0, 1.0, (float(geom.neutral_pose[2]) + 0.5) / (2 * r)))
        ax.view_init(elev=18.0, azim=-60.0)
        self.legs = [ax.plot([], [], [], lw=4.0, solid_capstyle='round')[0] for _ in range(6)]
        self.base_line, = ax.plot([], [], [], color=_JOINT_RGBA, lw=1.5)
        self.platform_line, = ax.plot([], [], [], color=(0.2, 0.2, 0.2), lw=2.0)
        self.ghost_line, = ax.plot([], [], [], color=_GHOST_RGBA, lw=2.0, ls='--')
        self.joints = ax.scatter(np.zeros(12), np.zeros(12), np.zeros(12), s=18, depthshade=False)
        self.title = ax.set_title('', fontsize=9)
        # the force scale as a colour bar: a colormap linear in RGB through the scale's three points
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import LinearSegmentedColormap, Normalize
        cmap = LinearSegmentedColormap.from_list('leg_force', [(0, 0, 1), (1, 1, 1), (1, 0, 0)])
        bar = self.fig.colorbar(ScalarMappable(Normalize(-f_max_n / 1e3, f_max_n / 1e3), cmap), ax=ax,
                                shrink=0.6, pad=0.1)
        bar.set_label('leg force (kN)')

        e = (record.stroke_true_m - record.stroke_desired_m) * 1e3
        self.err_ax = self.fig.add_subplot(grid[1])
        for i in range(6):
            self.err_ax.plot(record.t_s, e[:, i], lw=0.8, label=f'leg {i + 1}')
        self.err_ax.set(xlabel='time (s)', ylabel='x_L - x_Ld (mm)')
        self.err_ax.grid(True, lw=0.3)
        self.err_ax.legend(ncol=6, fontsize=6, loc='upper center', handlelength=1.0, columnspacing=0.8)
        self.cursor = self.err_ax.axvline(record.t_s[0], color='k', lw=0.8)

    def draw(self, k: int):
        """Set every artist to step ``k``; returns the step's :class:`~hexapod_tools.scene.Scene`."""
        rec = self.record
        scene = build_scene(self.geom, rec.pose_true[k], rec.load_force_n[k], f_max_n=self.f_max_n,
                            margin_m=self.margin_m)
        ghost = build_scene(self.geom, rec.pose_desired[k], margin_m=self.margin_m)
        for line, seg, rgba in zip(self.legs, scene.leg_segments_m, scene.leg_rgba):
            line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
            line.set_color(tuple(rgba))
            # a white (unloaded) leg on a white background: a thin dark edge keeps it visible
            line.set_path_effects(_outline())
        for line, pts in ((self.base_line, scene.base_joints_m), (self.platform_line, scene.platform_joints_m),
                          (self.ghost_line, ghost.platform_joints_m)):
            ring = pts[_RING]
            line.set_data_3d(ring[:, 0], ring[:, 1], ring[:, 2])
        pts = np.vstack([scene.base_joints_m, scene.platform_joints_m])
        self.joints._offsets3d = (pts[:, 0], pts[:, 1], pts[:, 2])
        warn = np.concatenate([scene.near_end_stop, scene.near_end_stop])
        self.joints.set_color([WARNING_RGBA if w else _JOINT_RGBA for w in warn])
        self.title.set_text(f'{rec.controller} / {rec.scenario}\nt = {rec.t_s[k]:.2f} s')
        self.cursor.set_xdata([rec.t_s[k], rec.t_s[k]])
        return scene


def _outline():
    from matplotlib import patheffects
    return [patheffects.Stroke(linewidth=5.0, foreground=(0.3, 0.3, 0.3)), patheffects.Normal()]


def _geometry(geom: Geometry | None) -> Geometry:
    if geom is not None:
        return geom
    from .simulate import _geometry as workspace_geometry
    return workspace_geometry()


def write_animation(record: RunRecord, path: str | os.PathLike, *, geom: Geometry | None = None,
                    fps: int = 10, dpi: int = 50, max_frames: int = 60, **frame_kw) -> pathlib.Path:
    """Write the run as a GIF of at most ``max_frames`` frames at ``fps`` (PillowWriter).

    Parameters
    ----------
    record : RunRecord
    path : path
        The ``.gif`` to write (parent created).
    geom : Geometry, optional
        Default: the workspace's ``config/geometry.yaml``.
    fps, dpi, max_frames : int
        Frame rate, resolution and frame count (frames evenly spread over the run).
    **frame_kw
        Passed to :class:`PlatformFrame` (``f_max_n``, ``margin_m``, ``size_in``).

    Returns
    -------
    pathlib.Path
    """
    from matplotlib.animation import PillowWriter

    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    frame = PlatformFrame(record, _geometry(geom), **frame_kw)
    writer = PillowWriter(fps=fps)
    with writer.saving(frame.fig, str(path), dpi):
        for k in frame_steps(record.n_steps, max_frames):
            frame.draw(int(k))
            writer.grab_frame()
    return path


def write_summary_figure(record: RunRecord, path: str | os.PathLike, *, geom: Geometry | None = None,
                         step: int | None = None, dpi: int = 80, **frame_kw) -> pathlib.Path:
    """Write one frame as a PNG: at ``step``, default the step of the largest |leg error|."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if step is None:
        step = int(np.argmax(np.max(np.abs(record.stroke_true_m - record.stroke_desired_m), axis=1)))
    frame = PlatformFrame(record, _geometry(geom), **frame_kw)
    frame.draw(step)
    frame.fig.savefig(path, dpi=dpi)
    return path
