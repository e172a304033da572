"""corner_controller: one corner's servo module (the prototype's STM32 board) as a ROS 2 node.

In ``dcc`` mode it subscribes only to its own corner's pressure and stroke topics and publishes
its own valve current and telemetry: nothing from other corners. In ``servo`` mode (the
centralized M-PID scheme) it also tracks the stroke reference the central node sends it, with the
prototype's CAN timing (control/mpid.py, docs/controllers.md): its answer to step k applies the
reference tagged k - L (L = ``mpid.reference_latency_steps``, 1 by default), computed from step
k - L's IMU, so a step never waits for the reference computed in that same step, and the central
node works on step k while the corners answer it. Steps k < L apply the nominal stroke at rest
(``initial_reference``); step 0 still waits for the reference tagged 0 as a handshake, so the
plant keeps re-sending step 0 (its IMU included) until the central node is in the loop. With
``run_steps`` known, the last step likewise waits for the reference tagged with it (never applied):
the corner's answer then tells the plant that the central node sent every reference of the run,
so a recorder is waited for until it has them all, and a bag holds each reference step exactly once.

In real time the orchestrator starts a servo corner with ``late_reference:=hold``: the plant does not
wait for a late answer there, so a step whose sensors are in before its due reference is answered at
once with the newest reference the corner has (as the prototype's CAN servo node holds its newest
set-point), counted as a late reference (the stats' ``late_references``, the run's
``realtime.late_references``), apart from the deadline misses. SecOC still judges every reference that
comes, and a held one older than ``reference_timeout_s`` is none (FAULT_REFERENCE_LOST). In lockstep
(``wait``, the default) a step waits for its own reference, which keeps the graph bit-identical. In real
time the sensor readers also keep only the newest sample (``newest_sample_only:=true``,
nodes.common.NEWEST_SAMPLE_QOS): a corner held up answers the step now sampled, not each one it missed.

A sensor watchdog on the steady clock covers a plant (or sensor link) that goes silent: when no
sensor sample arrived for ``sensor_timeout_s`` after the run started, the node publishes one null
valve command (0 A, fallback, FAULT_STALE_INPUT) and matching telemetry, then stays quiet until
sensors return. That command repeats the step already answered, so a lockstep plant that is only
waiting (for a lost peer) ignores it and results stay bit-identical.

Each answer is tagged with the step of the sensor sample it answers. A repeated sample of a step
already answered (the plant re-sends step 0 until the graph is up) gets the same answer again, so
the law runs exactly once per step, as in the in-process engine.

How it is spun (issue 12, the corner's CPU per step): ``main`` runs :meth:`CornerControllerNode.spin`,
a wait-set loop (nodes/waitset.py), not an executor. Each wait is for one sensor reader: the one whose
sample completed the last step (the plant sends the pressure, then the stroke, so normally the stroke;
learnt from the wake-ups, so the other order costs nothing either), or the one that is behind; plus the
reference reader while a step waits for its reference. After any wake-up every reader is emptied,
references first, so one wake-up answers a step whose samples are all in: an executor woke once per
message. Samples are read into plain tuples (nodes.wire) and the law runs on plain numbers
(``CornerController.update_values``, as the in-process engine does), so a step builds no message,
namespace or dataclass object. Timers, parameter services and SIGTERM work as under an executor
(waitset.py); an executor spinning the node still works too, message by message, through the raw
subscriptions' callbacks.

Run alone:  corner_controller --ros-args -p corner:=l1 --params-file config/vehicle_dcc.yaml

Why one module: this is one node, and its sample intake, its reference checks, its answer, its watchdog
and its wait-set loop all act on the same per-step buffers (the samples and references still waiting,
the last answer, the newest steps seen). Split into files, they would reach into each other's
attributes. What stands alone already lives elsewhere: the law in control/, message packing in wire.py,
SecOC in bus/secoc.py, the loop's machinery in waitset.py.
"""
from __future__ import annotations

import json
import math
import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from vehicle_dcc_msgs.msg import ChamberPressures, CornerTelemetry, StrokeReference, StrokeState, ValveCommand

from ... import topics
from ...bus.secoc import ACCEPTED, STALE, ReferenceVerifier, key_from_environment
from ...control import CornerController, initial_reference
from ...corners import corner_index
from ...errors import ConfigError
from ...signals import (FAULT_FOREIGN_PUBLISHER, FAULT_NONFINITE_INPUT, FAULT_REFERENCE_REJECTED, FAULT_STALE_INPUT,
                        MODE_DCC, MODE_SERVO, CornerCommand, StrokeReferenceSample)
