"""report: turn bags of the hexapod graph into metrics.json, figures and a comparison report.

Usage::

    report BAG [BAG ...] --out DIR [--scenario NAME] [--controller NAME]
           [--control-period S] [--disturbance-onset S|none]
           [--theta-min A,B,C,D] [--theta-max A,B,C,D] [--wall-time S]
           [--join auto|sequence|stamp] [--quiet]

Each BAG (a rosbag2 directory: our recorder's MCAP bags or ``ros2 bag record`` bags,
MCAP or sqlite3) is read with ``rosbags.highlevel.AnyReader``; hexapod_msgs types are
registered from the .msg files when the bag carries no definitions for them.  The six
per-step topics (``STEP_TOPICS``) are joined (see below) into a
:class:`hexapod_tools.results.RunRecord`:

==========================  ===================  =====================================
RunRecord field             topic                field
==========================  ===================  =====================================
t_s                         (all)                sequence * control_period_s
pose_desired                /hexapod/setpoint    pose
stroke_desired_m            leg_reference        stroke_m
stroke_measured_m           leg_state            stroke_m
load_force_n                leg_state            load_force_n (load cells)
pose_true, stroke_true_m    plant/truth          pose, stroke_m
disturbance_n               plant/truth          disturbance_n
valve_input                 valve_command        input
sliding_variable            controller/status    sliding_variable
theta_hat                   controller/status    parameter_estimates (6 x 4 row-major)
==========================  ===================  =====================================

Two joins (``--join``; default ``auto``: ``stamp`` when run_info says
``"clock_mode": "realtime"``, else ``sequence``):

* ``sequence`` (lockstep): steps are taken over the range of sequences every topic
  covers (messages of a topic before the others start or after they stop are trimmed
  and counted); inside that range every topic must hold every sequence exactly once.
* ``stamp`` (realtime): in a realtime graph the reference's ``sequence`` counts the
  trajectory node's ticks, not the plant's steps, and the two clocks start at different
  instants, so a sequence join compares the reference and the plant at different
  instants (0.56 ms apart in a realtime bag here: a 3 s PID run's max leg error was
  0.035 mm by stamp, 0.097 mm by sequence; 0.080 and 0.320 mm in another). The plant side
  (leg_state, plant/truth, valve_command, controller/status, which all carry the plant's
  step k) is joined on ``sequence``; the reference (setpoint, leg_reference) is
  interpolated linearly to each LegState's ``header.stamp`` between the two reference
  samples around it (both wall-clock stamps of their instants).  Plant periods that are
  not in the bag (caught up after a late tick, unanswered by the controller, or lost)
  are left out and counted, and so are steps outside the reference's span or whose two
  reference samples are more than ``MAX_REFERENCE_GAP_PERIODS`` periods apart; more than
  ``MAX_MISSING_FRACTION`` of the plant's range left out fails the report.

The one repeat that is not an
error: a realtime controller's watchdog publishes its safe output (``ValveCommand``
from controller ``safe``, ``ControllerStatus`` with ``safe_state``) with the last
sequence it answered while no fresh sample arrives, e.g. after the plant has stopped;
such a repeat of a sequence already seen is skipped and counted, the first message of
each sequence (the answer to that sample) is kept.  A missing topic, a gap or a
duplicate is reported per topic with counts and the report fails (exit status 1)
instead of producing a record with holes.

Run metadata contract (``/hexapod/run_info``): ``std_msgs/String`` messages whose
``data`` is a JSON object, published by the controller and the plant nodes with
reliable, transient-local QoS (depth 1), so a recorder started later still receives
them; the report merges them, the first value of each key winning::

    {"scenario": str, "controller": str, "control_period_s": float,
     "disturbance_onset_s": float | null, "theta_min": [4 floats], "theta_max": [4 floats],
     "clock_mode": "realtime" | "lockstep"}

Completeness: each writer of per-step topics states at the end of its run what it
published, ``"published_by_<node>": {topic: count}`` (:mod:`hexapod_ros.run_end`); the
report compares their sums with the bag's message count per topic and prints
``complete``, or the missing count of each topic short of it, or that it cannot tell
(no such key: a bag of writers that did not state them, or whose last message the
recorder did not get).

Other keys are ignored.  Command-line flags override it; without either,
``control_period_s`` defaults to 0.002 s, ``controller`` to the ControllerStatus
``mode``, ``scenario`` to the bag's name, and ``disturbance_onset_s`` to the first step
whose true disturbance is non-zero (none if it stays zero).  ``theta_min``/``theta_max``
have no default.

``wall_time_s`` (for the real-time factor) is the bag-time span of the joined leg_state
messages plus one period: the recorder stamps receive time, so a real-time graph gives
a factor of ~1, and a graph under ``use_sim_time`` gives 1 by construction; pass
``--wall-time`` to override.

Outputs in DIR: ``metrics.json`` (``compute_metrics``, as the offline simulator writes),
``record.npz`` (``save_npz``), the figures of ``write_figures``, and ``report.md``
(``write_comparison_markdown``); with ``--animation`` also ``platform.gif`` and
``platform.png`` (:mod:`hexapod_tools.animation`).  With several bags each gets a subdirectory named after
the bag and ``report.md`` in DIR compares them.  In DIR also: ``claims.md`` and
``claims.json``, the paper's claims checked against these runs, and ``figures/``, the
paper-layout figures they refer to (:mod:`hexapod_tools.claims`); ``report.md`` opens with
the claims table.

Progress of the reading on stderr (:class:`hexapod_tools.progress.Progress`), over the
messages of all the bags (their counts from the bags' metadata) with the bag being read
in its label: a live bar on a terminal, one line per 10 % otherwise, none with
``--quiet``.
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from hexapod_ros.counts import published_counts
from hexapod_tools.results import RunRecord, compute_metrics, save_npz

__all__ = ['STEP_TOPICS', 'RUN_INFO_TOPIC', 'ReportError', 'read_bag', 'bag_message_count',
           'completeness', 'record_from_bag', 'main']

RUN_INFO_TOPIC = '/hexapod/run_info'
STEP_TOPICS: dict[str, str] = {
    '/hexapod/setpoint': 'hexapod_msgs/msg/CartesianSetpoint',
    '/hexapod/leg_reference': 'hexapod_msgs/msg/LegReference',
    '/hexapod/leg_state': 'hexapod_msgs/msg/LegState',
    '/hexapod/plant/truth': 'hexapod_msgs/msg/PlantTruth',
    '/hexapod/valve_command': 'hexapod_msgs/msg/ValveCommand',
    '/hexapod/controller/status': 'hexapod_msgs/msg/ControllerStatus',
}
# topic -> [(record field, message field, trailing shape)]
_FIELDS: dict[str, list[tuple[str, str, tuple[int, ...]]]] = {
    '/hexapod/setpoint': [('pose_desired', 'pose', (6,))],
    '/hexapod/leg_reference': [('stroke_desired_m', 'stroke_m', (6,))],
    '/hexapod/leg_state': [('stroke_measured_m', 'stroke_m', (6,)),
                           ('load_force_n', 'load_force_n', (6,))],
    '/hexapod/plant/truth': [('pose_true', 'pose', (6,)), ('stroke_true_m', 'stroke_m', (6,)),
                             ('disturbance_n', 'disturbance_n', (6,))],
    '/hexapod/valve_command': [('valve_input', 'input', (6,))],
    '/hexapod/controller/status': [('sliding_variable', 'sliding_variable', (6,)),
                                   ('theta_hat', 'parameter_estimates', (6, 4))],
}
DEFAULT_CONTROL_PERIOD_S = 0.002
PLANT_TOPICS = ('/hexapod/leg_state', '/hexapod/plant/truth', '/hexapod/valve_command',
                '/hexapod/controller/status')
REFERENCE_TOPICS = ('/hexapod/setpoint', '/hexapod/leg_reference')
JOINS = ('auto', 'sequence', 'stamp')
#: stamp join: a step whose two reference samples are further apart is left out
MAX_REFERENCE_GAP_PERIODS = 3.0
#: stamp join: more of the plant's sequence range left out than this fails the report
MAX_MISSING_FRACTION = 0.05


class ReportError(RuntimeError):
    """The bag cannot be turned into a RunRecord (missing topic, gaps, duplicates, ...)."""


class BagData:
    """What :func:`read_bag` extracts: per topic sequences, stamps, field arrays."""

    def __init__(self) -> None:
        self.seq: dict[str, np.ndarray] = {}
        self.stamp_ns: dict[str, np.ndarray] = {}     # bag (receive) time
        self.header_ns: dict[str, np.ndarray] = {}    # the messages' header.stamp
        self.fields: dict[str, np.ndarray] = {}  # record field -> (M, ...) in topic order
        self.run_info: dict[str, Any] | None = None
        self.modes: list[str] = []
        self.topics_present: dict[str, str] = {}
        self.message_counts: dict[str, int] = {}  # topic -> messages in the bag (all of them)
        self.safe_repeats: dict[str, int] = {}  # topic -> watchdog repeats skipped


#: A message of these topics that repeats an already seen sequence is the watchdog's
#: safe output when this says so (see the module docstring).
_SAFE_REPEAT = {'/hexapod/valve_command': lambda m: m.controller == 'safe',
                '/hexapod/controller/status': lambda m: bool(m.safe_state)}


def _open_reader(path: pathlib.Path):
    from rosbags.highlevel import AnyReader, AnyReaderError

    from hexapod_ros.typestore import hexapod_typestore

    store = hexapod_typestore()
    try:
        reader = AnyReader([path], default_typestore=store)
        reader.open()
    except (AnyReaderError, FileNotFoundError) as exc:
        raise ReportError(f'{path}: cannot open bag: {exc}') from None
    # A bag may embed definitions for some types and not for ours: add what is missing.
    missing = {k: v for k, v in store.fielddefs.items()
               if k.startswith('hexapod_msgs/') and k not in reader.typestore.fielddefs}
    if missing:
        reader.typestore.register(missing)
    return reader


def bag_message_count(path: str | pathlib.Path) -> int:
    """Messages of the topics :func:`read_bag` reads, from the bag's metadata; 0 when the
    bag cannot be opened (:func:`read_bag` then says why)."""
    try:
        reader = _open_reader(pathlib.Path(path))
    except ReportError:
        return 0
    try:
        return sum(int(c.msgcount) for c in reader.connections
                   if c.topic in STEP_TOPICS or c.topic == RUN_INFO_TOPIC)
    finally:
        reader.close()


def read_bag(path: str | pathlib.Path, progress: Callable[[int], None] | None = None) -> BagData:
    """Read the per-step topics and run_info of one bag (no joining yet).

    Parameters
    ----------
    path : str or pathlib.Path
        The rosbag2 directory.
    progress : callable, optional
        Called with the number of messages read so far, every 1 % of the bag's messages
        and once at the end.

    Returns
    -------
    BagData
    """
    path = pathlib.Path(path)
    if not path.exists():
        raise ReportError(f'{path}: no such bag')
    reader = _open_reader(path)
    data = BagData()
    try:
        data.topics_present = {c.topic: c.msgtype for c in reader.connections}
        for c in reader.connections:
            data.message_counts[c.topic] = data.message_counts.get(c.topic, 0) + int(c.msgcount)
        missing = [t for t in STEP_TOPICS if t not in data.topics_present]
        if missing:
            raise ReportError(
                f'{path}: topic(s) missing from the bag: {", ".join(missing)} '
                f'(bag has: {", ".join(sorted(data.topics_present)) or "nothing"})')
        for topic, msgtype in STEP_TOPICS.items():
            have = data.topics_present[topic]
            if have != msgtype:
                raise ReportError(f'{path}: topic {topic} has type {have}, expected {msgtype}')
        conns = [c for c in reader.connections if c.topic in STEP_TOPICS or c.topic == RUN_INFO_TOPIC]
        seqs: dict[str, list[int]] = {t: [] for t in STEP_TOPICS}
        stamps: dict[str, list[int]] = {t: [] for t in STEP_TOPICS}
        headers: dict[str, list[int]] = {t: [] for t in STEP_TOPICS}
        vals: dict[str, list[np.ndarray]] = {f: [] for fl in _FIELDS.values() for f, _, _ in fl}
        seen: dict[str, set[int]] = {t: set() for t in _SAFE_REPEAT}
        # progress every 1 % of the messages, not every message (the loop is the report's hot path)
        every = max(sum(int(c.msgcount) for c in conns) // 100, 1) if progress else 0
        n_read = 0
        for conn, t_ns, raw in reader.messages(connections=conns):
            if every:
                n_read += 1
                if n_read % every == 0:
                    progress(n_read)
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == RUN_INFO_TOPIC:
                try:
                    info = json.loads(msg.data)
                except json.JSONDecodeError as exc:
                    raise ReportError(f'{path}: {RUN_INFO_TOPIC} is not JSON: {exc}') from None
                if not isinstance(info, dict):
                    raise ReportError(f'{path}: {RUN_INFO_TOPIC} must be a JSON object')
                # Several writers (controller, plant) and repeats after a mode switch:
                # the first value of each key wins.
                data.run_info = {**info, **(data.run_info or {})}
                continue
            if conn.topic in _SAFE_REPEAT:
                if int(msg.sequence) in seen[conn.topic] and _SAFE_REPEAT[conn.topic](msg):
                    data.safe_repeats[conn.topic] = data.safe_repeats.get(conn.topic, 0) + 1
                    continue
                seen[conn.topic].add(int(msg.sequence))
            seqs[conn.topic].append(int(msg.sequence))
            stamps[conn.topic].append(int(t_ns))
            headers[conn.topic].append(int(msg.header.stamp.sec) * 1_000_000_000
                                       + int(msg.header.stamp.nanosec))
            for field, attr, shape in _FIELDS[conn.topic]:
                vals[field].append(np.asarray(getattr(msg, attr), dtype=float).reshape(shape))
            if conn.topic == '/hexapod/controller/status' and len(data.modes) < 1:
                data.modes.append(str(msg.mode))
        if every:
            progress(n_read)
    finally:
        reader.close()
    for topic in STEP_TOPICS:
        data.seq[topic] = np.array(seqs[topic], dtype=np.int64)
        data.stamp_ns[topic] = np.array(stamps[topic], dtype=np.int64)
        data.header_ns[topic] = np.array(headers[topic], dtype=np.int64)
        for field, _, shape in _FIELDS[topic]:
            data.fields[field] = (np.stack(vals[field]) if vals[field]
                                  else np.zeros((0, *shape)))
    return data


class _Take:
    """Rows of a topic's messages for each step: ``i0``, or ``i0 + w (i1 - i0)``."""

    def __init__(self, i0: np.ndarray, i1: np.ndarray | None = None, w: np.ndarray | None = None):
        self.i0, self.i1, self.w = i0, i1, w

    def __call__(self, values: np.ndarray) -> np.ndarray:
        a = values[self.i0]
        if self.w is None:
            return a
        w = self.w.reshape((-1,) + (1,) * (values.ndim - 1))
        return a + w * (values[self.i1] - a)


