"""The paper's claims, checked against runs: the claims table (ROS-free).

Every claim Pi & Wang (2011) make in Sections 4 (simulation), 5 (experiment) and 6
(conclusions) is a :class:`Claim`: its statement, the paper's figures, the runs it needs
(``(scenario, controller)`` pairs), the figure of ours that shows it
(:data:`PAPER_FIGURES`, drawn like the paper's page by
:func:`hexapod_tools.figures.write_paper_figure`), a rule and one line of why when it
does not hold.  A rule reads only the runs' metrics (:func:`hexapod_tools.results.compute_metrics`
dicts) and gives :class:`Check` s; the verdict is :data:`HOLDS` when every check passes,
:data:`IN_PART` when some do, :data:`FAILS` when none does.  A claim whose runs are
missing, or that needs the side of the disturbance onset a run did not reach, is
:data:`NOT_RUN`; a claim the paper states without a number to compare with is
:data:`NOT_JUDGED` (ours is still shown).

The tolerances are the project's acceptance targets for these claims: "the same
performance" is within :data:`SAME_FACTOR`, "significantly degraded" at least
:data:`DEGRADED_FACTOR` times the error.

Command line (``python -m hexapod_tools.claims``)::

    save DIR [DIR ...] --out FILE [--produced-by TEXT]   # the metrics.json under DIRs -> FILE
    readme [--runs FILE] [--readme README.md] [--check]   # the README's claims block from FILE

``readme`` rewrites the block between :data:`README_BEGIN` and :data:`README_END` (with
``--check``: exit status 1 when it differs; ``test_claims`` runs that on the repository).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import pathlib
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = ['HOLDS', 'IN_PART', 'FAILS', 'NOT_RUN', 'NOT_JUDGED', 'SAME_FACTOR', 'DEGRADED_FACTOR',
           'Check', 'Claim', 'PaperFigure', 'Row', 'CLAIMS', 'PAPER_FIGURES', 'runs_by_key',
           'evaluate', 'render_markdown', 'write_claims', 'readme_block', 'main']

HOLDS = 'holds'
IN_PART = 'holds in part'
FAILS = 'does not hold'
NOT_RUN = 'not run'
NOT_JUDGED = 'not judged'

#: "shows the same performance": the larger error within this factor of the smaller
SAME_FACTOR = 1.25
#: "significantly degraded": at least this factor
DEGRADED_FACTOR = 3.0

NOMINAL = 'paper_sim_nominal'
LITERAL = 'paper_sim'
ADAPTIVE = 'paper_sim_adaptive'
CIRCLE = 'paper_circle'
ROTATION = 'paper_rot'
GUO = 'guo_rot'

RunKey = tuple[str, str]
Runs = Mapping[RunKey, Mapping[str, Any]]

_AXES = ('x_m', 'y_m', 'z_m', 'roll_deg', 'pitch_deg', 'yaw_deg')
_POSITION = _AXES[:3]
_NAMES = {'x_m': 'x', 'y_m': 'y', 'z_m': 'z', 'roll_deg': 'psi_x', 'pitch_deg': 'psi_y',
          'yaw_deg': 'psi_z'}


@dataclasses.dataclass(frozen=True)
class Check:
    """One comparison of a rule: ``passed`` (None: the runs do not reach what it needs),
    a short ``label`` (``'x after'``) and the numbers behind it (``detail``)."""

    label: str
    passed: bool | None
    detail: str = ''


@dataclasses.dataclass(frozen=True)
class PaperFigure:
    """One of our figures in a paper figure's layout.

    ``id`` is the PNG's stem, ``paper`` the paper's figure numbers, ``runs`` the
    ``(scenario, controller)`` pairs overlaid (those present are drawn), ``quantities``
    keys of :data:`hexapod_tools.figures.PAPER_QUANTITIES`; it is drawn when one of its
    runs is present, or, when ``needs`` is given, one of those.
    """

    id: str
    paper: tuple[int, ...]
    title: str
    runs: tuple[RunKey, ...]
    quantities: tuple[str, ...]
    needs: tuple[RunKey, ...] = ()


@dataclasses.dataclass(frozen=True)
class Claim:
    """A claim of the paper and the rule that checks it.

    ``rule(runs)`` gives ``(checks, ours)``: the :class:`Check` s and our numbers in one
    line.  ``why`` is the one-line reason shown when it does not hold (or is not judged).
    """

    id: str
    section: str
    paper: str
    figures: tuple[int, ...]
    runs: tuple[RunKey, ...]
    our_figures: tuple[str, ...]
    rule: Callable[[Runs], tuple[list[Check], str]]
    why: str
    judged: bool = True


@dataclasses.dataclass(frozen=True)
class Row:
    """A claim's line of the table: verdict, our numbers, why (empty when it holds)."""

    claim: Claim
    verdict: str
    ours: str
    why: str
    missing: tuple[RunKey, ...] = ()

    def to_json(self) -> dict[str, Any]:
        c = self.claim
        return {'id': c.id, 'section': c.section, 'paper': c.paper, 'figures': list(c.figures),
                'runs': [list(k) for k in c.runs], 'verdict': self.verdict, 'ours': self.ours,
                'why': self.why, 'missing': [list(k) for k in self.missing],
                'our_figures': list(c.our_figures)}


