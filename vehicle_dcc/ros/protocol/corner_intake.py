"""A corner's sensor intake: a step's pressure and stroke samples paired, and the watchdog on their silence.

The plant sends each corner two samples a step, its pressures (ChamberPressures) and its stroke
(StrokeState), each tagged with the lockstep step and stamped with the simulated time it was taken.
:class:`CornerIntake` keeps them by step as plain tuples until both are in (:meth:`CornerIntake.inputs`), so
a step is answered once, whichever sample came last; it keeps the newest step each stream carried (in
real time the sensors run ahead of a corner that is behind; the node waits on the reader that is behind,
and SecOC judges a reference against the newest sensor step), and drops what a step answered no longer
needs (:meth:`answered`).

The law sees the step at which the sensors *sampled*, from their stamps (the earlier of the two): a frozen
sensor shows up as a step that stops advancing, while the answer carries the lockstep step it answers.

The sensor watchdog (:meth:`watchdog_trips`): when no sample came for ``sensor_timeout_s`` after the run
started (step 1 answered: before, the plant may be compiling or waiting for the graph), the corner trips
once (the node commands its valve to null, FAULT_STALE_INPUT) and stays tripped until a sample comes; after
the run's last step (``run_steps`` known) silence is its end, not a fault.

Plain state: times are numbers the caller read from its steady clock. test/ros/test_protocol_reference.py
drives it without DDS.
"""
from __future__ import annotations


class CornerIntake:
    """One corner's sensor samples by step and the watchdog on their silence (module docstring)."""

    def __init__(self, period_ns: int, sensor_timeout_s: float, run_steps: int = 0) -> None:
        self.period_ns = period_ns
        self.sensor_timeout_s = sensor_timeout_s
        self.run_steps = run_steps
        # step -> (stamp sec, nanosec, a, b): cap and rod pressure, or stroke and stroke rate
        self.pressures: dict[int, tuple[int, int, float, float]] = {}
        self.strokes: dict[int, tuple[int, int, float, float]] = {}
        self.newest_pressure_step = self.newest_stroke_step = -1
        self.newest_sensor_step = -1  # the newest step any sample carried
        self.last_sample_at: float | None = None  # the caller's clock at the newest sample
        self.tripped = False
        self.trips = 0
        self.trip_times: list[float] = []

    def pressure(self, step: int, sec: int, nanosec: int, cap: float, rod: float, now: float) -> bool:
        """A pressure sample at ``now``; True if it ended a watchdog trip."""
        if step > self.newest_pressure_step:
            self.newest_pressure_step = step
            if step > self.newest_sensor_step:
                self.newest_sensor_step = step
        self.pressures[step] = (sec, nanosec, cap, rod)
        self.last_sample_at = now
        if self.tripped:  # (inline, not a shared method: two calls a sample cost more than this line)
            self.tripped = False
            return True
        return False

    def stroke(self, step: int, sec: int, nanosec: int, stroke: float, stroke_rate: float, now: float) -> bool:
        """A stroke sample at ``now``; True if it ended a watchdog trip."""
        if step > self.newest_stroke_step:
            self.newest_stroke_step = step
            if step > self.newest_sensor_step:
                self.newest_sensor_step = step
        self.strokes[step] = (sec, nanosec, stroke, stroke_rate)
        self.last_sample_at = now
        if self.tripped:
            self.tripped = False
            return True
        return False

    def inputs(self, step: int):
        """(sampled step, pressure stamp sec, nanosec, cap, rod, stroke, stroke rate) of ``step`` once both
        samples are in, else None. The sampled step is the earlier of the two stamps' steps."""
        pressures = self.pressures.get(step)
        strokes = self.strokes.get(step)
        if pressures is None or strokes is None:
            return None
        sec, nanosec, cap, rod = pressures
        stroke_sec, stroke_nanosec, stroke, stroke_rate = strokes
        period = self.period_ns
        sampled = min((sec * 1_000_000_000 + nanosec) // period,
                      (stroke_sec * 1_000_000_000 + stroke_nanosec) // period)
        return sampled, sec, nanosec, cap, rod, stroke, stroke_rate

    def answered(self, step: int) -> None:
        """Step ``step`` was answered: its samples and any older ones are done with (later ones stay)."""
        for buffer in (self.pressures, self.strokes):
            buffer.pop(step, None)
            if buffer:
                for old in [k for k in buffer if k < step]:
                    del buffer[old]

    def watchdog_trips(self, now: float, last_step: int) -> bool:
        """Whether the watchdog trips at ``now`` (``last_step``: the last step answered): True once per silence."""
        if self.tripped or last_step < 1 or self.last_sample_at is None:
            return False
        if now - self.last_sample_at < self.sensor_timeout_s:
            return False
        if 0 < self.run_steps <= last_step + 1:
            return False  # the run is over: the plant has nothing more to send
        self.tripped = True
        self.trips += 1
        self.trip_times.append(now)
        return True
