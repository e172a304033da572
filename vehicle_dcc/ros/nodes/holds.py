"""The plant's holds for process faults: a kill lands between two lockstep steps, on its step exactly.

A kill fault (``kill:l1@1.0``) is carried out by the orchestrator, which follows the plant only
through its low-rate progress topic. Without a hold, an orchestrator starved by load saw the time
late and the kill landed at a load-dependent step (a 2 s M-PID run beside four busy loops: 0.816 to
0.844 s for a kill at 0.8 s), or after the run's end. So in lockstep the plant is given the steps of
the run's process faults (``hold_at_steps``, :func:`vehicle_dcc.reliability.faults.fault_step`);
before it sends the samples of such a step K it says so on ``topics.PLANT_PROGRESS`` (the time of
step K, sent at once, not throttled) and waits until the orchestrator says on
``topics.FAULTS_CARRIED_OUT`` that every fault up to step K is carried out. The killed node then
answered step K - 1 and never sees step K, on any machine and at any load.

While it holds, the plant re-sends step K - 1's samples every ``KEEPALIVE_S`` (as a lockstep wait
does), so a healthy corner's sensor watchdog sees a live plant and a central node that lost an IMU
sample gets it again. The hold is bounded (the plant's ``startup_timeout_s``): an orchestrator that
never answers is an error naming the step, not a hang. In real time nothing holds: the clock cannot
stop, and the parameter is refused there.

The plant is told which corner each hold kills (``corner_kills``, ``l1@K``): once the orchestrator's word
has come, that corner's process is gone (killed and reaped), so the plant holds its valve at null from
step K on at once, instead of waiting ``step_timeout_s`` for an answer that cannot come (a SIGKILLed
writer stays in the graph until its lease runs out, so the graph check does not see it go).

A corner's restart (``kill:l1@1.0+0.5``) is a hold too, at its restart step R. The plant is also told
which corner comes back there (``corner_restarts``, ``l1@R``): after the orchestrator's word it holds on
until it has heard the new process answer the re-sent samples of step R - 1 itself, and takes the corner
back into the lockstep before step R's samples go out. So the plant waits for the corner's answer to step
R as for any other corner's, and the corner's law answers every step from R on, at any load (without
this, the plant did not wait for a corner it had lost, and took it back only once an answer happened to
reach it while a step was still open: at R or, under load, some steps later).

This module owns the parameters, the latched QoS both sides use, and the wait; plant_sim calls it at
the top of each lockstep step (one integer comparison a step).
"""
from __future__ import annotations

import array
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rcl_interfaces.msg import ParameterDescriptor
from std_msgs.msg import Int64

from ... import topics
from ...errors import ConfigError, GraphError

# Latched: the newest word reaches a reader that matched after it was sent, and nothing is lost to a
# reader that was busy (one sample a fault, so depth 1 is all there is to keep).
HOLD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
NO_HOLDS = [-1]  # the parameter's default: a list of whole numbers that names no step
PARAMETER = "hold_at_steps"
KILLS_PARAMETER = "corner_kills"
RESTARTS_PARAMETER = "corner_restarts"


def declare_hold_steps(node: Node, timing: str) -> tuple[int, ...]:
    """The plant's ``hold_at_steps``: sorted, without repeats; every step a whole number >= 1."""
    node.declare_parameter(PARAMETER, NO_HOLDS, ParameterDescriptor(
        description="lockstep: before the samples of each of these steps, hold until the orchestrator has "
                    f"carried out the run's process faults up to it ({topics.FAULTS_CARRIED_OUT}); [-1]: none",
        dynamic_typing=True, read_only=True))
    value = node.get_parameter(PARAMETER).value
    if isinstance(value, array.array):
        value = value.tolist()
    if value == NO_HOLDS:
        return ()
    if not isinstance(value, list) or not value or \
            any(isinstance(v, bool) or not isinstance(v, int) or v < 1 for v in value):
        raise ConfigError(f"{PARAMETER} = {value!r}: expected a list of whole step numbers >= 1 "
                          f"(or {NO_HOLDS} for none)")
    if timing != "lockstep":
        raise ConfigError(f"{PARAMETER} = {value!r}: only a lockstep plant can hold (timing = {timing!r})")
    return tuple(sorted(set(value)))


