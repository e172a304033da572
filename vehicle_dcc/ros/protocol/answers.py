"""The corners' answers to the step in progress, and which corners the plant no longer waits for.

Both timing modes keep one :class:`AnswerTable`. An answer is anything with the fields of
``vehicle_dcc_msgs/ValveCommand`` the plant applies (``step current saturated fallback faults``,
nodes.wire.ValveAnswer). A corner is *pending* while its answer to the step in progress has not come
and it is not *lost*; a lost corner's valve is held at null until it answers a step in progress again.
"""
from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import fields, replace

import numpy as np

from ...signals import CornerCommand
from .timing import OVER, RESEND, TIMED_OUT

_NAN = math.nan

# What accept() made of an answer.
IGNORED = 0    # not for the step in progress (a repeat, a late one in lockstep), nothing to do
LATE = 1       # real time: an answer to an earlier step (counted in late_answers)
REJOINED = 2   # a restarted corner answered the samples re-sent in a hold (see begin_rejoin)
ACCEPTED = 3   # the answer to the step in progress
RECOVERED = 4  # the same, from a lost corner: it is back


def command_from_valve(msg) -> CornerCommand:
    """What the plant learns from a valve message; controller-internal telemetry is not on this link."""
    nan = math.nan
    return CornerCommand(step=int(msg.step), current_a=msg.current, saturated=msg.saturated, fallback=msg.fallback,
                         mode=-1, actuator_force_n=nan, force_error_n=nan, stroke_reference_m=nan,
                         stroke_reference_rate_m_s=nan, sliding_variable=nan, disturbance_estimate=nan,
                         faults=int(msg.faults))


# What the lockstep records of an applied answer: CornerCommand's fields (the recorder and plant_state.pack
# read them by name), as a tuple. Building the frozen dataclass cost about 2.5 us a corner every step.
AppliedCommand = namedtuple("AppliedCommand", [f.name for f in fields(CornerCommand)])


def applied_command(answer) -> AppliedCommand:
    """:func:`command_from_valve`'s values, for the lockstep's per-step path."""
    return AppliedCommand(answer.step, answer.current, answer.saturated, answer.fallback, -1, _NAN, _NAN, _NAN,
                          _NAN, _NAN, _NAN, answer.faults)


def null_command(step: int) -> CornerCommand:
    """The plant's fallback for a corner that did not answer: valve at null."""
    nan = math.nan
    return CornerCommand(step=step, current_a=0.0, saturated=False, fallback=True, mode=-1, actuator_force_n=nan,
                         force_error_n=nan, stroke_reference_m=nan, stroke_reference_rate_m_s=nan,
                         sliding_variable=nan, disturbance_estimate=nan, faults=0)