# --------------------------------------------------------------------------- metrics
def _err(m: Mapping[str, Any], key: str, side: str | None = None) -> float | None:
    """Max |error| of a run on an axis (mm or deg), over the run or one side of the onset;
    None when that side is empty."""
    e = m['pose_error'][key]
    if side is not None:
        e = e[side]
        if e is None:
            return None
    return float(e['max_abs']) * (1e3 if key.endswith('_m') else 1.0)


def _unit(key: str) -> str:
    return 'mm' if key.endswith('_m') else 'deg'


def _g(v: float) -> str:
    return f'{v:.4g}'


def _label(controller: str) -> str:
    return controller.upper()


def _ranked(runs: Runs, scenario: str, who: str, others: Sequence[str], key: str, side: str | None,
            smallest: bool) -> Check:
    """Is ``who``'s max error on ``key`` the smallest (or the largest) of the controllers?"""
    label = f'{_NAMES[key]} {side}' if side else _NAMES[key]
    mine = _err(runs[(scenario, who)], key, side)
    theirs = {o: _err(runs[(scenario, o)], key, side) for o in others}
    if mine is None or any(v is None for v in theirs.values()):
        return Check(label, None, f'no data {side} the onset')
    beaten = {o: v for o, v in theirs.items() if (v <= mine if smallest else v >= mine)}
    if not beaten:
        return Check(label, True)
    o, v = min(beaten.items(), key=lambda kv: kv[1]) if smallest else max(beaten.items(), key=lambda kv: kv[1])
    rel = '<' if smallest else '>'
    return Check(label, False, f'{_label(o)} {_g(v)} {rel} {_label(who)} {_g(mine)} {_unit(key)}')


def _count(checks: Sequence[Check]) -> str:
    return f'{sum(bool(c.passed) for c in checks)} of {len(checks)}'


def _failed(checks: Sequence[Check]) -> str:
    bad = [c for c in checks if c.passed is False]
    return '; '.join(f'{c.label}: {c.detail}' for c in bad)


def _ratio_checks(runs: Runs, a: RunKey, b: RunKey, keys: Sequence[str], side: str | None,
                  test: Callable[[float], bool]) -> tuple[list[Check], list[float]]:
    """``test(err_a / err_b)`` on each axis; the ratios found."""
    checks, ratios = [], []
    for key in keys:
        label = f'{_NAMES[key]} {side}' if side else _NAMES[key]
        ea, eb = _err(runs[a], key, side), _err(runs[b], key, side)
        if ea is None or eb is None:
            checks.append(Check(label, None, f'no data {side} the onset'))
            continue
        r = ea / eb if eb > 0.0 else float('inf')
        ratios.append(r)
        checks.append(Check(label, test(r), f'{_g(ea)} / {_g(eb)} {_unit(key)} = {r:.3g}x'))
    return checks, ratios


def _span(ratios: Sequence[float]) -> str:
    if not ratios:
        return '-'
    lo, hi = min(ratios), max(ratios)
    return f'{lo:.3g}x' if f'{lo:.3g}' == f'{hi:.3g}' else f'{lo:.3g}-{hi:.3g}x'


def _same(r: float) -> bool:
    return max(r, 1.0 / r) <= SAME_FACTOR if r > 0.0 else False


