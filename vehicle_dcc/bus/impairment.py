"""Shared-bus impairments: delay, jitter and loss of samples on one stream, in control cycles.

What it owns: the one model of an imperfect vehicle bus that a relay node or a receiving node
applies to a shared-bus stream (the centralized StrokeReference and IMU streams). A sample sent
in cycle k is lost with probability ``loss_prob``; otherwise it arrives in cycle
k + delay_cycles + J with J drawn uniformly from 0..jitter_cycles. Jitter can reorder samples:
the receiver sees them in arrival order and keeps the newest by send cycle (what a freshness
counter enforces), never an older one after a newer one.

Deterministic for a seed (numpy Generator), one generator per stream: ``for_stream(name)``
derives the stream's seed from the run seed and the stream's name, so adding a stream does not
change another stream's losses. Pure: no rclpy. Design of the wiring: docs/bus.md.
"""
from __future__ import annotations

import heapq
import math
import zlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ConfigError


def _whole(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ConfigError(f"bus impairment {name} = {value!r}: must be a whole number of cycles >= 0")
    return int(value)


@dataclass
class BusImpairment:
    """Delay, jitter and loss on one stream; ``send`` in the sender's cycle, ``receive`` in the receiver's."""

    delay_cycles: int = 0
    jitter_cycles: int = 0
    loss_prob: float = 0.0
    seed: int = 0
    _rng: np.random.Generator = field(init=False, repr=False)
    _queue: list = field(init=False, repr=False, default_factory=list)
    _newest_sent: int = field(init=False, repr=False, default=-1)
    sent: int = field(init=False, default=0)
    lost: int = field(init=False, default=0)
    delivered: int = field(init=False, default=0)
    superseded: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        self.delay_cycles = _whole("delay_cycles", self.delay_cycles)
        self.jitter_cycles = _whole("jitter_cycles", self.jitter_cycles)
        if isinstance(self.loss_prob, bool) or not (isinstance(self.loss_prob, (int, float))
                                                   and math.isfinite(self.loss_prob) and 0.0 <= self.loss_prob < 1.0):
            raise ConfigError(f"bus impairment loss_prob = {self.loss_prob!r}: must be in [0, 1)")
        self.seed = _whole("seed", self.seed)
        self._rng = np.random.default_rng(self.seed)

    @property
    def is_ideal(self) -> bool:
        return self.delay_cycles == 0 and self.jitter_cycles == 0 and self.loss_prob == 0.0

    def for_stream(self, stream: str) -> "BusImpairment":
        """A fresh impairment with the same settings and a seed of its own for ``stream``."""
        return BusImpairment(self.delay_cycles, self.jitter_cycles, self.loss_prob,
                             seed=(self.seed * 1_000_003 + zlib.crc32(stream.encode())) % (2**63))

    def send(self, cycle: int, sample: Any) -> None:
        """Offer the sample sent in ``cycle`` to the bus (random draws happen here, in send order)."""
        self.sent += 1
        lost = self.loss_prob > 0.0 and self._rng.random() < self.loss_prob
        jitter = int(self._rng.integers(0, self.jitter_cycles + 1)) if self.jitter_cycles else 0
        if lost:
            self.lost += 1
            return
        heapq.heappush(self._queue, (cycle + self.delay_cycles + jitter, cycle, self.sent, sample))

    def receive(self, cycle: int) -> list[Any]:
        """Samples arriving by ``cycle``, oldest send cycle first; stale ones (older than one already
        delivered) are dropped as a freshness check would drop them."""
        out = []
        while self._queue and self._queue[0][0] <= cycle:
            _, sent_cycle, _, sample = heapq.heappop(self._queue)
            if sent_cycle <= self._newest_sent:
                self.superseded += 1
                continue
            self._newest_sent = sent_cycle
            self.delivered += 1
            out.append(sample)
        return out

    def latest(self, cycle: int) -> Any | None:
        """The newest sample arriving by ``cycle``, or None if nothing new arrived (hold the last one)."""
        arrived = self.receive(cycle)
        return arrived[-1] if arrived else None

    def stats(self) -> dict[str, int]:
        return {"sent": self.sent, "lost": self.lost, "delivered": self.delivered, "superseded": self.superseded,
                "in_flight": len(self._queue)}