def _require_messages(path: pathlib.Path, data: BagData, topics: Sequence[str]) -> None:
    empty = [t for t in topics if data.seq[t].size == 0]
    if empty:
        raise ReportError(f'{path}: topic(s) without messages: {", ".join(empty)}')


def _join(path: pathlib.Path, data: BagData) -> tuple[np.ndarray, dict[str, _Take], list[str]]:
    """Common sequence range and each topic's message of each step in it; raises on holes."""
    topics = tuple(STEP_TOPICS)
    _require_messages(path, data, topics)
    lo = max(int(data.seq[t].min()) for t in topics)
    hi = min(int(data.seq[t].max()) for t in topics)
    if lo > hi:
        ranges = ', '.join(f'{t} [{data.seq[t].min()}, {data.seq[t].max()}]' for t in topics)
        raise ReportError(f'{path}: the topics share no sequence range: {ranges}')
    n = hi - lo + 1
    steps = np.arange(lo, hi + 1, dtype=np.int64)
    notes: list[str] = []
    problems: list[str] = []
    index: dict[str, _Take] = {}
    for topic in topics:
        s = data.seq[topic]
        inside = (s >= lo) & (s <= hi)
        trimmed = int((~inside).sum())
        if trimmed:
            notes.append(f'{topic}: {trimmed} message(s) outside the common sequence range '
                         f'[{lo}, {hi}] trimmed')
        si = s[inside]
        uniq, counts = np.unique(si, return_counts=True)
        dups = int((counts - 1).sum())
        gaps = n - uniq.size
        if dups or gaps:
            missing = np.setdiff1d(steps, uniq)
            dup_seq = uniq[counts > 1]
            detail = []
            if gaps:
                detail.append(f'{gaps} missing sequence(s), first {missing[:5].tolist()}')
            if dups:
                detail.append(f'{dups} duplicate(s), first at {dup_seq[:5].tolist()}')
            problems.append(f'  {topic}: ' + '; '.join(detail))
            continue
        pos = np.flatnonzero(inside)
        order = np.argsort(si, kind='stable')
        index[topic] = _Take(pos[order])  # message index of step lo + j
    if problems:
        raise ReportError(f'{path}: sequences in [{lo}, {hi}] ({n} steps) are not complete:\n'
                          + '\n'.join(problems))
    return steps, index, notes