def _max_over(m: Mapping[str, Any], keys: Sequence[str]) -> tuple[float, str]:
    """The largest max |error| over ``keys`` (one unit) and the axis it is on."""
    key = max(keys, key=lambda k: _err(m, k))
    return _err(m, key), _NAMES[key]


# --------------------------------------------------------------------------- rules
def _ncfs_smallest(runs: Runs) -> tuple[list[Check], str]:
    checks = [_ranked(runs, NOMINAL, 'ncfs', ('ncfo', 'pid'), k, side, True)
              for side in ('before', 'after') for k in _AXES]
    return checks, f'NCFS smallest max error on {_count(checks)} (axis, side of the onset)'


def _ncfs_under_load(runs: Runs) -> tuple[list[Check], str]:
    checks = [_ranked(runs, NOMINAL, 'ncfs', ('ncfo', 'pid'), k, 'after', True) for k in _AXES]
    x = _err(runs[(NOMINAL, 'ncfs')], 'x_m', 'after')
    tail = f'; x after: NCFS {_g(x)} mm' if x is not None else ''
    return checks, f'NCFS smallest after the onset on {_count(checks)} axes{tail}'


def _ncfo_close_then_worse(runs: Runs) -> tuple[list[Check], str]:
    a, b = (NOMINAL, 'ncfo'), (NOMINAL, 'ncfs')
    before, rb = _ratio_checks(runs, a, b, _AXES, 'before', _same)
    after, ra = _ratio_checks(runs, a, b, _AXES, 'after', lambda r: r >= DEGRADED_FACTOR)
    return before + after, (f'NCFO / NCFS max error: before the onset {_span(rb)} (same within '
                            f'{SAME_FACTOR:g}x on {_count(before)}), after {_span(ra)} '
                            f'(>= {DEGRADED_FACTOR:g}x on {_count(after)})')


def _pid_worst(runs: Runs) -> tuple[list[Check], str]:
    checks = [_ranked(runs, NOMINAL, 'pid', ('ncfs', 'ncfo'), k, side, False)
              for side in ('before', 'after') for k in _AXES]
    return checks, f'PID largest max error on {_count(checks)} (axis, side of the onset)'


def _tracks_as_nominal(scenario: str) -> Callable[[Runs], tuple[list[Check], str]]:
    """NCFS on ``scenario`` against NCFS with nominal theta, after the load onset (where
    the adaptation of the paper's run and the load act together)."""
    def rule(runs: Runs) -> tuple[list[Check], str]:
        checks, ratios = _ratio_checks(runs, (scenario, 'ncfs'), (NOMINAL, 'ncfs'), _AXES, 'after',
                                       lambda r: r <= SAME_FACTOR)
        if not ratios:
            return checks, '-'
        e = {k: _err(runs[(scenario, 'ncfs')], k, 'after') for k in _POSITION}
        e0 = {k: _err(runs[(NOMINAL, 'ncfs')], k, 'after') for k in _POSITION}
        if any(v is None for v in (*e.values(), *e0.values())):
            return checks, '-'
        key = max(e, key=e.get)
        return checks, (f'NCFS max position error after the onset {_g(e[key])} mm ({_NAMES[key]}) with '
                        f'the adaptation, {_g(max(e0.values()))} mm without: {_span(ratios)} over the '
                        f'six axes (within {SAME_FACTOR:g}x on {_count(checks)})')
    return rule


def _at_bounds(scenario: str) -> Callable[[Runs], tuple[list[Check], str]]:
    """theta_hat1 and theta_hat4 of NCFS on a bound during part of a run that reaches the
    load onset (the paper's run: adaptation from 40 s, load from 60 s)."""
    def rule(runs: Runs) -> tuple[list[Check], str]:
        m = runs[(scenario, 'ncfs')]
        if m['pose_error']['x_m']['after'] is None:
            return [Check('the run', None, 'no data after the onset')], '-'
        frac = m['theta_fraction_on_bound']    # [leg][j]
        checks, parts = [], []
        for j in (0, 3):
            f = [float(leg[j]) for leg in frac]
            some = any(0.0 < v < 1.0 for v in f)
            lo, hi = f'{100 * min(f):.3g}', f'{100 * max(f):.3g}'
            parts.append(f'theta_hat{j + 1} on a bound {lo if lo == hi else lo + "-" + hi} % of the run '
                         '(over the legs)')
            checks.append(Check(f'theta_hat{j + 1}', some,
                                'never on a bound' if max(f) == 0.0 else 'on a bound throughout'))
        return checks, 'NCFS: ' + ', '.join(parts)
    return rule


