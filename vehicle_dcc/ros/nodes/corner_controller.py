"""corner_controller: one corner's servo module (the prototype's STM32 board) as a ROS 2 node.

A shell around plain objects: it reads its own corner's pressure and stroke samples (nodes.wire) into the
sensor intake and watchdog (ros/protocol/corner_intake.py), runs the corner law named by ``mode`` behind
its output guard (control/registry.py, control/safety.py), and publishes the valve command and telemetry
packed from the law's attributes by name (nodes.layouts). A law that ``takes_reference`` also reads its
corner's stroke reference; which one each step applies and when it waits is the reference policy's
(ros/protocol/reference_policy.py). docs/node-protocols.md, "Reference policy (corner)", tells the
protocol; a step builds no message or dataclass object.

``main`` spins it on a wait-set loop (nodes/waitset.py): each wait is for the sensor reader whose sample
completes the next step (learnt from the wake-ups), plus the reference reader while a step waits (in real
time always); after a wake-up every reader is emptied, references first. An executor spinning the node
works too, through the raw subscriptions' callbacks.

Run alone:  corner_controller --ros-args -p corner:=l1 --params-file config/vehicle_dcc.yaml
"""
from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import replace

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from vehicle_dcc_msgs.msg import ChamberPressures, CornerTelemetry, StrokeReference, StrokeState, ValveCommand

from ... import topics
from ...bus.secoc import ACCEPTED, ReferenceVerifier, key_from_environment
from ...control import initial_reference
from ...control.registry import corner_law_spec, make_corner_law
from ...corners import corner_index
from ...errors import ConfigError
from ...signals import FAULT_FOREIGN_PUBLISHER, FAULT_REFERENCE_REJECTED, FAULT_STALE_INPUT, CornerCommand
from ..protocol.corner_intake import CornerIntake
from ..protocol.reference_policy import DUPLICATE, WAIT, ReferencePolicy
from .common import (CONTROL_QOS, CONTROL_READER_QOS, NEWEST_SAMPLE_QOS, BusLink, FileWriter, PublisherGuard,
                     declare_bus_impairment, declare_node_parameters, declare_outside_readers,
                     declare_project_parameters, drain_publishers, hold_back, period_ns, run_node)
from .scheduling import RtScheduling
from .trace import open_trace
from .waitset import WaitSetLoop
from .wire import command_telemetry_packer, command_valve_packer, read_reference_values, read_sensor_values

# How often a corner without recorders asks whether someone reads its telemetry [s] (a reader that
# comes later, `ros2 topic echo`, gets it from at most this much later on; with recorders it is always sent).
TELEMETRY_READERS_CHECK_S = 0.1
_STEADY = ClockType.STEADY_TIME