def _unique_rows(path: pathlib.Path, data: BagData, topic: str) -> dict[int, int]:
    """sequence -> message row of a topic; raises on a duplicate sequence."""
    s = data.seq[topic]
    uniq, first, counts = np.unique(s, return_index=True, return_counts=True)
    if np.any(counts > 1):
        raise ReportError(f'{path}: {topic}: {int((counts - 1).sum())} duplicate sequence(s), '
                          f'first at {uniq[counts > 1][:5].tolist()}')
    return dict(zip(uniq.tolist(), first.tolist()))


def _join_by_stamp(path: pathlib.Path, data: BagData, dt: float,
                   max_missing_fraction: float = MAX_MISSING_FRACTION) -> tuple[np.ndarray, dict[str, _Take], list[str]]:
    """The realtime join (module docstring): plant topics on ``sequence``, the reference
    interpolated to each LegState's stamp."""
    _require_messages(path, data, STEP_TOPICS)
    rows = {t: _unique_rows(path, data, t) for t in PLANT_TOPICS}
    ls = data.seq['/hexapod/leg_state']
    lo, hi = int(ls.min()), int(ls.max())
    common = set(rows[PLANT_TOPICS[0]])
    for t in PLANT_TOPICS[1:]:
        common &= set(rows[t])
    steps = np.array(sorted(k for k in common if lo <= k <= hi), dtype=np.int64)
    notes: list[str] = []
    for t in PLANT_TOPICS:
        absent = (hi - lo + 1) - sum(1 for k in rows[t] if lo <= k <= hi)
        if absent:
            notes.append(f'{t}: {absent} of the plant\'s sequences [{lo}, {hi}] not in the bag')
    t_ns = data.header_ns['/hexapod/leg_state'][[rows['/hexapod/leg_state'][k] for k in steps]]
    keep = np.ones(steps.size, dtype=bool)
    brackets = {}
    for topic in REFERENCE_TOPICS:
        rt = data.header_ns[topic]
        order = np.argsort(rt, kind='stable')
        rs = rt[order]
        if np.any(np.diff(rs) <= 0):
            raise ReportError(f'{path}: {topic}: header stamps repeat ({int(np.sum(np.diff(rs) <= 0))} '
                              'times): cannot interpolate the reference')
        j = np.clip(np.searchsorted(rs, t_ns, side='right') - 1, 0, max(rs.size - 2, 0))
        inside = (t_ns >= rs[0]) & (t_ns <= rs[-1]) & (rs.size >= 2)
        span = (rs[np.minimum(j + 1, rs.size - 1)] - rs[j]).astype(float)
        gap = inside & (span > MAX_REFERENCE_GAP_PERIODS * dt * 1e9)
        if np.any(~inside):
            notes.append(f'{topic}: {int(np.sum(~inside))} step(s) outside the reference\'s '
                         'stamps left out')
        if np.any(gap):
            notes.append(f'{topic}: {int(np.sum(gap))} step(s) in a reference gap of more '
                         f'than {MAX_REFERENCE_GAP_PERIODS:g} periods left out')
        keep &= inside & ~gap
        brackets[topic] = (order, j, span)
    n_range = hi - lo + 1
    left_out = n_range - int(keep.sum())
    if left_out > max_missing_fraction * n_range:
        raise ReportError(f'{path}: stamp join: {left_out} of the plant\'s {n_range} steps '
                          f'[{lo}, {hi}] left out (more than {max_missing_fraction:.0%}):\n  '
                          + '\n  '.join(notes))
    index: dict[str, _Take] = {}
    for t in PLANT_TOPICS:
        index[t] = _Take(np.array([rows[t][k] for k in steps[keep]], dtype=np.int64))
    tk = t_ns[keep]
    for topic, (order, j, span) in brackets.items():
        j, span = j[keep], span[keep]
        i0 = order[j]
        i1 = order[np.minimum(j + 1, order.size - 1)]
        w = np.where(span > 0, (tk - data.header_ns[topic][i0]) / np.where(span > 0, span, 1.0), 0.0)
        index[topic] = _Take(i0, i1, w)
    notes.append(f'stamp join: {int(keep.sum())} steps, the reference interpolated to the '
                 'LegState stamps')
    return steps[keep], index, notes