def _rig_similar(runs: Runs) -> tuple[list[Check], str]:
    checks, ratios = _ratio_checks(runs, (CIRCLE, 'ncfo'), (CIRCLE, 'ncfs'), _POSITION, None, _same)
    return checks, (f'circle, NCFO / NCFS max error {_span(ratios)} on x, y, z '
                    f'(same within {SAME_FACTOR:g}x on {_count(checks)})')


def _beats(runs: Runs, scenario: str, keys: Sequence[str]) -> tuple[Check, float, float, str]:
    """NCFS's largest max error over ``keys`` below the PID's on ``scenario``."""
    e_ncfs, axis = _max_over(runs[(scenario, 'ncfs')], keys)
    e_pid, axis_pid = _max_over(runs[(scenario, 'pid')], keys)
    unit = _unit(keys[0])
    ok = e_ncfs < e_pid
    detail = '' if ok else f'PID {_g(e_pid)} {unit} ({axis_pid}) <= NCFS {_g(e_ncfs)} {unit} ({axis})'
    return Check(f'{scenario}: NCFS < PID', ok, detail), e_ncfs, e_pid, unit


def _rig_circle(runs: Runs) -> tuple[list[Check], str]:
    beats, e_ncfs, e_pid, _ = _beats(runs, CIRCLE, _POSITION)
    bound = Check('NCFS <= 1.4 mm', e_ncfs <= 1.4, f'NCFS {_g(e_ncfs)} mm')
    return [bound, beats], f'max position error NCFS {_g(e_ncfs)} mm, PID {_g(e_pid)} mm (paper: 1.4, 5)'


def _rig_rotation(runs: Runs) -> tuple[list[Check], str]:
    beats, e_ncfs, e_pid, _ = _beats(runs, ROTATION, ('roll_deg',))
    return [beats], f'max psi_x error NCFS {_g(e_ncfs)} deg, PID {_g(e_pid)} deg (of 2 deg)'


def _guo(runs: Runs) -> tuple[list[Check], str]:
    e = _err(runs[(GUO, 'ncfs')], 'roll_deg')
    return [], f'max psi_x error NCFS {_g(e)} deg ({100 * e / 0.5:.3g} % of the 0.5 deg amplitude)'


def _conclusion(runs: Runs) -> tuple[list[Check], str]:
    load, _ = _ncfs_under_load(runs)
    known = all(c.passed is not None for c in load)
    sim = Check('simulation, under the load: NCFS smallest', all(c.passed for c in load) if known else None,
                _failed(load) if known else 'no data after the onset')
    circle, ec, pc, _ = _beats(runs, CIRCLE, _POSITION)
    rot, er, pr, _ = _beats(runs, ROTATION, ('roll_deg',))
    checks = [sim, circle, rot]
    return checks, (f'{_count(checks)}: NCFS smallest after the onset on '
                    f'{sum(bool(c.passed) for c in load)} of 6 axes; rig: circle NCFS {_g(ec)} vs '
                    f'PID {_g(pc)} mm, rotation {_g(er)} vs {_g(pr)} deg')


_THREE = tuple((NOMINAL, c) for c in ('ncfs', 'ncfo', 'pid'))

