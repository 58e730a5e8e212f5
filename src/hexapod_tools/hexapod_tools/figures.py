"""Figures and the comparison report of runs, in the manner of Pi & Wang (2011), Figs. 4-11.

Uses matplotlib's object API with the Agg canvas (no pyplot, no global backend switch,
no display needed).  Every figure marks the disturbance onset with a dashed line.

* ``position_errors.png``   x, y, z errors (true - desired) in mm vs time
* ``orientation_errors.png`` roll, pitch, yaw errors in degrees
* ``leg_errors.png``        stroke errors of the six legs in mm
* ``parameter_estimates.png`` theta_1..theta_4 of all legs with their bounds
* ``leg_forces.png``        load-cell forces and the external disturbance, kN
* ``valve_inputs.png``      servo-valve inputs u, V
* ``adaptation_ratios.png`` (:func:`write_ratio_figure`, runs that know the true theta)
  theta_hat1/theta_hat4 and theta_hat3/theta_hat4 of all legs against the true ratios

:func:`write_comparison_figure` overlays the controllers of one scenario;
:func:`write_paper_figure` draws one of the paper's comparison figures (Figs. 4-11, 13-16,
18): the quantities it shows, one panel each, every run given overlaid.
"""
from __future__ import annotations

import math
import os
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .results import POSE_AXES, RATIO_NAMES, RunRecord, estimate_ratios, pose_error

__all__ = ['write_figures', 'write_comparison_figure', 'write_paper_figure', 'write_ratio_figure',
           'write_comparison_markdown', 'FIGURE_NAMES', 'PAPER_QUANTITIES', 'RATIO_FIGURE']

FIGURE_NAMES = (
    'position_errors.png',
    'orientation_errors.png',
    'leg_errors.png',
    'parameter_estimates.png',
    'leg_forces.png',
    'valve_inputs.png',
)
_MAX_POINTS = 20000
_LEG_COLOURS = ('C0', 'C1', 'C2', 'C3', 'C4', 'C5')


def _decimate(n: int) -> slice:
    return slice(None, None, max(1, int(math.ceil(n / _MAX_POINTS))))


def _new(nrows: int, title: str, height: float = 2.2) -> tuple[Figure, Any]:
    fig = Figure(figsize=(8.0, 1.0 + height * nrows), layout='constrained')
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, 1, sharex=True, squeeze=False)[:, 0]
    fig.suptitle(title)
    return fig, axes


def _finish(fig: Figure, axes: Any, record: RunRecord, path: pathlib.Path) -> pathlib.Path:
    for ax in axes:
        if record.disturbance_onset_s is not None:
            ax.axvline(record.disturbance_onset_s, color='k', ls='--', lw=0.8)
        ax.grid(True, lw=0.3)
    axes[-1].set_xlabel('time (s)')
    fig.savefig(path, dpi=100)
    return path


