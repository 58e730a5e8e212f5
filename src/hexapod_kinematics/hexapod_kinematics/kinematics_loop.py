"""The kinematics node's logic, without ROS: which setpoint is answered with which leg
reference, the pose estimate of a leg state, and the ``/diagnostics`` counts.

:meth:`KinematicsLoop.on_setpoint` drops a setpoint from another writer than the bound
source (counted and not answered: its sequence is another writer's), turns an accepted
one into its leg reference (:class:`~.reference.LegReferenceGenerator`) and answers a
refused one with the held reference only where :class:`~.reference.RefusedAnswer` says
so, counting each refusal by kind. :meth:`KinematicsLoop.on_leg_state` runs the forward
kinematics (:class:`~.reference.PoseEstimator`). Times are arguments (s, any monotonic
clock); the node converts, publishes and logs the notes.
"""
from __future__ import annotations

from typing import NamedTuple

from hexapod_ros.counts import SequenceGaps
from hexapod_ros.log import Note, Throttle
from hexapod_ros.writers import accepts

from .kinematics import FKResult
from .reference import LegReferenceGenerator, LegReferenceResult, PoseEstimator, RefusedAnswer, refusal_kind

COUNTERS = ('setpoints', 'setpoints_refused', 'refused_nonfinite', 'refused_unreachable', 'refused_too_fast',
            'refused_writer', 'setpoint_sequence_gaps', 'fk_solves', 'fk_failures', 'undecodable')
THROTTLE_S = 1.0       # at most one note per this many seconds of each problem kind


class Answer(NamedTuple):
    """What the node does after a call: publish ``result`` (a leg reference, or a pose
    estimate; None: nothing) and log ``notes`` (every one a problem's: /diagnostics WARN)."""

    result: LegReferenceResult | FKResult | None = None
    notes: tuple[Note, ...] = ()


class KinematicsLoop:
    """Setpoints to leg references and leg states to poses, with the node's counts.

    Parameters
    ----------
    refgen : LegReferenceGenerator
        The setpoint checks and the leg references.
    fk : PoseEstimator
        The forward kinematics of the measured strokes.
    setpoint_writer : str
        The bound setpoint source (fully qualified node name; '' accepts any).
    lockstep : bool
        Lockstep answers every setpoint (the controller waits for each sequence);
        realtime answers a refused one only once valid ones stopped coming.
    """

    def __init__(self, refgen: LegReferenceGenerator, fk: PoseEstimator, setpoint_writer: str,
                 lockstep: bool) -> None:
        self.refgen, self.fk, self.setpoint_writer = refgen, fk, setpoint_writer
        self.refused_answer = RefusedAnswer(lockstep)
        self.counts = dict.fromkeys(COUNTERS, 0)
        self._gaps, self._throttle = SequenceGaps(), Throttle()

    def _count(self, key: str) -> int:
        n = self.counts[key] = self.counts[key] + 1
        return n

    def _problem(self, kind: str, message: str, now_s: float) -> tuple[Note, ...]:
        return (Note(kind, message, 'error'),) if self._throttle.due(kind, now_s, THROTTLE_S) else ()

    def on_undecodable(self, topic: str, reason: str, now_s: float) -> Answer:
        """Bytes on input ``topic`` that are not its message (``reason``): dropped, counted."""
        n = self._count('undecodable')
        return Answer(notes=self._problem('undecodable', f'undecodable message on {topic} dropped '
                                                         f'({n} so far): {reason}', now_s))

    def on_setpoint(self, writer: str, sequence: int, pose, velocity, acceleration, jerk,
                    now_s: float) -> Answer:
        """A CartesianSetpoint (pose and its three derivatives, each (6,): m, rad and their
        rates) from ``writer`` arrived at ``now_s``: the leg reference to publish, if any."""
        if not accepts(self.setpoint_writer, writer):
            n = self._count('refused_writer')
            return Answer(notes=self._problem('writer', f'setpoint {sequence} from {writer or "an unnamed writer"!r}, '
                                                        f'not {self.setpoint_writer!r}: dropped ({n} so far)', now_s))
        self._count('setpoints')
        self.counts['setpoint_sequence_gaps'] += self._gaps.add(sequence)
        res = self.refgen.update(pose, velocity, acceleration, jerk)
        if res.accepted:
            self.refused_answer.accepted(now_s)
            return Answer(res)
        n = self._count('setpoints_refused')
        self._count(f'refused_{refusal_kind(res.reason)}')
        answered = self.refused_answer.answer(now_s)
        notes = self._problem('refused', f'setpoint {sequence} refused ({n} so far), '
                                         + ('holding last valid reference' if answered else
                                            'not answered (valid setpoints keep coming)') + f': {res.reason}', now_s)
        return Answer(res if answered else None, notes)

    def on_leg_state(self, sequence: int, stroke_m, now_s: float) -> Answer:
        """A LegState's strokes (6,) m: the pose estimate to publish, or nothing (a failed
        solve is counted and noted, never published as a pose)."""
        self._count('fk_solves')
        res = self.fk.update(stroke_m)
        if res.success:
            return Answer(res)
        n = self._count('fk_failures')
        return Answer(notes=self._problem('fk', f'FK failed for leg state {sequence} ({n} so far): {res.message}',
                                          now_s))