#: The paper's figures as we draw them (runs missing from a report are left out of a figure).
PAPER_FIGURES: tuple[PaperFigure, ...] = (
    PaperFigure('fig04-09_position', (4, 6, 8), 'Figs. 4, 6, 8: position tracking errors (paper_sim_nominal)',
                (('paper_sim_nominal', 'pid'), ('paper_sim_nominal', 'ncfo'), ('paper_sim_nominal', 'ncfs')),
                ('x', 'y', 'z')),
    PaperFigure('fig05-09_orientation', (5, 7, 9),
                'Figs. 5, 7, 9: orientation tracking errors (paper_sim_nominal)',
                (('paper_sim_nominal', 'pid'), ('paper_sim_nominal', 'ncfo'), ('paper_sim_nominal', 'ncfs')),
                ('psi_x', 'psi_y', 'psi_z')),
    PaperFigure('fig08_adaptation_literal', (8,),
                'Fig. 8 with the adaptation test from 40 s (paper_sim) beside nominal theta',
                ((NOMINAL, 'ncfs'), (LITERAL, 'ncfs'), (LITERAL, 'ncfo')), ('x', 'y', 'z'),
                ((LITERAL, 'ncfs'), (LITERAL, 'ncfo'))),
    PaperFigure('fig10-11_literal', (10, 11),
                'Figs. 10, 11: theta_hat_1, theta_hat_4, adaptation test from 40 s (paper_sim, NCFS)',
                ((LITERAL, 'ncfs'),), ('theta_1', 'theta_4')),
    PaperFigure('fig08_adaptation_adaptive', (8,),
                'Fig. 8 with the adaptive set-up (paper_sim_adaptive) beside nominal theta',
                ((NOMINAL, 'ncfs'), (ADAPTIVE, 'ncfs'), (ADAPTIVE, 'ncfo')), ('x', 'y', 'z'),
                ((ADAPTIVE, 'ncfs'), (ADAPTIVE, 'ncfo'))),
    PaperFigure('fig10-11_adaptive', (10, 11),
                'Figs. 10, 11: theta_hat_1, theta_hat_4 (paper_sim_adaptive, NCFS)',
                ((ADAPTIVE, 'ncfs'),), ('theta_1', 'theta_4')),
    PaperFigure('fig13-14_circle', (13, 14), 'Figs. 13, 14: position tracking errors, rig circle (paper_circle)',
                ((CIRCLE, 'pid'), (CIRCLE, 'ncfo'), (CIRCLE, 'ncfs')), ('x', 'y', 'z')),
    PaperFigure('fig15-16_rotation', (15, 16),
                'Figs. 15, 16: orientation tracking errors, psi_x = 2 sin(pi t/8) deg (paper_rot)',
                ((ROTATION, 'pid'), (ROTATION, 'ncfs')), ('psi_x', 'psi_y', 'psi_z')),
    PaperFigure('fig18_guo', (18,), 'Fig. 18: psi_x tracking error, psi_x = 0.5 sin(2 pi t) deg (guo_rot)',
                ((GUO, 'ncfs'), (GUO, 'pid')), ('psi_x',)),
)

