"""The waits of a node protocol: one interface, and the flags its ``poll`` returns.

A wait object (the answer wait of each timing mode, the start handshake, the logger's pacing, a restart
hold) is driven by one loop in the node: ``start_wait(now)``, then each pass ``poll(now)`` with the wall
time the node read, the node doing what the flags say, and spinning its executor for at most
``spin_s(now)``, until a poll says OVER; then ``end_wait(now)``. The object decides; the node only reads
the clock, spins, publishes and asks the graph.
"""
from __future__ import annotations

RESEND = 1        # re-send the step's samples (the keep-alive of a waiting plant)
CHECK_GRAPH = 2   # ask the graph whether the peer waited for left (once, when an answer is overdue)
OVER = 4          # the wait is over
LOSE = 8          # ... by a timeout: every corner still pending is lost (its valve held at null)
TIMED_OUT = 16    # ... by a timeout of the peer as a whole (the logger, a start handshake, a restart hold)
PUBLISH = 32      # publish the step's samples anew (the start handshake)
DEPARTED = 64     # (the node's) the graph check found the peer gone, which ended the wait


class SendTimes:
    """When the step's samples went out, as the node read its clock: ``published_at`` (the last corner's)
    and ``sample_sent[i]`` (corner i's own), the starts of the real-time latencies."""

    def __init__(self, corners: int) -> None:
        self.published_at = 0.0
        self.sample_sent = [float("nan")] * corners