class AnswerTable:
    """Per corner: the answer to the step in progress, lost or not, and (real time) the newest current
    and the sent steps left unanswered since the newest answer.

    ``realtime``: answers to earlier steps count as late, every answer keeps the corner alive and its
    finite current is the one applied while no newer answer has come; ``lost_after_steps``: the sent
    steps a real-time corner may leave unanswered before it is lost."""

    def __init__(self, corners: int, *, realtime: bool, lost_after_steps: int) -> None:
        self.corners = corners
        self.realtime = realtime
        self.lost_after_steps = lost_after_steps
        self.answers: list = [None] * corners
        self.lost = [False] * corners
        self.silent_steps = [0] * corners
        self.latest_current = np.zeros(corners)
        self.late_answers = 0
        self.rejoining: set[int] = set()  # in a hold: the restarted corners, and those heard answering
        self.rejoined: set[int] = set()

    def accept(self, index: int, answer, in_progress: int) -> int:
        """Take corner ``index``'s answer while step ``in_progress`` is open; what it was (IGNORED ...)."""
        step = answer.step
        outcome = IGNORED
        if step == in_progress and self.answers[index] is None:
            self.answers[index] = answer
            outcome = ACCEPTED
            if self.lost[index]:
                self.lost[index] = False
                outcome = RECOVERED
        elif self.rejoining and index in self.rejoining and step == in_progress - 1:
            self.rejoined.add(index)
            outcome = REJOINED
        elif 0 < step < in_progress and self.realtime:
            self.late_answers += 1
            outcome = LATE
        if self.realtime:
            self.silent_steps[index] = 0  # alive, even if late
            if math.isfinite(answer.current):
                self.latest_current[index] = answer.current
        return outcome

    def pending(self) -> list[int]:
        """The corners still to answer the step in progress (lost ones are not waited for)."""
        lost = self.lost
        return [i for i, a in enumerate(self.answers) if a is None and not lost[i]]

    def lose(self, index: int) -> bool:
        """Hold corner ``index`` at null from now on; True if it was not lost already."""
        if self.lost[index]:
            return False
        self.lost[index] = True
        return True

    def lose_silent(self) -> list[int]:
        """Real time, after a step whose samples went out: the corners lost now, having answered none of the
        last lost_after_steps such steps (late answers count as answers)."""
        newly = []
        for i, answer in enumerate(self.answers):
            if answer is not None or self.lost[i]:
                continue
            self.silent_steps[i] += 1
            if self.silent_steps[i] >= self.lost_after_steps:
                self.lost[i] = True
                newly.append(i)
        return newly

    def realtime_commands(self, step: int) -> tuple[np.ndarray, list[CornerCommand]]:
        """Real time, at the end of ``step``: the currents to apply and the commands to record. An answered
        corner's own answer; a lost one's null; any other the newest current it sent, without fallback."""
        currents = np.where(self.lost, 0.0, self.latest_current)
        commands = [command_from_valve(a) if a is not None else
                    null_command(step) if self.lost[i] else
                    replace(null_command(step), current_a=float(currents[i]), fallback=False)
                    for i, a in enumerate(self.answers)]
        return currents, commands

    def next_step(self) -> None:
        """The step is over: no answers yet to the next one."""
        self.answers = [None] * self.corners

    # -- restarts, in a lockstep hold ----------------------------------------------------------
    def begin_rejoin(self, corners) -> None:
        """Listen for the restarted ``corners`` answering the re-sent samples of the step before the hold."""
        self.rejoining, self.rejoined = set(corners), set()

    def rejoin_pending(self, foreign) -> list[int]:
        """The restarted corners not heard yet, or whose writer ``foreign(i)`` says is not named yet."""
        return sorted(i for i in self.rejoining if i not in self.rejoined or foreign(i))

    def end_rejoin(self) -> list[int]:
        """The hold is over: the lost corners heard in it are taken back (returned, in corner order)."""
        back = [i for i in sorted(self.rejoined) if self.lost[i]]
        for i in back:
            self.lost[i] = False
        self.rejoining, self.rejoined = set(), set()
        return back


class Rejoin:
    """A lockstep hold's wait for the corners restarted there (:mod:`.timing`): over once this plant has heard
    each of them answer the samples re-sent in the hold (``table.accept`` says REJOINED) and ``foreign(i)``
    no longer holds its writer for foreign (a new writer is nameless for a moment); RESEND at once and every
    ``keepalive_s``; TIMED_OUT | OVER after ``timeout_s`` (``table.rejoin_pending`` then names the missing)."""

    def __init__(self, table: AnswerTable, corners, foreign, *, timeout_s: float, keepalive_s: float) -> None:
        self.table, self.corners, self.foreign = table, tuple(corners), foreign
        self.timeout_s, self.keepalive_s = timeout_s, keepalive_s
        self.started = self.next_keepalive = math.nan

    def start_wait(self, now: float) -> None:
        self.table.begin_rejoin(self.corners)
        self.started = self.next_keepalive = now

    def pending(self) -> list[int]:
        return self.table.rejoin_pending(self.foreign)

    def poll(self, now: float) -> int:
        if not self.pending():
            return OVER
        if now - self.started > self.timeout_s:
            return TIMED_OUT | OVER
        if now >= self.next_keepalive:
            self.next_keepalive = now + self.keepalive_s
            return RESEND
        return 0

    def spin_s(self, now: float) -> float:
        return 0.05

    def end_wait(self, now: float) -> None:
        pass
