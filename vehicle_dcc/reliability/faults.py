"""Fault injection specifications (``--inject-fault``): parsing, validation and the sensor faults.

A spec is ``KIND:TARGET@TIME`` with TIME in simulated seconds:

- ``kill:l1@2.0``      SIGKILL corner l1's controller process at t = 2.0 s; ``kill:l1@2.0+1.0``
                       restarts it ``+R`` = 1.0 simulated seconds later (:func:`restart_step`)
- ``kill:mpid@2.0``    the central M-PID node; ``kill:logger@2.0`` the recorder; ``kill:plant@2.0``
- ``nan:l1@2.0``       from t on, corner l1's cap pressure is published as NaN
- ``inf:l1@2.0``       ... as +inf
- ``stale:l1@2.0``     from t on, l1's sensors freeze: same values, same (old) time stamp
- ``drop:l1@2.0``      from t on, l1's sensors are not published at all
- ``delay:l1@2.0``     the answer of corner l1's controller to the first sample at or after t is held
                       back (``+D`` seconds of wall time, default twice the plant's lockstep timeout):
                       one message late past the timeout, then the controller catches up.
                       ``delay:mpid@2.0`` holds back the central node's references instead.

Kill faults are carried out by the orchestrator, sensor faults by the plant, delay faults by the
delayed node itself, so both engines' cores stay free of process management.

The step a kill lands on (:func:`fault_step`): K = max(1, ceil(TIME / period)), the first step whose
time is at or after TIME, and never step 0 (the start handshake, which every controller must answer).
In lockstep the plant holds before it sends step K's samples until the orchestrator has carried the
kill out, so the killed node answered step K - 1 and never sees step K: the same step on every
machine and at any load (docs/reliability.md, "Where a kill lands"). In real time nothing can hold;
the kill lands when the orchestrator sees the time, and its event names the step it saw.

A restart (``+R``) is simulated time too: the new process starts before the samples of step
R_step = max(K + 1, ceil((TIME + R) / period)) (:func:`restart_step`), so the outage is the R the spec
names, on every machine. In lockstep the plant holds before R_step as it does for a kill, and the
orchestrator says it is carried out only once the new process is up: built, in the graph with its
subscriptions, and (a corner) answering the plant's re-sent samples, (the central node) sending
references again. So the killed node is absent from step K through R_step - 1 exactly, and present
from R_step on. The hold also covers what makes step R_step exact (ros/nodes/holds.py): a restarted
corner is heard, and named, by the plant itself, which then waits for its answer to R_step like any
other corner's; a restarted central node's references of R_step - 1 are taken by every corner. So
its law answers every step from R_step on (the central node's references apply from R_step - 1 + L).
In real time nothing holds: the process starts when the orchestrator sees R_step, and is up when it
is up.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from ..corners import corner_ids
from ..errors import ConfigError

PROCESS_KINDS = ("kill",)
SENSOR_KINDS = ("nan", "inf", "stale", "drop")
DELAY_KINDS = ("delay",)
PROCESS_TARGETS = ("mpid", "logger", "plant")
DELAY_TARGETS = ("mpid",)
_SPEC = re.compile(r"^(?P<kind>[a-z]+):(?P<target>[a-z0-9_]+)@(?P<time>[^+]+)(?:\+(?P<restart>.+))?$")


@dataclass(frozen=True)
class FaultSpec:
    kind: str
    target: str
    time_s: float
    restart_after_s: float | None = None
    delay_s: float | None = None  # delay faults: how long the answer is held back (None: the default)

    @property
    def is_sensor_fault(self) -> bool:
        return self.kind in SENSOR_KINDS

    def __str__(self) -> str:
        # Positional and shortest-exact: launch hands this text to the plant, so it must parse back to the
        # same floats. "%g" lost digits (1234.5678 s became 1234.57 s) and wrote 1e+06, whose "+" the
        # grammar reads as the start of EXTRA.
        text = f"{self.kind}:{self.target}@{_seconds(self.time_s)}"
        extra = self.restart_after_s if self.restart_after_s is not None else self.delay_s
        return text if extra is None else f"{text}+{_seconds(extra)}"


def _seconds(value: float) -> str:
    return np.format_float_positional(value, trim="-")


def parse_fault(spec: str, axles: int) -> FaultSpec:
    """Parse one ``KIND:TARGET@TIME[+RESTART]``; any bad part is named in the error."""
    match = _SPEC.match(spec.strip()) if isinstance(spec, str) else None
    if match is None:
        raise ConfigError(f"--inject-fault {spec!r}: expected KIND:TARGET@TIME, e.g. kill:l1@2.0 or nan:r2@1.5")
    kind, target = match["kind"], match["target"]
    kinds = PROCESS_KINDS + SENSOR_KINDS + DELAY_KINDS
    if kind not in kinds:
        raise ConfigError(f"--inject-fault {spec!r}: kind {kind!r} is not one of {', '.join(kinds)}")
    corners = corner_ids(axles)
    allowed = corners + PROCESS_TARGETS if kind == "kill" else corners + DELAY_TARGETS if kind == "delay" else corners
    if target not in allowed:
        raise ConfigError(f"--inject-fault {spec!r}: target {target!r} is not one of {', '.join(allowed)}")
    time_s = _number(match["time"], spec, "time")
    what = "delay" if kind == "delay" else "restart delay"
    extra = _number(match["restart"], spec, what) if match["restart"] is not None else None
    if extra is not None and kind not in ("kill", "delay"):
        raise ConfigError(f"--inject-fault {spec!r}: only kill (+RESTART) and delay (+DELAY) faults take a +D")
    if kind == "delay":
        return FaultSpec(kind, target, time_s, delay_s=extra)
    return FaultSpec(kind, target, time_s, extra)


def _number(text: str, spec: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"--inject-fault {spec!r}: {what} {text!r} is not a number of seconds") from None
    if not math.isfinite(value) or value < 0.0:
        raise ConfigError(f"--inject-fault {spec!r}: {what} {text!r} must be a finite time >= 0 s")
    return value


def fault_step(time_s: float, period_s: float) -> int:
    """The step a process fault at ``time_s`` lands on: before the samples of the first step whose time
    is at or after it, and not before step 1. The 1e-9 absorbs the binary rounding of TIME / period
    (0.8 / 0.004 is 200.00000000000003): a time given on a step lands on that step."""
    return max(1, int(math.ceil(time_s / period_s - 1e-9)))


def restart_step(spec: FaultSpec, period_s: float) -> int | None:
    """The step before whose samples a killed process is started again (module docstring): R simulated
    seconds after the kill's time, and at least the step after the kill's, so every restart has an outage.
    None for a fault without a restart."""
    if spec.kind != "kill" or spec.restart_after_s is None:
        return None
    return max(fault_step(spec.time_s, period_s) + 1, fault_step(spec.time_s + spec.restart_after_s, period_s))


def parse_faults(specs: list[str] | tuple[str, ...], axles: int) -> tuple[FaultSpec, ...]:
    return tuple(parse_fault(s, axles) for s in specs)