CLAIMS: tuple[Claim, ...] = (
    Claim('ncfs_smallest', '4', 'NCFS yields the smallest tracking errors in all situations', (4, 5, 6, 7, 8, 9),
          _THREE, ('fig04-09_position', 'fig05-09_orientation'), _ncfs_smallest,
          'undisturbed, the tuned PID (scripts/tune_pid.py) is slightly more accurate than NCFS, '
          'whose k/phi is lowered for margin against the load-cell loop (docs/FINDINGS.md, 2)'),
    Claim('ncfs_under_load', '4', 'NCFS responds well especially when the external disturbance is introduced',
          (4, 5, 6, 7, 8, 9), _THREE, ('fig04-09_position', 'fig05-09_orientation'), _ncfs_under_load,
          'another controller is closer after the onset'),
    Claim('ncfo_close_then_worse', '4',
          'NCFO performs as NCFS while the load is bounded, and is significantly degraded under the '
          'unknown load', (6, 7, 8, 9), _THREE, ('fig04-09_position', 'fig05-09_orientation'),
          _ncfo_close_then_worse, 'the ratio misses the tolerance on the axes named'),
    Claim('pid_worst', '4', 'The well-tuned PID shows the worst performance of the three', (4, 5),
          _THREE, ('fig04-09_position', 'fig05-09_orientation'), _pid_worst,
          'our PID is tuned on the loop (Nelder-Mead, scripts/tune_pid.py): best before the onset, '
          'and NCFO, missing part of the load, is the worst after it'),
    Claim('adaptation_literal_tracking', '4',
          'With the adaptation (34)-(38) on from 40 s (theta_hat0 = [3e7, 0, 0.05, 3], the paper\'s '
          'rates and bounds) NCFS tracks as in Figs. 8-9 (the literal test)', (8, 9, 10, 11),
          ((LITERAL, 'ncfs'), (NOMINAL, 'ncfs')), ('fig08_adaptation_literal',),
          _tracks_as_nominal(LITERAL),
          'read as Gamma^-1 the paper\'s rates make theta_hat chatter between its bounds and the '
          'sliding regime is lost (docs/FINDINGS.md, 4)'),
    Claim('adaptation_literal_bounds', '4', 'theta_hat1 and theta_hat4 reach their bounds during some periods '
          '(the literal test)', (10, 11), ((LITERAL, 'ncfs'),), ('fig10-11_literal',), _at_bounds(LITERAL),
          'the estimate stays off its bounds, or on them throughout'),
    Claim('adaptation_tracking', '4', 'With the adaptation working (paper_sim_adaptive) NCFS tracks as in '
          'Figs. 8-9', (8, 9, 10, 11), ((ADAPTIVE, 'ncfs'), (NOMINAL, 'ncfs')),
          ('fig08_adaptation_adaptive',), _tracks_as_nominal(ADAPTIVE),
          'the adaptive run\'s error exceeds the nominal one on the axes named'),
    Claim('adaptation_bounds', '4', 'theta_hat1 and theta_hat4 reach their bounds during some periods '
          '(paper_sim_adaptive)', (10, 11), ((ADAPTIVE, 'ncfs'),), ('fig10-11_adaptive',),
          _at_bounds(ADAPTIVE), 'the estimate stays off its bounds, or on them throughout'),
    Claim('rig_ncfs_ncfo_similar', '5', 'On the rig NCFS and NCFO perform similarly, the load being small '
          '(no figure)', (), ((CIRCLE, 'ncfs'), (CIRCLE, 'ncfo')), ('fig13-14_circle',), _rig_similar,
          'without a load the two still differ beyond the tolerance on the axes named (not studied)'),
    Claim('rig_circle', '5', 'Rig circle x = 0.1 cos(pi t/8), y = 0.1 sin(pi t/8) m: max error PID 5 mm, '
          'NCFS 1.4 mm', (13, 14), ((CIRCLE, 'pid'), (CIRCLE, 'ncfs')), ('fig13-14_circle',), _rig_circle,
          'the PID tuned here (scripts/tune_pid.py, the same in every scenario) tracks the simulated rig '
          'better than NCFS (docs/FINDINGS.md); the paper does not give its PID'),
    Claim('rig_rotation', '5', 'Rig rotation psi_x = 2 sin(pi t/8) deg: similar results, NCFS ahead of the PID',
          (15, 16), ((ROTATION, 'pid'), (ROTATION, 'ncfs')), ('fig15-16_rotation',), _rig_rotation,
          'the PID tuned here (scripts/tune_pid.py, the same in every scenario) tracks the simulated rig '
          'better than NCFS (docs/FINDINGS.md); the paper does not give its PID'),
    Claim('guo', '5', 'psi_x = 0.5 sin(2 pi t) deg: tracking similar to Guo et al. (2008)', (18,),
          ((GUO, 'ncfs'),), ('fig18_guo',), _guo,
          'the paper gives no number for Fig. 18 or for Guo et al.', judged=False),
    Claim('conclusion', '6', 'NCFS gives the better performance under uncertain load disturbances, in '
          'simulation and experiment', (4, 5, 6, 7, 8, 9, 13, 14, 15, 16),
          _THREE + ((CIRCLE, 'ncfs'), (CIRCLE, 'pid'), (ROTATION, 'ncfs'), (ROTATION, 'pid')),
          ('fig04-09_position', 'fig13-14_circle', 'fig15-16_rotation'), _conclusion,
          'on the simulated rig the tuned PID is ahead of NCFS'),
)


# --------------------------------------------------------------------------- table
def runs_by_key(metrics_list: Sequence[Mapping[str, Any]]) -> tuple[dict[RunKey, Mapping[str, Any]], list[str]]:
    """``(scenario, controller) -> metrics``; a repeated pair keeps the first (noted)."""
    runs: dict[RunKey, Mapping[str, Any]] = {}
    notes = []
    for m in metrics_list:
        key = (str(m['scenario']), str(m['controller']))
        if key in runs:
            notes.append(f'{key[0]}/{key[1]}: more than one run; the first is used')
            continue
        runs[key] = m
    return runs, notes


