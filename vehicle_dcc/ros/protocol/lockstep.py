"""The lockstep's timing, and the start handshake both timing modes begin with.

:class:`LockstepTiming` is the lockstep's side of the plant's one step routine (nodes.plant_sim): every
step is sent (``begin``), its record waits until the next step's samples are out (``defers_record``),
and the wait for its answers (:mod:`.timing`) runs in the wall time the node passes in:

- over as soon as no corner is pending (every one answered, or is lost);
- every ``keepalive_s`` the step's samples go again (a corner that missed one answers the copy from its
  cache, and a corner's sensor watchdog sees a live plant);
- once, ``graph_check_after_s`` into the wait, the graph is asked whether a pending corner's controller
  left (graph queries cost more than a step, so only once an answer is overdue);
- at ``step_timeout_s`` every corner still pending is lost (LOSE): its valve held at null, not waited for.

It keeps the longest wait and its step (the summary's ``longest_answer_wait_s``).

:class:`Handshake`: step 0 is published at once and again every ``resend_s`` until every corner answered
it (a matched count on the plant's side does not prove the corners' writers matched its readers, so early
answers may be lost), for at most ``timeout_s``.
"""
from __future__ import annotations

import math

import numpy as np

from .timing import CHECK_GRAPH, LOSE, OVER, PUBLISH, RESEND, TIMED_OUT, SendTimes

STARTUP_RESEND_S = 0.1    # step 0 (the start handshake) is re-sent this often until every corner answered
GRAPH_CHECK_AFTER_S = 0.05
# A waiting plant re-sends the current sensor samples this often: a corner's sensor watchdog (0.5 s) then
# sees a live plant, and a sample a corner missed arrives again. Repeats are answered from cache.
KEEPALIVE_S = 0.2
SPIN_S = 0.05             # the longest spin of one pass of the wait


class LockstepTiming(SendTimes):
    """States of one step's wait: waiting, graph checked, over (answered, or timed out). ``table``: the
    :class:`.answers.AnswerTable` whose pending corners are waited for; ``intruders``: the
    :class:`.intruders.IntruderGuard` that decides which answers are applied."""

    realtime = False
    defers_record = True  # step k's record is written once step k + 1's samples are out

    def __init__(self, step_timeout_s: float, table, intruders=None, *, keepalive_s: float = KEEPALIVE_S,
                 graph_check_after_s: float = GRAPH_CHECK_AFTER_S) -> None:
        super().__init__(table.corners)
        self.step_timeout_s = step_timeout_s
        self.table = table
        self.intruders = intruders
        self.newly_lost = ()  # the lockstep loses corners in the wait (LOSE), not when it applies the answers
        self.keepalive_s = keepalive_s
        self.graph_check_after_s = graph_check_after_s
        self.step = -1
        self.wait_started = math.nan
        self.deadline = math.nan
        self.next_keepalive = math.nan
        self.graph_check_at = math.nan
        self.graph_checked = False
        self.longest_wait_s = 0.0
        self.longest_wait_step: int | None = None

    def begin(self, step: int, now: float) -> bool:
        """Step ``step`` begins at ``now``: whether its samples go out (in lockstep, always)."""
        self.step = step
        return True

    def commands(self, step: int, sent: bool) -> tuple[list, np.ndarray]:
        """The commands recorded and the currents applied at the end of ``step``: each corner's answer, null
        for a corner without one, null (FAULT_FOREIGN_PUBLISHER) while its topic has an intruder."""
        commands = self.intruders.commands(step, self.table.answers)
        return commands, np.array([c.current_a for c in commands])

    def end(self, step: int) -> bool:
        """Step ``step`` is over: no deadline to miss in lockstep."""
        return False

    def started(self, now: float) -> None:
        """Step 1 begins at ``now`` (the start handshake is over): nothing to start in lockstep."""

    def start_wait(self, now: float) -> None:
        self.wait_started = now
        self.deadline = now + self.step_timeout_s
        self.next_keepalive = now + self.keepalive_s
        self.graph_check_at = now + self.graph_check_after_s
        self.graph_checked = False

    def poll(self, now: float) -> int:
        table = self.table
        # no list of the pending corners while every corner is still in the loop: this runs once per answer
        if None not in table.answers or not table.pending():
            return OVER
        due = 0
        if now >= self.next_keepalive:
            due = RESEND
            self.next_keepalive = now + self.keepalive_s
        if not self.graph_checked and now > self.graph_check_at:
            self.graph_checked = True
            due |= CHECK_GRAPH
        if self.deadline - now <= 0.0:
            due |= OVER | LOSE
        return due

    def spin_s(self, now: float) -> float:
        return min(self.deadline - now, SPIN_S)

    def end_wait(self, now: float) -> None:
        """The wait is over at ``now``: keep it if it is the longest yet."""
        waited_s = now - self.wait_started
        if waited_s > self.longest_wait_s:
            self.longest_wait_s, self.longest_wait_step = waited_s, self.step


class Handshake:
    """Step 0's wait: PUBLISH at once and every ``resend_s``; OVER once no corner of ``table`` is pending;
    TIMED_OUT | OVER after ``timeout_s`` (an error: a controller never came)."""

    def __init__(self, table, *, timeout_s: float, resend_s: float = STARTUP_RESEND_S) -> None:
        self.table = table
        self.timeout_s = timeout_s
        self.resend_s = resend_s
        self.deadline = math.nan
        self.next_send = 0.0

    def start_wait(self, now: float) -> None:
        self.deadline = now + self.timeout_s
        self.next_send = 0.0

    def poll(self, now: float) -> int:
        if not self.table.pending():
            return OVER
        due = 0
        if now >= self.next_send:
            due = PUBLISH
            self.next_send = now + self.resend_s
        if now > self.deadline:
            due |= TIMED_OUT | OVER
        return due

    def spin_s(self, now: float) -> float:
        return 0.01

    def end_wait(self, now: float) -> None:
        pass