def _declare_corner_steps(node: Node, name: str, description: str, holds: tuple[int, ...],
                          corners) -> dict[int, tuple[int, ...]]:
    """A CORNER@STEP list parameter: per hold step, the indices in ``corners`` it names there. Every entry names
    a corner of the run and a step of ``hold_at_steps``."""
    node.declare_parameter(name, [""], ParameterDescriptor(description=description, read_only=True))
    value = [v for v in node.get_parameter(name).value if v]
    named: dict[int, list[int]] = {}
    for entry in value:
        corner, _, step = entry.partition("@")
        if corner not in corners or not step.isdigit() or int(step) not in holds:
            raise ConfigError(f"{name} = {value!r}: {entry!r} is not CORNER@STEP with a corner of "
                              f"{', '.join(corners)} and a step of {PARAMETER} = {list(holds) or NO_HOLDS}")
        named.setdefault(int(step), []).append(list(corners).index(corner))
    return {step: tuple(sorted(set(i))) for step, i in named.items()}


def declare_corner_kills(node: Node, holds: tuple[int, ...], corners) -> dict[int, tuple[int, ...]]:
    """The plant's ``corner_kills`` (``["l1@250"]``): per hold step, the corners killed there."""
    return _declare_corner_steps(node, KILLS_PARAMETER, "lockstep: CORNER@STEP for each corner killed in the hold "
                                 f"before STEP (one of {PARAMETER}); the plant holds its valve at null from there",
                                 holds, corners)


def declare_corner_restarts(node: Node, holds: tuple[int, ...], corners) -> dict[int, tuple[int, ...]]:
    """The plant's ``corner_restarts`` (``["l1@425"]``): per hold step, the corners restarted there."""
    return _declare_corner_steps(node, RESTARTS_PARAMETER, "lockstep: CORNER@STEP for each corner restarted in the "
                                 f"hold before STEP (one of {PARAMETER}); the plant takes it back into the lockstep "
                                 "there once it answered", holds, corners)


class FaultHolds:
    """The plant's side: the steps still to hold at, the orchestrator's word, and what each hold took."""

    def __init__(self, node: Node, steps: tuple[int, ...], *, timeout_s: float) -> None:
        self._steps = list(steps)
        self.next_step = self._steps[0] if self._steps else -1  # compared with the plant's step every step
        self.timeout_s = timeout_s
        self.carried_out = -1
        self.held: list[dict] = []  # per hold: its step and the wall time it took (in the run's summary)
        self._sub = node.create_subscription(Int64, topics.FAULTS_CARRIED_OUT, self._on_word, HOLD_QOS) \
            if self._steps else None

    def _on_word(self, msg) -> None:
        self.carried_out = max(self.carried_out, int(msg.data))

    def matched(self) -> bool:
        """The orchestrator's writer is matched (part of the plant's graph wait): nothing else to wait for
        when there is nothing to hold at."""
        return self._sub is None or self._sub.get_publisher_count() >= 1

    def hold(self, step: int, executor, *, announce, keepalive, keepalive_s: float) -> None:
        """Say that the plant holds before ``step`` (``announce()``), then wait for the orchestrator's word,
        re-sending the last samples (``keepalive()``) every ``keepalive_s`` meanwhile."""
        started = time.monotonic()
        announce()
        next_keepalive = started + keepalive_s
        while self.carried_out < step:
            now = time.monotonic()
            if now - started > self.timeout_s:
                raise GraphError(f"held before step {step} for a process fault, but the orchestrator did not say "
                                 f"on {topics.FAULTS_CARRIED_OUT} that it was carried out within {self.timeout_s} s")
            if now >= next_keepalive:
                keepalive()
                next_keepalive = now + keepalive_s
            executor.spin_once(timeout_sec=0.05)
        self.held.append({"step": step, "held_s": time.monotonic() - started})
        self._steps = [s for s in self._steps if s > step]
        self.next_step = self._steps[0] if self._steps else -1


__all__ = ["HOLD_QOS", "KILLS_PARAMETER", "NO_HOLDS", "PARAMETER", "RESTARTS_PARAMETER", "FaultHolds",
           "declare_corner_kills", "declare_corner_restarts", "declare_hold_steps"]
