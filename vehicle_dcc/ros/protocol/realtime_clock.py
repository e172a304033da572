"""The real-time clock: step k >= 1 is due by ``start + (k + 1) * period`` of wall time, and waits for nothing.

:class:`RealtimeClock` is the real-time side of the plant's one step routine (nodes.plant_sim). Step 0 is
the start handshake (re-sent until every corner answered, as in lockstep) and no deadline of its own; the
clock starts (``started``) when step 1 begins. Then for each step, with the wall time passed in:

- ``begin(k, now)``: a step that begins after its deadline (the plant was held up) is *late*; it is not
  sent but skipped (the truck moves on through it with the currents it has), so the run is back on its
  clock at the first period not yet over;
- ``poll(now)`` / ``spin_s(now)``: the answers are gathered until no corner is pending or the deadline;
- ``end(k, unanswered)``: a step without every expected answer by its deadline is a *missed-answer* step;
  a late or missed-answer step is a *deadline miss*, and its step is kept in ``missed_steps``.

A corner is lost after ``lost_after_steps`` sent steps without an answer (:func:`lost_after_steps`,
:meth:`.answers.AnswerTable.lose_silent`).
"""
from __future__ import annotations

import math

import numpy as np

from .timing import OVER, SendTimes

PERCENTILES = (50, 90, 99, 100)


def lost_after_steps(step_timeout_s: float, period_ns: int) -> int:
    """Sent steps a real-time corner may leave unanswered before it is lost: step_timeout_s as simulated
    time, since the clock cannot wait for it (at least one)."""
    return max(1, math.ceil(round(step_timeout_s * 1e9 / period_ns, 6)))


class RealtimeClock(SendTimes):
    """States: handshake (step 0, no deadline), running (step k's deadline set by begin), per step late or
    not, missed or not. The counters are the summary's ``realtime`` section."""

    realtime = True
    defers_record = False  # each step's record is written at its end

    def __init__(self, period_s: float, table) -> None:
        super().__init__(table.corners)
        self.period_s = period_s
        self.table = table  # the answers.AnswerTable whose pending corners a step's wait is for
        self.intruders = None  # real time has no intruder guard
        self.newly_lost: list[int] = []  # the corners commands() found silent for lost_after_steps sent steps
        self._unanswered = False
        self.start = math.nan          # step k >= 1 begins at start + k * period
        self.clock_start_s = math.nan  # the wall time at which step 1 began (after the handshake)
        self.deadline = math.inf
        self.started_late = False
        self.deadline_misses = 0       # steps that missed their deadline, late or missed-answer
        self.late_steps = 0            # steps the plant itself began after their deadline
        self.missed_answer_steps = 0   # steps without every corner's answer by the deadline
        self.missed_steps: list[int] = []
        self.skipped_at: list[int] = []  # the steps not sent (their period was over before they began)
        self.latencies_s: list[float] = []      # answers from when the step's samples were all out
        self.own_latencies_s: list[float] = []  # the same from when the answering corner's own went out

    def begin(self, step: int, now: float) -> bool:
        """Step ``step`` begins at ``now``: whether its samples go out."""
        if step == 0:
            self.deadline, self.started_late = math.inf, False
            return True
        self.deadline = self.start + (step + 1) * self.period_s
        late = self.started_late = now > self.deadline
        self.late_steps += late
        if late:
            self.skipped_at.append(step)
        return not late

    def start_wait(self, now: float) -> None:
        pass

    def poll(self, now: float) -> int:
        table = self.table
        if None not in table.answers or not table.pending() or self.deadline - now <= 0.0:
            return OVER
        return 0

    def spin_s(self, now: float) -> float:
        return self.deadline - now

    def end_wait(self, now: float) -> None:
        pass

    def answered(self, index: int, now: float) -> None:
        """Corner ``index``'s answer to the step in progress (k >= 1) came at ``now``."""
        self.latencies_s.append(now - self.published_at)
        self.own_latencies_s.append(now - self.sample_sent[index])

    def commands(self, step: int, sent: bool) -> tuple[list, np.ndarray]:
        """At the end of ``step`` (``sent``: its samples went out): lose the corners silent for too long
        (``newly_lost``), then the commands recorded and the currents applied (AnswerTable.realtime_commands)."""
        table = self.table
        self.newly_lost = table.lose_silent() if sent else []
        self._unanswered = bool(table.pending())  # a lost corner is not waited for, and no deadline miss
        currents, commands = table.realtime_commands(step)
        return commands, currents

    def end(self, step: int) -> bool:
        """Step ``step`` is over (its answers gathered, its commands taken): whether it missed its deadline."""
        missed, self._unanswered = self._unanswered and step > 0, False
        self.missed_answer_steps += missed
        late = self.started_late or missed
        self.deadline_misses += late
        if late:
            self.missed_steps.append(step)
        return late

    def started(self, now: float) -> None:
        """Step 1 begins at ``now``: the clock starts."""
        self.start = now - self.period_s
        self.clock_start_s = self.start + self.period_s

    def summary(self, *, steps: int, period_ns: int, lost_after: int, late_answers: int) -> dict:
        """The run summary's ``realtime`` section, for a record of ``steps`` steps."""
        lat = np.array(self.latencies_s) if self.latencies_s else np.array([math.nan])
        own = np.array(self.own_latencies_s) if self.own_latencies_s else np.array([math.nan])
        return {
            "deadline_misses": self.deadline_misses,
            "late_steps": self.late_steps,
            "missed_answer_steps": self.missed_answer_steps,
            "late_answers": late_answers,
            "clock_start_monotonic_s": self.clock_start_s,
            "skipped_steps": len(self.skipped_at),
            "skipped_at_steps": self.skipped_at,
            "missed_steps": self.missed_steps,
            "lost_after_steps": lost_after,
            # misses per second of simulated time (250 steps): where in the run they fell
            "misses_per_second": np.bincount(
                np.array(self.missed_steps, dtype=np.int64) // max(1, round(1e9 / period_ns)),
                minlength=math.ceil(steps * period_ns / 1e9)).tolist(),
            "latency_s": {f"p{q}": float(np.nanpercentile(lat, q)) for q in PERCENTILES},
            # The same answers timed from when their own corner's samples went out, not from when the last
            # corner's had: with the plant above the corners (rt_sched) it sends every sample first and the
            # corners compute after, which latency_s counts from the end of the sending; with the corners
            # above it they computed while it sent, which latency_s did not count. Both are reported.
            "latency_from_own_sample_s": {f"p{q}": float(np.nanpercentile(own, q)) for q in PERCENTILES},
        }