def write_figures(record: RunRecord, out_dir: str | os.PathLike) -> list[pathlib.Path]:
    """Write the PNG figures of ``record`` into ``out_dir`` (created); return their paths."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sl = _decimate(record.n_steps)
    t = record.t_s[sl]
    label = f'{record.controller}, {record.scenario}'
    err = pose_error(record)[sl]
    paths: list[pathlib.Path] = []

    fig, axes = _new(3, f'Platform position errors ({label})')
    for ax, (key, idx, _) in zip(axes, POSE_AXES[:3]):
        ax.plot(t, err[:, idx] * 1e3, lw=0.8)
        ax.set_ylabel(f'{key[0]} error (mm)')
    paths.append(_finish(fig, axes, record, out / FIGURE_NAMES[0]))

    fig, axes = _new(3, f'Platform orientation errors ({label})')
    for ax, (key, idx, factor) in zip(axes, POSE_AXES[3:]):
        ax.plot(t, err[:, idx] * factor, lw=0.8)
        ax.set_ylabel(f'{key[:-4]} error (deg)')
    paths.append(_finish(fig, axes, record, out / FIGURE_NAMES[1]))

    fig, axes = _new(1, f'Leg stroke errors ({label})', height=3.0)
    e_leg = (record.stroke_true_m - record.stroke_desired_m)[sl] * 1e3
    for i in range(6):
        axes[0].plot(t, e_leg[:, i], lw=0.8, color=_LEG_COLOURS[i], label=f'leg {i + 1}')
    axes[0].set_ylabel('x_L - x_Ld (mm)')
    axes[0].legend(ncol=6, fontsize='small', loc='upper right')
    paths.append(_finish(fig, axes, record, out / FIGURE_NAMES[2]))

    fig, axes = _new(4, f'Parameter estimates ({label})')
    th = record.theta_hat[sl]
    for j, ax in enumerate(axes):
        for i in range(6):
            ax.plot(t, th[:, i, j], lw=0.8, color=_LEG_COLOURS[i], label=f'leg {i + 1}')
        for bound in (record.theta_min[j], record.theta_max[j]):
            ax.axhline(bound, color='r', ls=':', lw=0.8)
        ax.set_ylabel(f'theta_{j + 1}')
    axes[0].legend(ncol=6, fontsize='small', loc='upper right')
    paths.append(_finish(fig, axes, record, out / FIGURE_NAMES[3]))

    fig, axes = _new(2, f'Leg forces ({label})')
    for i in range(6):
        axes[0].plot(t, record.load_force_n[sl, i] * 1e-3, lw=0.8, color=_LEG_COLOURS[i],
                     label=f'leg {i + 1}')
        axes[1].plot(t, record.disturbance_n[sl, i] * 1e-3, lw=0.8, color=_LEG_COLOURS[i])
    axes[0].set_ylabel('load cell (kN)')
    axes[1].set_ylabel('disturbance d (kN)')
    axes[0].legend(ncol=6, fontsize='small', loc='upper right')
    paths.append(_finish(fig, axes, record, out / FIGURE_NAMES[4]))

    fig, axes = _new(1, f'Servo-valve inputs ({label})', height=3.0)
    for i in range(6):
        axes[0].plot(t, record.valve_input[sl, i], lw=0.8, color=_LEG_COLOURS[i], label=f'leg {i + 1}')
    axes[0].set_ylabel('u (V)')
    axes[0].legend(ncol=6, fontsize='small', loc='upper right')
    paths.append(_finish(fig, axes, record, out / FIGURE_NAMES[5]))
    return paths


RATIO_FIGURE = 'adaptation_ratios.png'


def write_ratio_figure(record: RunRecord, theta_true, out_dir: str | os.PathLike,
                       start_s: float | None = None) -> pathlib.Path:
    """``adaptation_ratios.png`` in ``out_dir``: the ratios the law depends on,
    theta_hat1/theta_hat4 and theta_hat3/theta_hat4 per leg, the true ratios of
    ``theta_true`` (4,) dotted, the adaptation's start ``start_s`` (s) dash-dotted."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sl = _decimate(record.n_steps)
    t = record.t_s[sl]
    ratios = estimate_ratios(record.theta_hat[sl])           # (n, 6, 3)
    true = estimate_ratios(theta_true)
    fig, axes = _new(2, f'Estimated ratios ({record.controller}, {record.scenario})')
    for ax, j in zip(axes, (0, 2)):
        for i in range(6):
            ax.plot(t, ratios[:, i, j], lw=0.8, color=_LEG_COLOURS[i], label=f'leg {i + 1}')
        ax.axhline(true[j], color='k', ls=':', lw=1.0, label='true')
        if start_s is not None:
            ax.axvline(start_s, color='g', ls='-.', lw=0.8)
        ax.set_ylabel(RATIO_NAMES[j])
    axes[0].legend(ncol=7, fontsize='small', loc='upper right')
    return _finish(fig, axes, record, out / RATIO_FIGURE)


COMPARISON_NAME = 'comparison.png'


def _error_unit(key: str, factor: float) -> tuple[float, str]:
    """Scale from record units and unit of a POSE_AXES error in the figures: mm, deg."""
    return (1e3, 'mm') if key.endswith('_m') else (factor, 'deg')


#: panel name -> (POSE_AXES key or theta index, y label): what write_paper_figure draws
PAPER_QUANTITIES: dict[str, tuple[str | int, str]] = {
    'x': ('x_m', 'x error (mm)'), 'y': ('y_m', 'y error (mm)'), 'z': ('z_m', 'z error (mm)'),
    'psi_x': ('roll_deg', 'psi_x error (deg)'), 'psi_y': ('pitch_deg', 'psi_y error (deg)'),
    'psi_z': ('yaw_deg', 'psi_z error (deg)'),
    'theta_1': (0, 'theta_hat_1'), 'theta_2': (1, 'theta_hat_2'),
    'theta_3': (2, 'theta_hat_3'), 'theta_4': (3, 'theta_hat_4'),
}