def completeness(path: pathlib.Path, data: BagData) -> tuple[bool | None, str]:
    """Whether the bag holds every message its writers said they published:
    ``(True, 'complete ...')``, ``(False, 'incomplete: <topic>: <n> of <m> missing, ...')``
    or ``(None, ...)`` when no writer stated its counts in run_info."""
    try:
        published = published_counts(data.run_info or {})
    except ValueError as exc:
        raise ReportError(f'{path}: {RUN_INFO_TOPIC}: {exc}') from None
    if published is None:
        return None, ('completeness unknown: no published_by_* counts in '
                      f'{RUN_INFO_TOPIC} (writers that do not state them, or their last '
                      'message not recorded)')
    short = {t: (n - data.message_counts.get(t, 0), n) for t, n in sorted(published.items())
             if data.message_counts.get(t, 0) < n}
    if not short:
        return True, f'complete: every message published on {len(published)} topics is in the bag'
    return False, 'incomplete: ' + ', '.join(f'{t}: {miss} of {n} missing'
                                            for t, (miss, n) in short.items())


def _vec4(name: str, value: Any) -> np.ndarray:
    try:
        a = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ReportError(f'{name} must be 4 numbers, got {value!r}') from None
    if a.shape != (4,):
        raise ReportError(f'{name} must be 4 numbers, got {value!r}')
    return a


