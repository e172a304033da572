"""Pacing the plant to the logger: lockstep holds the next step until the logger has written enough.

The logger (imu_logger) reports, per step topic, the newest step it wrote. Before step k the plant
waits until every topic is written up to step ``k - 1 - window`` (at the end of the run: every step
it carried); a corner's telemetry goes just after the valve answer the plant saw, so it is asked one
step less. :class:`LoggerPacing` keeps the reports and says what is lagging; the wait is a schedule
in wall time passed in (``start_wait`` / ``poll``):

- *in flow* (the plant waits for it) from the start when a logger is attached;
- *out of flow* once it left the graph (checked once, ``graph_check_after_s`` into a wait) or showed
  no progress for ``timeout_s`` (progress, not mere reports: a restarted logger reports, but never gets
  what was sent before it came);
- back *in flow* (lockstep only) at its next report, waiting only for the steps from then on (the
  *floor*).
"""
from __future__ import annotations

import math

from .lockstep import GRAPH_CHECK_AFTER_S, KEEPALIVE_S
from .timing import CHECK_GRAPH, OVER, RESEND, TIMED_OUT

# The plant publishes step k only once the logger has written every step topic up to step
# k - 1 - LOGGER_WINDOW_STEPS (or all that topic carried). Far below the writers' depth of 200.
LOGGER_WINDOW_STEPS = 8


class LoggerPacing:
    """``topics``: the step topics in the logger's report order; ``logs``: per topic, an object whose
    ``newest`` is the newest step the plant knows was published on it (recording.completeness.StepLog)."""

    def __init__(self, topics, logs, *, attached: bool, lockstep: bool, timeout_s: float,
                 window: int = LOGGER_WINDOW_STEPS, graph_check_after_s: float = GRAPH_CHECK_AFTER_S,
                 keepalive_s: float = KEEPALIVE_S) -> None:
        self.topics = list(topics)
        self._logs = list(logs)
        self._telemetry = [t.endswith("/telemetry") for t in self.topics]
        self.attached = attached
        self.lockstep = lockstep
        self.timeout_s = timeout_s
        self.window = window
        self.graph_check_after_s = graph_check_after_s
        self.keepalive_s = keepalive_s
        self.newest = [-1] * len(self.topics)
        self.in_flow = attached
        self.floor = 0
        self.heard = 0.0  # the time of the last report that showed progress
        self.longest_wait_s = 0.0
        self._started = math.nan
        self._deadline = math.nan
        self._next_keepalive = math.nan
        self._graph_checked = False
        self._first = False
        self._step, self._final = 0, False
        self.lagging_now: list[str] = []

    def report(self, newest: list[int], now: float, step: int) -> bool | None:
        """The logger's report at ``now`` while step ``step`` is in progress. None: refused (not one step
        per topic); True: it is back in the flow control from ``step`` on; False: taken."""
        if len(newest) != len(self.topics):
            return None
        if newest != self.newest:
            self.heard = now  # it made progress
        self.newest = newest
        if not self.in_flow and self.lockstep and self.attached:
            # A restarted logger cannot have what was sent before it came: wait only for steps from here on.
            self.in_flow = True
            self.floor = step
            return True
        return False

    def lagging(self, step: int, *, final: bool) -> list[str]:
        """Step topics not written far enough before step ``step`` (``final``: at the end of the run)."""
        horizon = step - 1 - self.window
        floor = self.floor
        lagging = []
        for topic, log, telemetry, written in zip(self.topics, self._logs, self._telemetry, self.newest):
            newest = log.newest
            if telemetry and not final:
                newest -= 1  # a corner sends its telemetry just after the valve answer the plant has seen
            need = newest if final else min(newest, horizon)
            if need >= floor and written < need:
                lagging.append(topic)
        return lagging

    def must_wait(self, step: int, *, final: bool) -> bool:
        """Whether the plant waits before step ``step`` (``final``: at the end); if so, the wait is for that."""
        self._step, self._final = step, final
        return self.in_flow and bool(self.lagging(step, final=final))

    def start_wait(self, now: float) -> None:
        self._started = now
        self._deadline = now + self.timeout_s
        self._next_keepalive = now + self.keepalive_s
        self._graph_checked = False
        self._first = True

    def poll(self, now: float) -> int:
        """What is due at ``now``: nothing at the first pass (lagging was just seen: the node spins first);
        then OVER when nothing lags (the wait is done), else CHECK_GRAPH (once, after graph_check_after_s),
        TIMED_OUT | OVER (no progress for timeout_s: give it up; ``lagging_now`` says what lagged), or RESEND
        every keepalive_s (not at the end: nothing is in flight then)."""
        if self._first:
            self._first = False
            return 0
        lagging = self.lagging_now = self.lagging(self._step, final=self._final)
        if not lagging:
            self.longest_wait_s = max(self.longest_wait_s, now - self._started)
            return OVER
        due = 0
        if not self._graph_checked and now - self._started > self.graph_check_after_s:
            self._graph_checked = True
            due = CHECK_GRAPH
        if self.timed_out(now):
            return due | TIMED_OUT | OVER
        if now >= self._next_keepalive and not self._final:
            self._next_keepalive = now + self.keepalive_s
            due |= RESEND
        return due

    def spin_s(self, now: float) -> float:
        return 0.01

    def end_wait(self, now: float) -> None:
        pass

    def timed_out(self, now: float) -> bool:
        """No progress for timeout_s, in this wait or since the last report that showed some."""
        return now >= max(self._deadline, self.heard + self.timeout_s)

    def give_up(self) -> None:
        """The logger is lost (left the graph, or timed out): the run goes on without waiting for it."""
        self.in_flow = False