def write_comparison_figure(records, path: str | os.PathLike) -> pathlib.Path:
    """The controllers of one scenario overlaid: x, y, z errors (mm) and roll, pitch, yaw
    errors (deg) against time, the disturbance onset dashed (the paper's comparison
    figures, Figs. 4-9). ValueError if the records are not of one scenario and clock."""
    records = list(records)
    if not records:
        raise ValueError('no records to compare')
    first = records[0]
    for r in records[1:]:
        if r.scenario != first.scenario or r.n_steps != first.n_steps or r.control_period_s != first.control_period_s:
            raise ValueError(f'records of different runs: {first.scenario} ({first.n_steps} steps) and '
                             f'{r.scenario} ({r.n_steps} steps)')
    fig = Figure(figsize=(11.0, 6.0), layout='constrained')
    FigureCanvasAgg(fig)
    grid = fig.subplots(3, 2, sharex=True)
    fig.suptitle(f'Tracking errors, {first.scenario} (true - desired)')
    sl = _decimate(first.n_steps)
    t = first.t_s[sl]
    for r in records:
        err = pose_error(r)[sl]
        for k, (key, idx, factor) in enumerate(POSE_AXES):
            ax = grid[k % 3, k // 3]
            scale, unit = _error_unit(key, factor)
            ax.plot(t, err[:, idx] * scale, lw=0.7, label=r.controller)
            ax.set_ylabel(f'{key.split("_")[0]} ({unit})')
    for ax in grid.ravel():
        if first.disturbance_onset_s is not None:
            ax.axvline(first.disturbance_onset_s, color='k', ls='--', lw=0.8)
        ax.grid(True, lw=0.3)
    for ax in grid[-1]:
        ax.set_xlabel('time (s)')
    grid[0, 0].legend(fontsize='small', loc='upper left')
    path = pathlib.Path(path)
    fig.savefig(path, dpi=90)
    return path


def write_paper_figure(records: Sequence[RunRecord], quantities: Sequence[str], title: str,
                       path: str | os.PathLike, labels: Sequence[str] | None = None) -> pathlib.Path:
    """One of the paper's comparison figures: a panel per quantity against time (s), every
    record overlaid, each record's disturbance onset dashed.

    Parameters
    ----------
    records : sequence of RunRecord
        The runs, each drawn against its own ``t_s`` (they need not be of one length).
    quantities : sequence of str
        Keys of :data:`PAPER_QUANTITIES`: pose errors (true - desired; mm for x, y, z, deg
        for psi_x, psi_y, psi_z), or ``theta_j`` (the estimate of every leg, the record's
        bounds dotted).
    title : str
        The figure's title.
    path : str or os.PathLike
        The PNG written.
    labels : sequence of str, optional
        The legend name of each record (default: its controller).

    Returns
    -------
    pathlib.Path
        ``path``.  ValueError for no records or an unknown quantity.
    """
    records = list(records)
    if not records:
        raise ValueError('no records to draw')
    unknown = [q for q in quantities if q not in PAPER_QUANTITIES]
    if unknown or not quantities:
        raise ValueError(f'quantities must be among {", ".join(PAPER_QUANTITIES)}, got {list(quantities)}')
    labels = [r.controller for r in records] if labels is None else list(labels)
    if len(labels) != len(records):
        raise ValueError(f'{len(labels)} labels for {len(records)} records')
    fig, axes = _new(len(quantities), title, height=1.9)
    factors = {key: factor for key, _, factor in POSE_AXES}
    index = {key: idx for key, idx, _ in POSE_AXES}
    onsets = sorted({r.disturbance_onset_s for r in records if r.disturbance_onset_s is not None})
    for ax, q in zip(axes, quantities):
        what, ylabel = PAPER_QUANTITIES[q]
        for n, (r, label) in enumerate(zip(records, labels)):
            sl = _decimate(r.n_steps)
            t = r.t_s[sl]
            if isinstance(what, str):
                scale, _ = _error_unit(what, factors[what])
                ax.plot(t, pose_error(r)[sl, index[what]] * scale, lw=0.7, label=label,
                        color=f'C{n}')
            else:
                for i in range(6):
                    ax.plot(t, r.theta_hat[sl, i, what], lw=0.7, color=_LEG_COLOURS[i],
                            label=f'leg {i + 1}' if len(records) == 1 else f'{label}, leg {i + 1}')
                for bound in (r.theta_min[what], r.theta_max[what]):
                    ax.axhline(bound, color='r', ls=':', lw=0.8)
        ax.set_ylabel(ylabel)
        for onset in onsets:
            ax.axvline(onset, color='k', ls='--', lw=0.8)
        ax.grid(True, lw=0.3)
    axes[0].legend(ncol=6, fontsize='small', loc='upper left')
    axes[-1].set_xlabel('time (s)')
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    return path


def _fmt(stats: Mapping[str, Any] | None, key: str, scale: float) -> str:
    if stats is None:
        return '-'
    return f'{stats[key] * scale:.4g}'


def write_comparison_markdown(
    metrics_list: Sequence[Mapping[str, Any]],
    figure_paths: Sequence[Sequence[str | os.PathLike]] | Mapping[str, Sequence[str | os.PathLike]],
    path: str | os.PathLike,
    preamble: str = '',
) -> pathlib.Path:
    """Write ``report.md`` comparing runs (one row per run: controller, scenario).

    ``preamble`` (Markdown, e.g. the claims table) opens the file when given.

    Two tables, max |error| and RMS error, with a column per axis and side of the
    disturbance onset (positions in mm, angles in degrees; '-' where a side is empty or
    there is no disturbance), then leg error, real-time factor and links to the figures.
    ``figure_paths`` is either a list aligned with ``metrics_list`` or a mapping from the
    controller name to its figures; links are written relative to ``path``'s directory.
    """
    out = pathlib.Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(figure_paths, Mapping):
        figs = [list(figure_paths.get(m['controller'], ())) for m in metrics_list]
    else:
        figs = [list(f) for f in figure_paths]
        if len(figs) != len(metrics_list):
            raise ValueError(f'figure_paths has {len(figs)} entries for {len(metrics_list)} runs')

    axes = [(key, 1e3 if key.endswith('_m') else 1.0,
             key[:-2] + ' (mm)' if key.endswith('_m') else key[:-4] + ' (deg)')
            for key, _, _ in POSE_AXES]
    header = '| controller | scenario | ' + ' | '.join(
        f'{name} {side}' for _, _, name in axes for side in ('before', 'after')) + ' |'
    sep = '|' + '---|' * (2 + 2 * len(axes))
    lines = [preamble.rstrip('\n'), ''] if preamble else []
    lines += ['# Controller comparison', '',
             'Errors are true minus desired platform pose; "before"/"after" split at the '
             'disturbance onset ("before" is the whole run without a disturbance).', '']
    for stat, title in (('max_abs', 'Maximum absolute error'), ('rms', 'RMS error')):
        lines += [f'## {title}', '', header, sep]
        for m in metrics_list:
            cells = [str(m['controller']), str(m['scenario'])]
            for key, scale, _ in axes:
                entry = m['pose_error'][key]
                cells += [_fmt(entry['before'], stat, scale), _fmt(entry['after'], stat, scale)]
            lines.append('| ' + ' | '.join(cells) + ' |')
        lines.append('')
    lines += ['## Runs', '', '| controller | scenario | duration (s) | max leg error (mm) | '
              'real-time factor |', '|---|---|---|---|---|']
    for m in metrics_list:
        lines.append(f"| {m['controller']} | {m['scenario']} | {m['duration_s']:.4g} | "
                     f"{m['leg_error_max_m'] * 1e3:.4g} | {m['real_time_factor']:.3g} |")
    lines.append('')
    for m, fl in zip(metrics_list, figs):
        if not fl:
            continue
        lines += [f"## Figures: {m['controller']} ({m['scenario']})", '']
        for f in fl:
            rel = os.path.relpath(pathlib.Path(f).resolve(), out.parent.resolve())
            lines.append(f'![{pathlib.Path(f).stem}]({pathlib.Path(rel).as_posix()})')
        lines.append('')
    out.write_text('\n'.join(lines))
    return out