def record_from_bag(path: str | pathlib.Path, overrides: dict[str, Any] | None = None,
                    notes: list[str] | None = None,
                    max_missing_fraction: float = MAX_MISSING_FRACTION,
                    progress: Callable[[int], None] | None = None) -> tuple[RunRecord, float]:
    """Build the RunRecord of a bag; returns ``(record, wall_time_s)``.

    ``overrides`` (from the CLI) take precedence over ``/hexapod/run_info``; keys are
    those of the run_info contract plus ``wall_time_s`` and ``join`` (``JOINS``).
    ``notes`` collects remarks (trimmed messages, inferred metadata, the join).
    ``max_missing_fraction``: a stamp join leaving out more of the plant's steps fails.
    ``progress``: passed to :func:`read_bag` (messages read so far).
    """
    path = pathlib.Path(path)
    overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
    notes = notes if notes is not None else []
    join = overrides.pop('join', 'auto')
    if join not in JOINS:
        raise ReportError(f'join {join!r}: must be one of {", ".join(JOINS)}')
    data = read_bag(path, progress)
    notes.append(completeness(path, data)[1])
    info = dict(data.run_info or {})
    if data.run_info is None:
        notes.append(f'no {RUN_INFO_TOPIC} message in the bag; metadata from flags/defaults')
    info.update({k: v for k, v in overrides.items() if k != 'disturbance_onset_s'})
    try:
        dt = float(info.get('control_period_s', DEFAULT_CONTROL_PERIOD_S))
    except (TypeError, ValueError):
        dt = math.nan
    if not (math.isfinite(dt) and dt > 0.0):
        raise ReportError(f'{path}: control_period_s must be a positive number of seconds, '
                          f'got {info.get("control_period_s")!r}')
    if join == 'auto':
        join = 'stamp' if info.get('clock_mode') == 'realtime' else 'sequence'
    steps, index, join_notes = (_join_by_stamp(path, data, dt, max_missing_fraction) if join == 'stamp'
                                else _join(path, data))
    notes.extend(f'{topic}: {n} watchdog safe output(s) repeating an answered sequence skipped'
                 for topic, n in sorted(data.safe_repeats.items()))
    notes.extend(join_notes)

    arrays: dict[str, np.ndarray] = {'t_s': steps.astype(float) * dt}
    for topic, fields in _FIELDS.items():
        for field, _, _ in fields:
            arrays[field] = index[topic](data.fields[field])

    if 'disturbance_onset_s' in overrides:
        onset = overrides['disturbance_onset_s']
        onset = None if onset == 'none' else float(onset)
    elif 'disturbance_onset_s' in info:
        onset = info['disturbance_onset_s']
    else:
        nz = np.flatnonzero(np.any(arrays['disturbance_n'] != 0.0, axis=1))
        onset = float(arrays['t_s'][nz[0]]) if nz.size else None
        notes.append(f'disturbance onset inferred from plant/truth disturbance_n: {onset}')
    controller = info.get('controller') or (data.modes[0] if data.modes else '')
    scenario = info.get('scenario') or path.name
    if 'theta_min' not in info or 'theta_max' not in info:
        raise ReportError(f'{path}: parameter bounds unknown: no theta_min/theta_max in '
                          f'{RUN_INFO_TOPIC} and none given (--theta-min/--theta-max)')
    try:
        record = RunRecord(**arrays, scenario=str(scenario), controller=str(controller),
                           control_period_s=dt, disturbance_onset_s=onset,
                           theta_min=_vec4('theta_min', info['theta_min']),
                           theta_max=_vec4('theta_max', info['theta_max']))
    except ValueError as exc:
        raise ReportError(f'{path}: invalid run record: {exc}') from None

    if 'wall_time_s' in overrides:
        wall = float(overrides['wall_time_s'])
    else:
        st = data.stamp_ns['/hexapod/leg_state'][index['/hexapod/leg_state'].i0]
        wall = float(st.max() - st.min()) * 1e-9 + dt
    return record, wall