class CornerControllerNode(Node):
    def __init__(self, corner_hint: str | None = None, **node_options) -> None:
        """``node_options``: passed to rclpy's Node (``context``, ``parameter_overrides`` for tests)."""
        super().__init__(topics.node_name_corner(corner_hint) if corner_hint else "corner_controller", **node_options)
        own = declare_node_parameters(self, "corner_controller", corner=corner_hint or "l1")
        self.corner, self.mode, self.run_steps = own.corner, own.mode, own.run_steps
        self.reference_timeout_s, self.sensor_timeout_s = own.reference_timeout_s, own.sensor_timeout_s
        self.delay_at_s, self.delay_s, self.stats_path = own.delay_at_s, own.delay_s, own.stats_file
        try:
            self.spec = corner_law_spec(self.mode)
        except ConfigError as err:
            raise ConfigError(f"mode = {self.mode!r}: not a registered corner law ({err})") from None
        # A law with live gains takes new impedance gains while it runs (params.RUNTIME_PARAMETERS); for any
        # other law every project parameter is read-only.
        self.config = declare_project_parameters(self, "corner_controller",
                                                 self._on_parameters if self.spec.live_gains else None,
                                                 check_change=self._check_parameters)
        self.recorders, self.observers = declare_outside_readers(self)
        self.rt = RtScheduling(self)
        self._trace = open_trace(topics.node_name_corner(self.corner))  # nodes.trace: off unless asked for
        corner_index(self.corner, self.config.axles)
        self.law = make_corner_law(self.mode, self.corner, self.config)  # behind the output guard
        self._inner = self.law.law  # whose own telemetry attributes the answer reads
        self._period_ns = period_ns(self.config)
        # the samples by step and the sensor watchdog (time.monotonic(): one clock for all processes)
        self._intake = CornerIntake(self._period_ns, self.sensor_timeout_s, self.run_steps)
        self._last_step = -1
        self._answer: tuple[int, int, int, int, bytes] | None = None  # (step, sec, nanosec, sampled step, valve)
        self._delayed = False
        self._pack_valve = command_valve_packer(self.corner)
        self._pack_telemetry = command_telemetry_packer(self.corner, self.spec.mode_code)
        self._telemetry_readers = 0
        self._telemetry_checked_at = -math.inf
        self.valve_pub = self.create_publisher(ValveCommand, topics.corner_valve_current(self.corner), CONTROL_QOS)
        self.telemetry_pub = self.create_publisher(CornerTelemetry, topics.corner_telemetry(self.corner),
                                                   CONTROL_QOS)
        # raw: the samples are read with struct (nodes.wire), not deserialized into message objects
        sensor_qos = NEWEST_SAMPLE_QOS if own.newest_sample_only else CONTROL_READER_QOS
        self.pressure_sub = self.create_subscription(
            ChamberPressures, topics.corner_pressure(self.corner),
            lambda data: self._pressure(*read_sensor_values(data)), sensor_qos, raw=True)
        self.stroke_sub = self.create_subscription(
            StrokeState, topics.corner_stroke(self.corner),
            lambda data: self._stroke(*read_sensor_values(data)), sensor_qos, raw=True)
        self.publisher_guards = [
            PublisherGuard(self, self.pressure_sub, topics.corner_pressure(self.corner), topics.PLANT_NODE),
            PublisherGuard(self, self.stroke_sub, topics.corner_stroke(self.corner), topics.PLANT_NODE)]
        self._completing_sub = self.stroke_sub  # the sensor reader whose sample completed the last step
        self.reference_sub = self.verifier = self._policy = None
        if self.spec.takes_reference:
            reference_topic = topics.corner_stroke_reference(self.corner)
            self.reference_sub = self.create_subscription(
                StrokeReference, reference_topic, lambda data: self._reference(*read_reference_values(data)),
                CONTROL_READER_QOS, raw=True)
            self.publisher_guards.append(PublisherGuard(self, self.reference_sub, reference_topic, topics.MPID_NODE))
            latency = self.config.mpid.reference_latency_steps
            key = key_from_environment()
            if key is not None:
                self.verifier = ReferenceVerifier(key, self.corner, latency_steps=latency)
            # Until a first reference crosses an impaired bus the corner holds the initial one (the timing model).
            # Wall clock, not /clock: simulated time stands still while the plant waits for this answer.
            self._policy = ReferencePolicy(
                latency_steps=latency, period_ns=self._period_ns, reference_timeout_s=self.reference_timeout_s,
                late_reference=own.late_reference, run_steps=self.run_steps,
                central_present=lambda: self.reference_sub.get_publisher_count() > 0,
                link=BusLink(declare_bus_impairment(self, reference_topic), held=initial_reference(0)),
                verifier=self.verifier, clock=time.monotonic, trace=self._trace)
            self.create_timer(0.01, self._check_reference_timeouts, clock=Clock(clock_type=_STEADY))
        self.create_timer(min(0.05, self.sensor_timeout_s / 4.0), self._check_sensor_watchdog,
                          clock=Clock(clock_type=_STEADY))
        # Written by a thread of its own (nodes.common.FileWriter): a write can block for tens of milliseconds.
        self._stats_writer = FileWriter() if self.stats_path else None
        if self.stats_path:  # also every second: a SIGKILLed or hung process still leaves recent totals
            self.create_timer(1.0, self._write_stats, clock=Clock(clock_type=_STEADY))
        # The compiled law's first call (numba's start, ~0.5 s) now, while discovery goes on.
        self.law.warm_up()
        self.get_logger().info(f"corner {self.corner} in {self.mode} mode")

    @property
    def _references(self) -> dict:
        """The accepted references not yet done with, by step (empty without a reference policy)."""
        return self._policy.references if self._policy is not None else {}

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

    def _check_sensor_watchdog(self) -> None:
        if not self._intake.watchdog_trips(time.monotonic(), self._last_step):
            return
        step, sec, nanosec, sampled, _ = self._answer
        # The step already answered, its telemetry with the valve at null: a plant that is alive but waiting
        # ignores it, a valve driver applies it.
        stale = replace(self.law.command(sampled), current_a=0.0, saturated=False, fallback=True,
                        faults=FAULT_STALE_INPUT)
        self.valve_pub.publish(self._pack_valve(step, sec, nanosec, stale))
        self.telemetry_pub.publish(self._pack_telemetry(step, sec, nanosec, stale, stale))
        self.get_logger().warning(f"no sensor sample for {self.sensor_timeout_s} s after step {step}: "
                                  "valve commanded to null (FAULT_STALE_INPUT)")
        if self.stats_path:
            self._write_stats()  # at once: an orchestrator watching a lost plant waits for this

    @property
    def _last_answer(self) -> tuple[int, tuple[int, int], CornerCommand, bytes] | None:
        """(step, stamp, command, valve bytes) of the last answer, or None before the first (tests and logs)."""
        if self._answer is None:
            return None
        step, sec, nanosec, sampled, valve = self._answer
        return step, (sec, nanosec), self.law.command(sampled), valve

    def totals(self) -> dict:
        """What this corner counted over its life: for tests, the fault campaign and the shutdown log."""
        p = self._policy
        return {"corner": self.corner, "mode": self.mode, "last_step": self._last_step,
                "watchdog_trips": self._intake.trips, "watchdog_trip_monotonic_s": self._intake.trip_times,
                "foreign_publisher_detections": sum(g.detections for g in self.publisher_guards),
                "references": dict(self.verifier.counts) if self.verifier is not None else None,
                **(p.totals() if p else ReferencePolicy.NO_TOTALS),
                "reference_writers_named": self._reference_writers_named() if p else None}

    def _reference_writers_named(self) -> bool | None:
        """Every writer of this corner's reference topic is named the central node in this node's graph (a
        newly matched writer is nameless for a while, and the guard holds it for foreign meanwhile). None once
        the node's context is shut down (the final totals)."""
        try:
            infos = self.get_publishers_info_by_topic(topics.corner_stroke_reference(self.corner))
        except Exception:  # noqa: BLE001 - rclpy's RCLError: the context is gone, nothing to ask
            return None
        return bool(infos) and all(i.node_name == topics.MPID_NODE for i in infos)

    def _write_stats(self) -> None:
        # Compact on purpose: json's C encoder makes no reference cycles (with indent, its Python one did).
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
        if self._intake.pressure(step, sec, nanosec, cap, rod, time.monotonic()):
            self.get_logger().info("sensors are back: the law is in control again")
        self._try_answer(step)

    def _stroke(self, step: int, sec: int, nanosec: int, stroke: float, stroke_rate: float) -> None:
        if self._intake.stroke(step, sec, nanosec, stroke, stroke_rate, time.monotonic()):
            self.get_logger().info("sensors are back: the law is in control again")
        self._try_answer(step)

    # message objects (or anything with their fields), as an executor would deliver them: for tests
    def _on_pressure(self, msg) -> None:
        self._pressure(int(msg.step), msg.header.stamp.sec, msg.header.stamp.nanosec, msg.cap_pressure,
                       msg.rod_pressure)

    def _on_stroke(self, msg) -> None:
        self._stroke(int(msg.step), msg.header.stamp.sec, msg.header.stamp.nanosec, msg.stroke, msg.stroke_rate)

    def _on_reference(self, msg: StrokeReference) -> None:
        self._reference(int(msg.step), msg.header.stamp.sec, msg.header.stamp.nanosec, msg.stroke, msg.stroke_rate,
                        msg.stroke_acceleration, int(msg.freshness), bytes(msg.mac))

    def _reference(self, step: int, sec: int, nanosec: int, stroke: float, stroke_rate: float,
                   stroke_acceleration: float, freshness: int, mac: bytes) -> None:
        if self._trace is not None:
            self._trace.add("ref", step)
        policy = self._policy
        verdict = policy.receive(step, stroke, stroke_rate, stroke_acceleration, freshness, mac,
                                 self._intake.newest_sensor_step)
        if verdict != ACCEPTED:
            if verdict != DUPLICATE:
                self.get_logger().warning(f"rejected a {verdict} stroke reference for step {step} "
                                          f"(totals {self.verifier.counts})", throttle_duration_sec=1.0)
            return
        if policy.came_back and self.stats_path:
            self._write_stats()  # at once: an orchestrator holding the plant for a restarted central node waits
        if policy.is_handshake(step):
            self._try_answer(step)  # the opening or the closing handshake (reference_policy)
        if policy.due_later(step):
            self._try_answer(step + policy.latency)  # the step that applies it

    def _check_reference_timeouts(self) -> None:
        policy = self._policy
        for step in policy.timed_out(time.monotonic()):
            if policy.go_silent():
                self.get_logger().warning(f"no stroke reference for step {step} within reference_timeout_s = "
                                          f"{self.reference_timeout_s} s: valve held at null until one arrives")
            self._try_answer(step, give_up_on_reference=True)

    # --- the answer

    def _try_answer(self, step: int, *, give_up_on_reference: bool = False) -> None:
        if step <= self._last_step:
            if step == self._last_step and self._answer is not None:
                self.valve_pub.publish(self._answer[4])  # a re-sent sample: the same answer again
            return
        inputs = self._intake.inputs(step)
        if inputs is None:
            return
        if self._answer is None and not self._readers_matched():
            return  # the plant re-sends the step's sensors while it waits, which retries this
        policy = self._policy
        reference = None
        if policy is not None:
            reference = policy.reference_for(step, give_up_on_reference)
            if reference is WAIT:
                return
        sampled, sec, nanosec, cap, rod, stroke, stroke_rate = inputs  # sampled: the step the stamps say
        law = self.law
        law.update_values(sampled, cap, rod, stroke, stroke_rate, reference)  # a non-finite current: null
        if policy is not None and policy.rejected:
            policy.rejected = False
            law.flag(FAULT_REFERENCE_REJECTED)
        for guard in self.publisher_guards:
            if guard.foreign_publishers():
                law.hold_null(FAULT_FOREIGN_PUBLISHER)
                break
        if not self._delayed and 0.0 <= self.delay_at_s <= step * self._period_ns * 1e-9:
            self._delayed = True  # fault injection: one answer arrives late, past the plant's timeout
            self.get_logger().warning(f"delay fault: holding back the answer to step {step} for {self.delay_s} s")
            if not hold_back(self, self.delay_s):
                return  # stopped while it held the answer back
        valve = self._pack_valve(step, sec, nanosec, law)  # the CDR rclpy would send, from the law by name
        # Before the first answer: the graph is up, and an answer the plant has proves this node runs under its
        # scheduling (the plant's real-time clock starts once every controller answered step 0).
        if not self.rt.done:
            self.rt.apply_once()
        self.valve_pub.publish(valve)
        if self._trace is not None:
            self._trace.add("answer", step)
        if self._telemetry_read():  # nobody reads telemetry without a recorder
            self.telemetry_pub.publish(self._pack_telemetry(step, sec, nanosec, self._inner, law))
        self._last_step = step
        self._answer = (step, sec, nanosec, sampled, valve)
        self._intake.answered(step)  # in real time the sensors may be ahead: later steps stay
        if policy is not None:
            policy.answered(step)

    def _telemetry_read(self) -> bool:
        """Whether someone reads the telemetry: always with recorders (they matched before the first answer);
        else the writer's matched count, asked at most every TELEMETRY_READERS_CHECK_S (a query per step
        cost a few us of a step's ~100)."""
        if self.recorders:
            return True
        now = self._intake.last_sample_at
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
        """Serve this node until shutdown on a :class:`~vehicle_dcc.ros.nodes.waitset.WaitSetLoop` (module
        docstring); an executor spinning the node works too, message by message."""
        loop = WaitSetLoop(self)
        pressure, stroke, references = self.pressure_sub, self.stroke_sub, self.reference_sub
        take_pressure, take_stroke = pressure.handle.take_message, stroke.handle.take_message
        take_reference = references.handle.take_message if references is not None else None
        policy, intake = self._policy, self._intake
        waiting = policy.waiting_since if policy is not None else {}
        # Real time (hold): a reference comes in the slack after the corners answered, the cycle before the one
        # that applies it; taken then, its check (SecOC, 25-40 us) is off the path the next step's sample starts.
        wake_on_references = policy is not None and policy.hold_late
        while not loop.stopped:
            if intake.newest_stroke_step > intake.newest_pressure_step:
                waited = pressure
            elif intake.newest_pressure_step > intake.newest_stroke_step:
                waited = stroke
            else:
                waited = self._completing_sub
            answered = self._last_step
            ready = loop.wait((waited, references) if waiting or wake_on_references else (waited,))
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