def evaluate(metrics_list: Sequence[Mapping[str, Any]],
             claims: Sequence[Claim] = CLAIMS) -> list[Row]:
    """The claims table of these runs (``compute_metrics`` dicts), one :class:`Row` per claim."""
    runs, _ = runs_by_key(metrics_list)
    rows = []
    for c in claims:
        missing = tuple(k for k in c.runs if k not in runs)
        if missing:
            rows.append(Row(c, NOT_RUN, '-', 'no run of ' + ', '.join(f'{s}/{k}' for s, k in missing),
                            missing))
            continue
        checks, ours = c.rule(runs)
        if not c.judged:
            rows.append(Row(c, NOT_JUDGED, ours, c.why))
            continue
        if any(ch.passed is None for ch in checks):
            unknown = [ch for ch in checks if ch.passed is None]
            rows.append(Row(c, NOT_RUN, '-', f'{unknown[0].label}: {unknown[0].detail}'))
            continue
        n = sum(bool(ch.passed) for ch in checks)
        verdict = HOLDS if n == len(checks) else IN_PART if n else FAILS
        why = '' if verdict == HOLDS else f'{c.why} ({_failed(checks)})'
        rows.append(Row(c, verdict, ours, why))
    return rows


def _figs(numbers: Sequence[int]) -> str:
    return 'Figs. ' + ', '.join(map(str, numbers)) if len(numbers) > 1 else (
        f'Fig. {numbers[0]}' if numbers else 'text')


def _cell(text: str) -> str:
    return text.replace('|', '\\|').replace('\n', ' ')


def render_markdown(rows: Sequence[Row], figure_links: Mapping[str, str]) -> str:
    """The claims table (Markdown) and the figures it refers to.

    ``figure_links``: figure id -> link (relative to the file written) of those drawn; a
    row's figure that was not drawn shows as not run.
    """
    lines = ['# The paper\'s claims, checked against these runs', '',
             'Pi & Wang (2011), Sections 4-6: each claim, the paper\'s figures, our number from the runs '
             'given to the report, and the verdict (`hexapod_tools.claims`: "the same" is within '
             f'{SAME_FACTOR:g}x, "significantly degraded" at least {DEGRADED_FACTOR:g}x; a claim without '
             'its runs is "not run").', '',
             '| # | sec. | the paper says | paper figs. | ours | verdict | why (when not) | our figure |',
             '|---|---|---|---|---|---|---|---|']
    for i, r in enumerate(rows, 1):
        c = r.claim
        figs = ', '.join(f'[{f}]({figure_links[f]})' if f in figure_links else f'{f} (not run)'
                         for f in c.our_figures)
        lines.append(f'| {i} | {c.section} | {_cell(c.paper)} | {_figs(c.figures)} | {_cell(r.ours)} | '
                     f'**{r.verdict}** | {_cell(r.why)} | {figs} |')
    lines.append('')
    drawn = [f for f in PAPER_FIGURES if f.id in figure_links]
    if drawn:
        lines += ['## Figures in the paper\'s layout', '']
        for f in drawn:
            lines += [f'### {f.title}', '', f'![{f.id}]({figure_links[f.id]})', '']
    return '\n'.join(lines)


def write_claims(metrics_list: Sequence[Mapping[str, Any]], record_paths: Mapping[RunKey, str | os.PathLike],
                 out_dir: str | os.PathLike, figures_subdir: str = 'figures') -> tuple[pathlib.Path, str]:
    """Write ``claims.md``, ``claims.json`` and the paper-layout figures into ``out_dir``.

    ``record_paths``: ``(scenario, controller)`` -> the run's ``record.npz``; a figure is
    drawn when at least one of its runs is there.  Returns ``(claims.md path, its text)``.
    """
    from .figures import write_paper_figure
    from .results import load_npz

    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    links: dict[str, str] = {}
    for f in PAPER_FIGURES:
        have = [k for k in f.runs if k in record_paths]
        if not any(k in record_paths for k in (f.needs or f.runs)):
            continue
        records = [load_npz(record_paths[k]) for k in have]
        scenarios = {k[0] for k in have}
        labels = [k[1] if len(scenarios) == 1 else f'{k[1]} ({k[0]})' for k in have]
        path = write_paper_figure(records, f.quantities, f.title, out / figures_subdir / f'{f.id}.png', labels)
        links[f.id] = path.relative_to(out).as_posix()
    rows = evaluate(metrics_list)
    text = render_markdown(rows, links)
    md = out / 'claims.md'
    md.write_text(text)
    (out / 'claims.json').write_text(json.dumps([r.to_json() for r in rows], indent=2) + '\n')
    return md, text