def _unique_names(paths: Sequence[pathlib.Path]) -> list[str]:
    """Output subdirectory names: the bags' names, or, when those are all the same
    (``results/demo/ncfs/bag``, ``results/demo/pid/bag``), their parents' names."""
    resolved = [p.resolve() for p in paths]
    use_parent = len(resolved) > 1 and len({p.name for p in resolved}) == 1
    names: list[str] = []
    for p in resolved:
        base = (p.parent.name if use_parent else p.name) or 'bag'
        name, i = base, 1
        while name in names:
            i += 1
            name = f'{base}_{i}'
        names.append(name)
    return names


def _floats4(text: str) -> list[float]:
    parts = [p for p in text.replace(' ', ',').split(',') if p]
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f'expected 4 comma-separated numbers, got {text!r}')
    try:
        return [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected 4 comma-separated numbers, got {text!r}') from None


def _onset(text: str) -> str | float:
    if text.lower() in ('none', 'null'):
        return 'none'
    v = float(text)
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f'onset must be finite or "none", got {text!r}')
    return v


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='report', description='Metrics, figures and a comparison report from hexapod bags.')
    p.add_argument('bags', nargs='+', type=pathlib.Path, metavar='BAG', help='rosbag2 directories')
    p.add_argument('--out', required=True, type=pathlib.Path, metavar='DIR', help='output directory')
    p.add_argument('--scenario', help='scenario name (overrides run_info)')
    p.add_argument('--controller', help='controller name (overrides run_info)')
    p.add_argument('--control-period', type=float, dest='control_period_s', metavar='S',
                   help=f'control period, s (default run_info or {DEFAULT_CONTROL_PERIOD_S})')
    p.add_argument('--disturbance-onset', type=_onset, dest='disturbance_onset_s', metavar='S|none',
                   help='disturbance onset time, s, or "none"')
    p.add_argument('--theta-min', type=_floats4, metavar='A,B,C,D', help='lower parameter bounds (write --theta-min=-1,... when the first is negative)')
    p.add_argument('--theta-max', type=_floats4, metavar='A,B,C,D', help='upper parameter bounds')
    p.add_argument('--wall-time', type=float, dest='wall_time_s', metavar='S',
                   help='wall time of the run for the real-time factor (default: bag time span)')
    p.add_argument('--join', choices=JOINS, default='auto',
                   help='join the topics on sequence (lockstep) or the reference on the '
                        'LegState stamps (realtime); auto: from run_info clock_mode')
    p.add_argument('--animation', action='store_true',
                   help='also the platform\'s motion: platform.gif (legs coloured by force, leg errors below) '
                        'and platform.png (the frame of the largest leg error), hexapod_tools.animation')
    p.add_argument('--quiet', action='store_true',
                   help='no progress (a bar on a terminal, else a line per 10 %% of the messages)')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if len(args.bags) > 1 and (args.scenario or args.controller):
        print('report: note: --scenario/--controller apply to every bag', file=sys.stderr)
    overrides = {k: getattr(args, k) for k in ('scenario', 'controller', 'control_period_s',
                                                'disturbance_onset_s', 'theta_min', 'theta_max',
                                                'wall_time_s', 'join')}
    from hexapod_tools.figures import write_comparison_markdown, write_figures
    from hexapod_tools.progress import Progress

    out: pathlib.Path = args.out
    names = _unique_names(args.bags)
    counts = [] if args.quiet else [bag_message_count(b) for b in args.bags]
    bar = Progress(sum(counts), 'report', quiet=args.quiet, unit='messages', decimals=0)
    metrics_list, figure_lists = [], []
    record_paths: dict[tuple[str, str], pathlib.Path] = {}
    failed = 0
    for i, (bag, name) in enumerate(zip(args.bags, names)):
        notes: list[str] = []
        before = sum(counts[:i])      # the earlier bags' messages, read or not
        bar.set_label(f'report bag {i + 1} of {len(args.bags)} ({name})' if len(args.bags) > 1
                      else f'report {name}')
        try:
            record, wall = record_from_bag(bag, overrides, notes,
                                           progress=None if args.quiet else (lambda n: bar.update(before + n)))
        except ReportError as exc:
            for n in notes:     # completeness among them: it explains most holes
                bar.write(f'report: {bag}: {n}', file=sys.stderr)
            bar.write(f'report: error: {exc}', file=sys.stderr)
            failed += 1
            continue
        for n in notes:
            bar.write(f'report: {bag}: {n}', file=sys.stderr)
        d = out if len(args.bags) == 1 else out / name
        d.mkdir(parents=True, exist_ok=True)
        metrics = compute_metrics(record, wall)
        (d / 'metrics.json').write_text(json.dumps(metrics, indent=2) + '\n')
        save_npz(record, d / 'record.npz')
        figs = write_figures(record, d)
        if args.animation:
            from hexapod_tools.animation import (ANIMATION_NAME, SUMMARY_NAME, write_animation,
                                                 write_summary_figure)
            write_animation(record, d / ANIMATION_NAME)
            figs.append(write_summary_figure(record, d / SUMMARY_NAME))
        metrics_list.append(metrics)
        figure_lists.append(figs)
        record_paths.setdefault((record.scenario, record.controller), d / 'record.npz')
        bar.write(f'report: {bag}: {record.n_steps} steps, {record.controller}/{record.scenario} '
                  f'-> {d / "metrics.json"}', file=sys.stdout)
    bar.close()
    if metrics_list:
        from hexapod_tools.claims import runs_by_key, write_claims
        for note in runs_by_key(metrics_list)[1]:
            print(f'report: claims: {note}', file=sys.stderr)
        claims_path, claims_text = write_claims(metrics_list, record_paths, out)
        path = write_comparison_markdown(metrics_list, figure_lists, out / 'report.md',
                                         preamble=claims_text)
        print(f'report: wrote {claims_path} and {path}')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
