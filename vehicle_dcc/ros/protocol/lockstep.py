"""The lockstep's timing: a step advances only once every expected corner answered it, or timed out.

:class:`LockstepTiming` is the lockstep's side of the plant's one step routine (nodes.plant_sim):
every step is sent (``begin``), its record waits until the next step's samples are out
(``defers_record``), and the wait for its answers is a schedule in the wall time the caller passes
in (``start_wait`` / ``poll`` / ``spin_s`` / ``end_wait``):

- every ``keepalive_s`` the step's samples go again (a corner that missed one answers the copy from
  its cache, and a corner's sensor watchdog sees a live plant);
- once, ``graph_check_after_s`` into the wait, the graph is asked whether a pending corner's
  controller left (graph queries cost more than a step, so only once an answer is overdue);
- at ``step_timeout_s`` every corner still pending is lost: its valve held at null, not waited for.

It also keeps the longest wait and its step (the summary's ``longest_answer_wait_s``).
"""
from __future__ import annotations

import math

from .timing import CHECK_GRAPH, LOSE, OVER, RESEND

STARTUP_RESEND_S = 0.1    # step 0 (the start handshake) is re-sent this often until every corner answered
GRAPH_CHECK_AFTER_S = 0.05
# A waiting plant re-sends the current sensor samples this often: a corner's sensor watchdog (0.5 s) then
# sees a live plant, and a sample a corner missed arrives again. Repeats are answered from cache.
KEEPALIVE_S = 0.2
SPIN_S = 0.05             # the longest spin of one pass of the wait


class LockstepTiming:
    """States of one step's wait: waiting (before the graph check), graph checked, over (answered or timed
    out). ``poll(now)`` returns the flags of :mod:`.timing` due at ``now``."""

    realtime = False
    defers_record = True  # step k's record is written once step k + 1's samples are out

    def __init__(self, step_timeout_s: float, *, keepalive_s: float = KEEPALIVE_S,
                 graph_check_after_s: float = GRAPH_CHECK_AFTER_S) -> None:
        self.step_timeout_s = step_timeout_s
        self.keepalive_s = keepalive_s
        self.graph_check_after_s = graph_check_after_s
        self.wait_started = math.nan
        self.deadline = math.nan
        self.next_keepalive = math.nan
        self.graph_check_at = math.nan
        self.graph_checked = False
        self.longest_wait_s = 0.0
        self.longest_wait_step: int | None = None

    def begin(self, step: int, now: float) -> bool:
        """Step ``step`` begins at ``now``: whether its samples go out (in lockstep, always)."""
        return True

    def started(self, now: float) -> None:
        """Step 1 begins at ``now`` (the start handshake is over): nothing to start in lockstep."""

    def start_wait(self, now: float) -> None:
        self.wait_started = now
        self.deadline = now + self.step_timeout_s
        self.next_keepalive = now + self.keepalive_s
        self.graph_check_at = now + self.graph_check_after_s
        self.graph_checked = False

    def poll(self, now: float) -> int:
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

    def end_wait(self, now: float, step: int) -> None:
        """The wait of ``step`` is over at ``now``: keep it if it is the longest yet."""
        waited_s = now - self.wait_started
        if waited_s > self.longest_wait_s:
            self.longest_wait_s, self.longest_wait_step = waited_s, step