from .common import (CONTROL_QOS, CONTROL_READER_QOS, NEWEST_SAMPLE_QOS, BusLink, FileWriter, PublisherGuard,
                     declare, declare_bus_impairment, declare_outside_readers,
                     declare_project_parameters, drain_publishers, hold_back, period_ns, run_node)
from .scheduling import RtScheduling
from .trace import open_trace
from .waitset import WaitSetLoop
from .wire import read_reference_values, read_sensor_values, telemetry_packer, valve_packer

MODES = ("dcc", "servo")
LATE_REFERENCE = ("wait", "hold")
LATE_REFERENCE_STEPS_KEPT = 1000  # the steps of the first this many held references go into the stats
_isfinite = math.isfinite
# How often a corner without recorders asks whether someone reads its telemetry [s] (a reader that
# comes later, `ros2 topic echo`, gets it from at most this much later on; with recorders it is always sent).
TELEMETRY_READERS_CHECK_S = 0.1


class CornerControllerNode(Node):
    def __init__(self, corner_hint: str | None = None, **node_options) -> None:
        """``node_options``: passed to rclpy's Node (``context``, ``parameter_overrides`` for tests)."""
        super().__init__(topics.node_name_corner(corner_hint) if corner_hint else "corner_controller", **node_options)
        self.corner = declare(self, "corner", corner_hint or "l1", "corner id this module controls (l1, r1, l2 ...)")
        self.mode = declare(self, "mode", "dcc", "dcc: compliance control; servo: track central stroke references")
        # A DCC corner takes new impedance gains while it runs (params.RUNTIME_PARAMETERS); in servo mode
        # the dcc impedance is not its law, so every project parameter is read-only there.
        self.config = declare_project_parameters(self, "corner_controller",
                                                 self._on_parameters if self.mode == "dcc" else None,
                                                 check_change=self._check_parameters)
        self.reference_timeout_s = declare(
            self, "reference_timeout_s", 2.0,
            "[s] wall time a servo-mode step waits for its stroke reference before holding the valve at null")
        self.sensor_timeout_s = declare(
            self, "sensor_timeout_s", 0.5,
            "[s] wall time without any sensor sample (after the first) before the valve is commanded to null")
        self.delay_at_s = declare(self, "delay_at_s", -1.0,
                                  "[s] fault injection: hold back the answer to the first sample at or after this "
                                  "simulated time (negative: never)")
        self.delay_s = declare(self, "delay_s", 0.0, "[s] fault injection: how long that answer is held back")
        self.run_steps = declare(self, "run_steps", 0,
                                 "steps of the run (0: unknown); silence after the last one is its end, not a fault")
        self.late_reference = declare(
            self, "late_reference", "wait",
            "servo mode: wait (a step waits for the reference due at it: lockstep, bit-identical) or hold (a step "
            "whose sensors are in before its due reference applies the newest reference it has, counted as late: "
            "real time)")
        self.newest_sample_only = declare(
            self, "newest_sample_only", False,
            "real time: the sensor readers keep only the newest sample (KEEP_LAST 1), so a corner held up answers "
            "the step now sampled instead of each step it missed (false: every sample, lockstep)")
        self.stats_path = declare(self, "stats_file", "", "write reference/guard/watchdog totals as JSON here on exit")
        self.recorders, self.observers = declare_outside_readers(self, "this node's valve and telemetry writers")
        self.rt = RtScheduling(self)
        self._trace = open_trace(topics.node_name_corner(self.corner))  # nodes.trace: off unless asked for
        corner_index(self.corner, self.config.axles)
        if self.mode not in MODES:
            raise ConfigError(f"mode = {self.mode!r}: one of {', '.join(MODES)}")
        if self.late_reference not in LATE_REFERENCE:
            raise ConfigError(f"late_reference = {self.late_reference!r}: one of {', '.join(LATE_REFERENCE)}")
        for name in ("reference_timeout_s", "sensor_timeout_s"):
            if not getattr(self, name) > 0.0:
                raise ConfigError(f"{name} = {getattr(self, name)!r}: must be > 0")
        if not self.delay_s >= 0.0:
            raise ConfigError(f"delay_s = {self.delay_s!r}: must be >= 0")
        self.law = CornerController(self.corner, self.config, self.mode)
        self._servo = self.mode == "servo"
        self._mode_code = MODE_SERVO if self._servo else MODE_DCC
        self._latency = self.config.mpid.reference_latency_steps
        # The per-step buffers hold plain tuples, not message objects: step -> (stamp sec, nanosec, a, b),
        # a and b being cap and rod pressure, or stroke and stroke rate.
        self._pressures: dict[int, tuple[int, int, float, float]] = {}
        self._strokes: dict[int, tuple[int, int, float, float]] = {}
        self._references: dict[int, StrokeReferenceSample] = {}
        self._waiting_since: dict[int, float] = {}
        # After one reference timeout the central node counts as silent: later steps do not wait for
        # it (a SIGKILLed node stays in the graph until its DDS lease expires), until a reference arrives.
        self._central_silent = False
        self._newest_reference_step = -1  # the newest step of an accepted reference (the stats show it)
        self._last_step = -1
        self._newest_sensor_step = -1  # the newest step any sensor sample carried (ahead of _last_step in real time)
        self._newest_pressure_step = -1
        self._newest_stroke_step = -1
        # (step, stamp, CornerCommand fields as a tuple, valve bytes) of the last answer: re-sent as is, or
        # nulled by the watchdog (a tuple: a frozen dataclass per step costs more than the whole law)
        self._answer: tuple[int, tuple[int, int], tuple, bytes] | None = None
        self._period_ns = period_ns(self.config)
        self._last_sensor_wall: float | None = None
        self._watchdog_tripped = False
        self.watchdog_trips = 0
        self.watchdog_trip_times: list[float] = []  # time.monotonic() of each trip (one clock for all processes)
        self._delayed = False
        self._pack_valve = valve_packer(self.corner)
        self._pack_telemetry = telemetry_packer(self.corner)
        self._telemetry_readers = 0
        self._telemetry_checked_at = -math.inf
        self.valve_pub = self.create_publisher(ValveCommand, topics.corner_valve_current(self.corner), CONTROL_QOS)
        self.telemetry_pub = self.create_publisher(CornerTelemetry, topics.corner_telemetry(self.corner),
                                                   CONTROL_QOS)
        # raw: the samples are read with struct (nodes.wire), not deserialized into message objects
        sensor_qos = NEWEST_SAMPLE_QOS if self.newest_sample_only else CONTROL_READER_QOS
        self.pressure_sub = self.create_subscription(
            ChamberPressures, topics.corner_pressure(self.corner),
            lambda data: self._pressure(*read_sensor_values(data)), sensor_qos, raw=True)
        self.stroke_sub = self.create_subscription(
            StrokeState, topics.corner_stroke(self.corner),
            lambda data: self._stroke(*read_sensor_values(data)), sensor_qos, raw=True)
        self.publisher_guards = [PublisherGuard(self, self.pressure_sub, topics.corner_pressure(self.corner), topics.PLANT_NODE),
                       PublisherGuard(self, self.stroke_sub, topics.corner_stroke(self.corner), topics.PLANT_NODE)]
        # The sensor reader whose sample completed the last step: the one spin() wakes on (module docstring).
        self._completing_sub = self.stroke_sub
        self.reference_sub = None
        self.verifier = None
        self._rejected_this_step = False
        self._last_reference_identity: tuple[int, int, bytes] | None = None
        # late_reference = hold (real time): the reference the last answer applied, held for a step whose own
        # reference is late, as the prototype's CAN servo node keeps its newest set-point; and what it counted.
        self._hold_late = self._servo and self.late_reference == "hold"
        self._reference_timeout_ns = self.reference_timeout_s * 1e9
        self._applied_reference: StrokeReferenceSample | None = None
        self.late_references = 0
        self.late_reference_steps: list[int] = []
        self.references_after_answer = 0  # due references that came after their step was answered (hold)
        if self._servo:
            self.reference_sub = self.create_subscription(
                StrokeReference, topics.corner_stroke_reference(self.corner),
                lambda data: self._reference(*read_reference_values(data)), CONTROL_READER_QOS, raw=True)
            self.publisher_guards.append(PublisherGuard(self, self.reference_sub, topics.corner_stroke_reference(self.corner),
                                              topics.MPID_NODE))
            # Until a first reference crosses an impaired bus the corner holds the initial one (the timing model).
            self.reference_link = BusLink(declare_bus_impairment(self, topics.corner_stroke_reference(self.corner)),
                                          held=initial_reference(0))
            key = key_from_environment()
            if key is not None:
                self.verifier = ReferenceVerifier(key, self.corner, latency_steps=self._latency)
            # Wall clock, not /clock: simulated time stands still while the plant waits for this answer,
            # and a SIGKILLed central node stays in the graph until its DDS lease runs out.
            self.create_timer(0.01, self._check_reference_timeouts, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_timer(min(0.05, self.sensor_timeout_s / 4.0), self._check_sensor_watchdog,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        # The file is written by a thread of its own (nodes.common.FileWriter): a write can block for tens
        # of milliseconds on a busy disk, and in the executor's thread that is a step's answer held back.
        self._stats_writer = FileWriter() if self.stats_path else None
        if self.stats_path:  # also every second: a SIGKILLed or hung process still leaves recent totals
            self.create_timer(1.0, self._write_stats, clock=Clock(clock_type=ClockType.STEADY_TIME))
        # The compiled law's first call (numba's start in this process, ~0.5 s) now, with the readers and writers
        # already created: discovery goes on meanwhile, and step 0's answer does not wait for it.
        self.law.warm_up()
        self.get_logger().info(f"corner {self.corner} in {self.mode} mode")

    @staticmethod
    def _check_parameters(config) -> None:
        """The velocity-compensated corner has no live gains: refuse a change rather than take and ignore it."""
        if config.force_loop.dcc_corner_loop == "velocity_compensated":
            raise ConfigError("this corner runs the velocity-compensated loop: the dcc impedance gains are not in "
                              "it (its impedance, force_loop.stiffness_n_m / damping_n_s_m, is fixed for the run)")

    def _on_parameters(self, config, changed: list[str]) -> None:
        """A validated run-time change (common.declare_project_parameters): applied from the next step on."""
        self.config = config
        self.law.set_impedance_gains(config.dcc)
        self.get_logger().info("from the next step on: " + ", ".join(
            f"{name} = {getattr(config.dcc, name.split('.', 1)[1])}" for name in changed))

    def _sensor_arrived(self) -> None:
        self._last_sensor_wall = time.monotonic()
        if self._watchdog_tripped:
            self._watchdog_tripped = False
            self.get_logger().info("sensors are back: the law is in control again")

    def _check_sensor_watchdog(self) -> None:
        # Armed once the plant has stepped: before step 1 it may be compiling or waiting for the graph.
        if self._watchdog_tripped or self._last_step < 1 or self._last_sensor_wall is None:
            return
        if time.monotonic() - self._last_sensor_wall < self.sensor_timeout_s:
            return
        if 0 < self.run_steps <= self._last_step + 1:
            return  # the run is over: the plant has nothing more to send
        self._watchdog_tripped = True
        self.watchdog_trips += 1
        self.watchdog_trip_times.append(time.monotonic())
        step, (sec, nanosec), values, _ = self._answer
        # The step already answered: a plant that is alive but waiting ignores it, a valve driver applies it.
        self.valve_pub.publish(self._pack_valve(step, sec, nanosec, 0.0, False, True, FAULT_STALE_INPUT))
        self.telemetry_pub.publish(self._telemetry_bytes(step, sec, nanosec, values, current=0.0, saturated=False,
                                                         faults=FAULT_STALE_INPUT))
        self.get_logger().warning(f"no sensor sample for {self.sensor_timeout_s} s after step {step}: "
                                  "valve commanded to null (FAULT_STALE_INPUT)")
        if self.stats_path:
            self._write_stats()  # at once: an orchestrator watching a lost plant waits for this

    def _telemetry_bytes(self, step: int, sec: int, nanosec: int, values: tuple, *, current: float,
                         saturated: bool, faults: int) -> bytes:
        """The CornerTelemetry of the command ``values`` (CornerCommand's fields in order; nodes.convert.
        telemetry_message's mapping) with the current, saturation and faults that went to the valve."""
        _, _, _, _, mode, force, force_error, reference, reference_rate, sliding, disturbance, _ = values
        return self._pack_telemetry(step, sec, nanosec, mode, force, force_error, reference, reference_rate, sliding,
                                    disturbance, current, saturated, faults)

    @property
    def _last_answer(self) -> tuple[int, tuple[int, int], CornerCommand, bytes] | None:
        """(step, stamp, command, valve bytes) of the last answer, or None before the first (for tests and logs)."""
        if self._answer is None:
            return None
        step, stamp_, values, valve = self._answer
        return step, stamp_, CornerCommand(*values), valve

    def totals(self) -> dict:
        """What this corner counted over its life: for tests, the fault campaign and the shutdown log."""
        return {"corner": self.corner, "mode": self.mode, "last_step": self._last_step,
                "watchdog_trips": self.watchdog_trips, "watchdog_trip_monotonic_s": self.watchdog_trip_times,
                "foreign_publisher_detections": sum(g.detections for g in self.publisher_guards),
                "references": dict(self.verifier.counts) if self.verifier is not None else None,
                "late_reference": self.late_reference if self._servo else None,
                "late_references": self.late_references, "late_reference_steps": self.late_reference_steps,
                "references_after_answer": self.references_after_answer,
                # servo mode: what a restarted central node's hold waits for (ros/watch.wait_for_restarted)
                "newest_reference_step": self._newest_reference_step if self._servo else None,
                "reference_writers_named": self._reference_writers_named() if self._servo else None}

    def _reference_writers_named(self) -> bool | None:
        """Every writer of this corner's reference topic is named the central node in this node's graph: a
        newly matched writer is nameless for a while, and while it is, the guard holds it for foreign.
        None once the node's context is shut down (the final totals)."""
        try:
            infos = self.get_publishers_info_by_topic(topics.corner_stroke_reference(self.corner))
        except Exception:  # noqa: BLE001 - rclpy's RCLError: the context is gone, nothing to ask
            return None
        return bool(infos) and all(i.node_name == topics.MPID_NODE for i in infos)

    def _write_stats(self) -> None:
        # Compact on purpose: with indent, json falls back to its Python encoder, whose nested closures form
        # reference cycles; written every second, that garbage waited for a full collection and showed as
        # the corner's only growing allocation site (tracemalloc, +242 blocks a minute). The C encoder makes none.
        self._stats_writer.submit(self.stats_path, json.dumps(self.totals()))

    def drain(self) -> None:
        drain_publishers(self, (self.valve_pub, self.telemetry_pub), self.observers)

    def close(self) -> None:
        if self._trace is not None:
            self._trace.close()
        print(f"corner totals: {json.dumps(self.totals())}", flush=True)
        if self.stats_path:
            self._stats_writer.close()  # what is queued first, then the final totals, here and now
            FileWriter.write_now(self.stats_path, json.dumps(self.totals()))

    # --- samples in: the raw subscriptions' callbacks (and spin()'s takes) call these with plain values

    def _pressure(self, step: int, sec: int, nanosec: int, cap: float, rod: float) -> None:
        self._sensor_arrived()
        if step > self._newest_pressure_step:
            self._newest_pressure_step = step
            if step > self._newest_sensor_step:
                self._newest_sensor_step = step
        self._pressures[step] = (sec, nanosec, cap, rod)
        self._try_answer(step)

    def _stroke(self, step: int, sec: int, nanosec: int, stroke: float, stroke_rate: float) -> None:
        self._sensor_arrived()
        if step > self._newest_stroke_step:
            self._newest_stroke_step = step
            if step > self._newest_sensor_step:
                self._newest_sensor_step = step
        self._strokes[step] = (sec, nanosec, stroke, stroke_rate)
        self._try_answer(step)

    def _on_pressure(self, msg) -> None:
        """A ChamberPressures message object (or anything with its fields), as an executor would deliver it."""
        self._pressure(int(msg.step), msg.header.stamp.sec, msg.header.stamp.nanosec, msg.cap_pressure,
                       msg.rod_pressure)

    def _on_stroke(self, msg) -> None:
        """A StrokeState message object, as :meth:`_on_pressure`."""
        self._stroke(int(msg.step), msg.header.stamp.sec, msg.header.stamp.nanosec, msg.stroke, msg.stroke_rate)

    def _on_reference(self, msg: StrokeReference) -> None:
        """A StrokeReference message object, as :meth:`_on_pressure`."""
        self._reference(int(msg.step), msg.header.stamp.sec, msg.header.stamp.nanosec, msg.stroke, msg.stroke_rate,
                        msg.stroke_acceleration, int(msg.freshness), bytes(msg.mac))

    def _reference(self, step: int, sec: int, nanosec: int, stroke: float, stroke_rate: float,
                   stroke_acceleration: float, freshness: int, mac: bytes) -> None:
        if self._trace is not None:
            self._trace.add("ref", step)
        identity = (step, freshness, mac)
        if identity == self._last_reference_identity:
            return  # the central node re-sent the answer to a re-sent sample: a duplicate, not a replay
        if self.verifier is not None:
            # Fresh relative to the newest sensor step, not to the last step answered: in real time the
            # sensors (and the central node's references) run ahead of a corner that is behind, and a
            # reference for the step now sampled is the freshest there is. In lockstep the two agree.
            # A reference may also come before its step's sensor sample: hence at least _last_step + 1.
            # The verifier judges the step the reference is applied at (its own step + L), bus/secoc.py.
            verdict = self.verifier.check_values(step, stroke, stroke_rate, stroke_acceleration, freshness, mac,
                                                 max(self._newest_sensor_step, self._last_step + 1))
            if verdict == STALE and self._central_silent:
                # Authentic and with a fresh counter, only too late: the central node is alive again (back
                # from a restart or a stall) and working through its backlog of IMU samples. Wait for its
                # references again, so the lockstep waits for it to catch up instead of running ahead of
                # it for ever (every later reference would be stale too). Its content is not used.
                self._central_silent = False
            if verdict != ACCEPTED:
                self._rejected_this_step = True
                self.get_logger().warning(f"rejected a {verdict} stroke reference for step {step} "
                                          f"(totals {self.verifier.counts})", throttle_duration_sec=1.0)
                return
        self._last_reference_identity = identity
        came_back = self._central_silent
        self._central_silent = False
        self._references[step] = StrokeReferenceSample(step, stroke, stroke_rate, stroke_acceleration)
        self._newest_reference_step = max(self._newest_reference_step, step)
        if came_back and self.stats_path:
            # at once: an orchestrator holding the plant for a restarted central node waits for this
            # (ros/watch.wait_for_restarted)
            self._write_stats()
        if self._latency > 0 and (step == 0 or step + 1 == self.run_steps):
            self._try_answer(step)  # the opening or the closing handshake (module docstring)
        if step + self._latency > self._last_step:
            self._try_answer(step + self._latency)  # the step that applies it
        elif self._hold_late and step > 0:
            # Its step was answered with a held reference: it came too late for it, but it is the newest the
            # corner has, and a step whose own reference is late again holds this one.
            self.references_after_answer += 1

    def _newest_reference(self, source: int) -> StrokeReferenceSample | None:
        """The newest accepted reference tagged at most ``source`` (the step a late one is due from), else the
        one the last answer applied; None before the first (a step with nothing to hold waits)."""
        older = [k for k in self._references if k <= source]
        if older:
            return self._references[max(older)]
        return self._applied_reference

    def _check_reference_timeouts(self) -> None:
        now = time.monotonic()
        for step, since in list(self._waiting_since.items()):
            if now - since >= self.reference_timeout_s:
                if not self._central_silent:
                    self.get_logger().warning(f"no stroke reference for step {step} within reference_timeout_s = "
                                              f"{self.reference_timeout_s} s: valve held at null until one arrives")
                self._central_silent = True
                self._try_answer(step, give_up_on_reference=True)

    # --- the answer

    def _try_answer(self, step: int, *, give_up_on_reference: bool = False) -> None:
        if step <= self._last_step:
            if step == self._last_step and self._answer is not None:
                self.valve_pub.publish(self._answer[3])  # a re-sent sample: the same answer again
            return
        pressures = self._pressures.get(step)
        strokes = self._strokes.get(step)
        if pressures is None or strokes is None:
            return
        if self._answer is None and not self._readers_matched():
            # The first answer waits until every reader has matched this node's writers: a sample sent
            # before a reader matched is lost to it (volatile durability), so a recorder would miss the
            # first steps. The plant re-sends the step's sensors while it waits, which retries this.
            return
        reference = None
        if self._servo:
            source = step - self._latency  # the step whose IMU gave the reference this step applies
            # At step 0 the reference tagged 0 is only the handshake; from step L on it is the one applied.
            reference = self._references.get(max(source, 0))
            last_step = self._latency > 0 and 0 < self.run_steps == step + 1
            missing = reference is None and (source >= 0 or step == 0)
            held = None
            if self._hold_late and step > 0 and (missing or last_step):
                # Real time (late_reference = hold): the plant does not wait, so neither does the corner. A step
                # whose sensors are in before its due reference applies the newest one it has, as the prototype's
                # CAN servo node holds its newest set-point; the closing handshake (a lockstep recorder's flow
                # control) is not waited for either. Counted (late_references), never silent: the run's report
                # keeps these apart from its deadline misses (docs/graph.md, "Real time").
                # A held reference older than reference_timeout_s is none: the central node is silent, and the
                # step gets no reference (FAULT_REFERENCE_LOST, valve at null) instead of a wait the plant does
                # not make; the next reference that comes is applied again.
                if missing:
                    held = self._newest_reference(source)
                    if held is not None and (source - held.step) * self._period_ns > self._reference_timeout_ns:
                        held = None
                    missing = False
                last_step = False
            if missing or (last_step and step not in self._references):  # the closing handshake (docstring)
                central_gone = self._central_silent or self.reference_sub.get_publisher_count() == 0
                if not (give_up_on_reference or central_gone):
                    self._waiting_since.setdefault(step, time.monotonic())
                    if self._trace is not None:
                        self._trace.add("refwait", step)
                    return
            if held is not None:
                # Already through the bus model when it was applied (or, newer, through SecOC when it came).
                reference = held
                self.late_references += 1
                if len(self.late_reference_steps) < LATE_REFERENCE_STEPS_KEPT:
                    self.late_reference_steps.append(step)
                if self._trace is not None:
                    self._trace.add("held", step, held.step)
            elif source < 0:
                reference = initial_reference(step)
            else:
                # The bus impairment counts in the sender's cycles: the reference was sent in cycle `source`.
                reference = self.reference_link.use(source, reference)
            self._applied_reference = reference
        sec, nanosec, cap, rod = pressures
        stroke_sec, stroke_nanosec, stroke, stroke_rate = strokes
        # The law sees the step at which the sensors sampled (from their stamps), so a frozen sensor
        # shows up as a step that stops advancing; the answer carries the lockstep step it answers.
        period = self._period_ns
        sampled = min((sec * 1_000_000_000 + nanosec) // period,
                      (stroke_sec * 1_000_000_000 + stroke_nanosec) // period)
        law = self.law
        current = law.update_values(sampled, cap, rod, stroke, stroke_rate, reference)
        saturated, fallback, faults = law.saturated, law.fallback, law.faults
        # The command as CornerCommand's fields (what CornerController.update returns), before the node's overrides
        values = (sampled, current, saturated, fallback, self._mode_code, law.actuator_force_n, law.force_error_n,
                  law.stroke_reference_m, law.stroke_reference_rate_m_s, law.sliding_variable,
                  law.disturbance_estimate, faults)
        overridden = False
        if not _isfinite(current):
            # signals.guard_command, the last line before a valve: a law that overflowed on absurd input
            current, saturated, fallback, faults = 0.0, False, True, faults | FAULT_NONFINITE_INPUT
            overridden = True
        if self._rejected_this_step:
            faults |= FAULT_REFERENCE_REJECTED
            self._rejected_this_step = False
            overridden = True
        for guard in self.publisher_guards:
            if guard.foreign_publishers():
                current, saturated, fallback = 0.0, False, True
                faults |= FAULT_FOREIGN_PUBLISHER
                overridden = True
                break
        if overridden:
            values = (sampled, current, saturated, fallback, *values[4:11], faults)
        if not self._delayed and 0.0 <= self.delay_at_s <= step * self._period_ns * 1e-9:
            self._delayed = True  # fault injection: one answer arrives late, past the plant's timeout
            self.get_logger().warning(f"delay fault: holding back the answer to step {step} for {self.delay_s} s")
            if not hold_back(self, self.delay_s):
                return  # stopped while it held the answer back
        # pre-serialized (nodes.wire): the same CDR rclpy would send, without building message objects
        valve = self._pack_valve(step, sec, nanosec, current, saturated, fallback, faults)
        # Before the first answer, not after it: the graph is up (every reader of ours matched; rt_sched: never
        # at start), and an answer the plant has is then proof that this node runs under its scheduling (the
        # plant's real-time clock starts once every controller answered step 0).
        if not self.rt.done:
            self.rt.apply_once()
        self.valve_pub.publish(valve)
        if self._trace is not None:
            self._trace.add("answer", step)
        if self._telemetry_read():  # nobody reads telemetry without a recorder
            self.telemetry_pub.publish(self._telemetry_bytes(step, sec, nanosec, values, current=current,
                                                             saturated=saturated, faults=faults))
        self._last_step = step
        self._answer = (step, (sec, nanosec), values, valve)
        # What this step used is done with; in real time the sensors may be ahead (later steps stay).
        for buffer in (self._pressures, self._strokes, self._waiting_since):
            buffer.pop(step, None)
            if buffer:
                for old in [k for k in buffer if k < step]:
                    del buffer[old]
        # A reference is done with once the step that applies it is answered (the next one may be here already).
        if self._references:
            for old in [k for k in self._references if k <= step - self._latency]:
                del self._references[old]

    def _telemetry_read(self) -> bool:
        """Whether someone reads the telemetry: always with recorders (they matched before the first answer);
        else the writer's matched count, asked at most every TELEMETRY_READERS_CHECK_S (a query per step
        cost a few us of a step's ~100)."""
        if self.recorders:
            return True
        now = self._last_sensor_wall
        if now - self._telemetry_checked_at >= TELEMETRY_READERS_CHECK_S:
            self._telemetry_checked_at = now
            self._telemetry_readers = self.telemetry_pub.get_subscription_count()
        return self._telemetry_readers > 0

    def _readers_matched(self) -> bool:
        """The writers' own view (not the graph's): the plant and the recorders on the valve topic, the
        recorders on telemetry."""
        return (self.valve_pub.get_subscription_count() >= 1 + self.recorders
                and self.telemetry_pub.get_subscription_count() >= self.recorders)

    # --- the loop

    def spin(self) -> None:
        """Serve this node until shutdown on a :class:`~vehicle_dcc.ros.nodes.waitset.WaitSetLoop` (what
        ``main`` runs; an executor spinning the node works too, message by message).

        Each wait is for the one sensor reader whose sample completes the next step (module docstring),
        plus the reference reader while a step waits for its reference (in real time always, below); after
        any wake-up every reader
        is emptied, references first, so a step whose samples are all in is answered on that wake-up."""
        loop = WaitSetLoop(self)
        pressure, stroke, references = self.pressure_sub, self.stroke_sub, self.reference_sub
        take_pressure, take_stroke = pressure.handle.take_message, stroke.handle.take_message
        take_reference = references.handle.take_message if references is not None else None
        # Real time (late_reference = hold): a reference comes in the cycle before the one that applies it (the
        # CAN timing), in the slack after the corners answered. Taken then, its check (SecOC) and bookkeeping,
        # 25-40 us a step (bench_corner.py, servo against dcc), are off the path the next step's sample starts.
        # Three same-minute 20 s M-PID pairs: p99 from the own sample 1.30, 1.11, 1.25 ms against 1.28, 1.26, 1.36.
        wake_on_references = self._hold_late
        while not loop.stopped:
            if self._newest_stroke_step > self._newest_pressure_step:
                waited = pressure
            elif self._newest_pressure_step > self._newest_stroke_step:
                waited = stroke
            else:
                waited = self._completing_sub
            answered = self._last_step
            ready = loop.wait((waited, references) if self._waiting_since or wake_on_references else (waited,))
            if self._trace is not None:
                self._trace.add("wake")
            if take_reference is not None:
                while (taken := take_reference(StrokeReference, True)) is not None:
                    self._reference(*read_reference_values(taken[0]))
            while (taken := take_pressure(ChamberPressures, True)) is not None:
                self._pressure(*read_sensor_values(taken[0]))
            while (taken := take_stroke(StrokeState, True)) is not None:
                self._stroke(*read_sensor_values(taken[0]))
            if self._last_step != answered and waited.handle.pointer in ready:
                self._completing_sub = waited


def _corner_from_args(argv: list[str]) -> str | None:
    """The ``corner:=X`` of ``-p corner:=X`` on the command line, to name the node after its corner."""
    for arg in argv:
        if arg.startswith("corner:="):
            return arg.split(":=", 1)[1]
    return None


def main(args: list[str] | None = None) -> int:
    argv = sys.argv if args is None else args
    return run_node(lambda: CornerControllerNode(_corner_from_args(argv)), args=argv,
                    loop=lambda node, _: node.spin(), executor_factory=None)


if __name__ == "__main__":
    sys.exit(main())