# --------------------------------------------------------------------------- README
README_BEGIN = ('<!-- claims: generated by `python -m hexapod_tools.claims readme` from '
                'docs/claims/runs.json; do not edit by hand -->')
README_END = '<!-- claims: end -->'


def readme_block(doc: Mapping[str, Any]) -> str:
    """The README's summary of the claims table of a committed runs file (``save``)."""
    rows = evaluate(doc['runs'])
    lines = [README_BEGIN, '',
             f'From {doc["produced_by"]} (`docs/claims/runs.json`); with the reasons and the figures: '
             '`claims.md` beside a report (`results/demo/claims.md`).', '',
             '| the paper says | figs. | ours | verdict |', '|---|---|---|---|']
    for r in rows:
        lines.append(f'| {_cell(r.claim.paper)} | {_figs(r.claim.figures)} | {_cell(r.ours)} | {r.verdict} |')
    lines += ['', README_END]
    return '\n'.join(lines)


def replace_block(text: str, block: str) -> str:
    """``text`` with its claims block replaced; ValueError without both markers."""
    try:
        i = text.index(README_BEGIN)
        j = text.index(README_END, i) + len(README_END)
    except ValueError:
        raise ValueError('no claims block (its begin and end markers) in the README') from None
    return text[:i] + block + text[j:]


_KEEP = ('scenario', 'controller', 'duration_s', 'control_period_s', 'pose_error', 'leg_error_max_m',
         'theta_fraction_on_bound')


def save_runs(dirs: Sequence[str | os.PathLike], produced_by: str) -> dict[str, Any]:
    """The runs file: every ``metrics.json`` under ``dirs`` (what the claims read of it),
    sorted by scenario and controller."""
    runs = []
    for d in dirs:
        for p in sorted(pathlib.Path(d).rglob('metrics.json')):
            m = json.loads(p.read_text())
            runs.append({k: m[k] for k in _KEEP})
    runs.sort(key=lambda m: (m['scenario'], m['controller']))
    return {'produced_by': produced_by, 'runs': runs}


def _default_root() -> pathlib.Path:
    root = os.environ.get('HEXAPOD_ROOT')
    return pathlib.Path(root) if root else pathlib.Path.cwd()


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog='python -m hexapod_tools.claims', description=__doc__.split('\n\n')[0])
    sub = p.add_subparsers(dest='cmd', required=True)
    s = sub.add_parser('save', help='collect the metrics.json under DIRs into a runs file')
    s.add_argument('dirs', nargs='+', type=pathlib.Path, metavar='DIR')
    s.add_argument('--out', required=True, type=pathlib.Path)
    s.add_argument('--produced-by', default='the runs under the DIRs',
                   help='how the runs were made (one phrase, shown in the README)')
    r = sub.add_parser('readme', help="rewrite (or --check) the README's claims block")
    r.add_argument('--runs', type=pathlib.Path, default=None,
                   help='default docs/claims/runs.json of the repository ($HEXAPOD_ROOT, else the working directory)')
    r.add_argument('--readme', type=pathlib.Path, default=None, help='default its README.md')
    r.add_argument('--check', action='store_true', help='exit 1 when the block differs')
    args = p.parse_args(argv)
    if args.cmd == 'save':
        doc = save_runs(args.dirs, args.produced_by)
        if not doc['runs']:
            print(f'claims: no metrics.json under {", ".join(map(str, args.dirs))}', file=sys.stderr)
            return 1
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(doc, indent=1) + '\n')
        print(f'claims: {len(doc["runs"])} runs -> {args.out}')
        return 0
    root = _default_root()
    runs = args.runs or root / 'docs' / 'claims' / 'runs.json'
    readme = args.readme or root / 'README.md'
    text = readme.read_text()
    new = replace_block(text, readme_block(json.loads(runs.read_text())))
    if args.check:
        if new != text:
            print(f'claims: the claims block of {readme} is not what {runs} gives; run '
                  '`python -m hexapod_tools.claims readme`', file=sys.stderr)
            return 1
        return 0
    readme.write_text(new)
    print(f'claims: wrote the claims block of {readme}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
