"""plant_sim: the truck and its six (2N) electro-hydraulic actuators as a ROS 2 node.

It integrates the core :class:`vehicle_dcc.model.plant.Plant`, publishes ``/clock``, the body IMU
(``sensor_msgs/Imu`` at the centre of mass) and each corner's pressures and stroke, and applies
the valve currents the corner controllers answer. No controller follows ``/clock``: each takes
the time from its sensor messages' stamps. The orchestrator follows ``/plant/progress``, the same
time a few times per wall second.

Timing modes:

- ``lockstep`` (default): publish step k, wait until every expected corner answered step k, then
  integrate to k+1. Results do not depend on machine speed. A corner that does not answer within
  ``step_timeout_s`` (or whose controller left the graph) is a fault: its valve is held at null
  (0 A: the critically-centred spool blocks both chambers, the actuator holds its stroke) and the
  plant stops waiting for it until it answers again.
- ``realtime``: step every control period on the wall clock with whatever current each corner
  last sent; reports deadline misses and sensor-to-command latency percentiles. A corner that sent
  no answer at all (in time or late) to the last ``lost_after_steps`` steps whose samples went out
  (``step_timeout_s`` of simulated time, in steps) is a fault as in lockstep: its valve is held at
  null, and not waited for, until it answers a step in time again.

While it runs, the run record goes to disk in blocks of RECORD_BLOCK_STEPS steps (``result_path``
+ ``.rows.f64``, ``.commands.f64``, ``.layout.json``), so memory stays flat however long the run and
a killed plant leaves every flushed step readable (``vehicle_dcc.sim.engine.recover_record``). At the
end it writes the run record (``result_path`` + ``.npz``, the core RunRecord, and removes the
blocks) and a JSON summary of faults and timing (``result_path`` + ``.json``), which the
orchestrator turns into the same metrics the in-process engine computes.

Run alone:  plant_sim --ros-args -p scenario:=convex10 -p controller:=hps

Why one module: this is one node, and its lockstep loop, its real-time loop, the logger's flow
control and the sensor fault injection all act on the same per-step state (the step, the answers
still pending, the record rows not yet written). Split into files, they would be mixins reaching
into each other's attributes. The pieces that stand alone already live elsewhere: message packing
in wire.py, the run record in sim/engine.py, the fault specs in reliability/faults.py.
"""
from __future__ import annotations

import json
import math
import sys
import time
from collections import namedtuple
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import rclpy
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import Int64MultiArray
from vehicle_dcc_msgs.msg import ChamberPressures, PlantState, StrokeState, ValveCommand

from ... import topics
from ...errors import ConfigError
from ...model.plant import Plant
from ...model.scenarios import load_scenario
from ...recording import plant_state
from ...recording.completeness import StepLog
from ...reliability.faults import SENSOR_KINDS, parse_faults
from ...signals import FAULT_FOREIGN_PUBLISHER, FAULT_REFERENCE_LOST, CornerCommand, CornerMeasurement
from ...sim.engine import RunRecorder, check_controller
from .common import (CLOCK_QOS, CONTROL_QOS, CONTROL_READER_QOS, PublisherGuard, declare,
                     declare_project_parameters, drain_publishers, period_ns, run_node, step_stamp)
from .convert import imu_bytes, stamp
from .holds import FaultHolds, declare_corner_kills, declare_corner_restarts, declare_hold_steps
from .recording import read_written, step_topics
from .scheduling import RtScheduling
from .trace import open_trace
from .wire import pack_clock, pack_pressures, pack_stroke, read_valve_answer, step_2f_packer

TIMINGS = ("lockstep", "realtime")
STARTUP_RESEND_S = 0.1
GRAPH_CHECK_AFTER_S = 0.05
PROGRESS_PERIOD_S = 0.05  # wall time between two PLANT_PROGRESS samples
# Lockstep with a logger: the plant publishes step k only once the logger has written every step topic up
# to step k - 1 - LOGGER_WINDOW_STEPS (or all that topic carried). Far below the writers' depth of 200.
LOGGER_WINDOW_STEPS = 8
# A waiting plant re-sends the current sensor samples this often: a corner's sensor watchdog (0.5 s) then
# sees a live plant, and a sample a corner missed arrives again. Repeats are answered from cache.
KEEPALIVE_S = 0.2
RECORD_BLOCK_STEPS = 250  # run-record rows held in memory before they go to disk (1 s at 4 ms)
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"  # what the graph says of a writer it has not yet named
FOREIGN_NAME_WAIT_STEPS = 250


def command_from_valve(msg) -> CornerCommand:
    """What the plant learns from a valve message; controller-internal telemetry is not on this link."""
    nan = math.nan
    return CornerCommand(step=int(msg.step), current_a=msg.current, saturated=msg.saturated, fallback=msg.fallback,
                         mode=-1, actuator_force_n=nan, force_error_n=nan, stroke_reference_m=nan,
                         stroke_reference_rate_m_s=nan, sliding_variable=nan, disturbance_estimate=nan,
                         faults=int(msg.faults))


# What the lockstep records of an applied answer: CornerCommand's fields (the recorder and plant_state.pack
# read them by name), as a tuple. Building the frozen dataclass cost about 2.5 us a corner every step.
AppliedCommand = namedtuple("AppliedCommand", [f.name for f in fields(CornerCommand)])
_NAN = math.nan


def applied_command(answer) -> AppliedCommand:
    """:func:`command_from_valve`'s values, for the lockstep's per-step path."""
    return AppliedCommand(answer.step, answer.current, answer.saturated, answer.fallback, -1, _NAN, _NAN, _NAN,
                          _NAN, _NAN, _NAN, answer.faults)


def null_command(step: int) -> CornerCommand:
    """The plant's fallback for a corner that did not answer: valve at null."""
    nan = math.nan
    return CornerCommand(step=step, current_a=0.0, saturated=False, fallback=True, mode=-1, actuator_force_n=nan,
                         force_error_n=nan, stroke_reference_m=nan, stroke_reference_rate_m_s=nan,
                         sliding_variable=nan, disturbance_estimate=nan, faults=0)


class SensorFaults:
    """Applies nan/inf/stale/drop sensor faults to the measurements the plant publishes."""

    def __init__(self, specs, corners: tuple[str, ...]) -> None:
        self.specs = [s for s in specs if s.kind in SENSOR_KINDS]
        self.corners = corners
        self._frozen: dict[str, tuple[CornerMeasurement, int]] = {}

    def apply(self, corner: str, m: CornerMeasurement, time_s: float) -> tuple[CornerMeasurement | None, int]:
        """(measurement to publish or None to drop, step whose stamp it carries)."""
        for spec in self.specs:
            if spec.target != corner or time_s < spec.time_s:
                continue
            if spec.kind == "drop":
                return None, m.step
            if spec.kind == "nan":
                return replace(m, cap_pressure_pa=math.nan), m.step
            if spec.kind == "inf":
                return replace(m, cap_pressure_pa=math.inf), m.step
            if spec.kind == "stale":
                frozen, frozen_step = self._frozen.setdefault(corner, (m, m.step))
                return replace(frozen, step=m.step), frozen_step
        return m, m.step


class PlantSimNode(Node):
    def __init__(self) -> None:
        super().__init__(topics.PLANT_NODE)
        self.config = declare_project_parameters(self, "plant_sim")
        scenario_name = declare(self, "scenario", "convex10", "built-in scenario name or path of a scenario YAML")
        self.controller = check_controller(declare(self, "controller", "hps",
                                                   "hps (passive, no controllers), dcc or mpid"))
        self.timing = declare(self, "timing", "lockstep", "lockstep (deterministic) or realtime (wall clock)")
        self.step_timeout_s = declare(self, "step_timeout_s", 5.0,
                                      "[s] wall time to wait for a corner's answer before its fallback")
        # A recorder is given up only after a long silence: on a loaded machine a starved logger (lowest
        # priority beside busy loops) was seen to go more than step_timeout_s without writing, and giving
        # it up then loses data the run did not need to lose. A killed logger leaves the graph within the
        # DDS lease (about 20 s) or is given up here, whichever comes first.
        self.logger_timeout_s = declare(self, "logger_timeout_s", 30.0,
                                        "[s] wall time a lagging logger may go without progress before the run "
                                        "goes on without it")
        self.startup_timeout_s = declare(self, "startup_timeout_s", 120.0,
                                         "[s] wall time to wait for every controller to answer step 0")
        self.result_path = declare(self, "result_path", "", "write the run record to this path + .npz/.json")
        self.logger_attached = declare(self, "logger_attached", False,
                                       "wait for a recorder on every sensor topic before the first step")
        self.progress_subscribers = declare(self, "progress_subscribers", 0,
                                            f"wait until {topics.PLANT_PROGRESS} has this many subscribers before "
                                            "the first step")
        self.observers = declare(self, "observers", 0,
                                 "readers outside the run (a traffic meter) every plant publisher waits for at start")
        self.rt = RtScheduling(self, sending=True)
        fault_specs = declare(self, "faults", [""], "sensor fault specs KIND:CORNER@TIME (nan, inf, stale, drop)")
        if self.timing not in TIMINGS:
            raise ConfigError(f"timing = {self.timing!r}: one of {', '.join(TIMINGS)}")
        if self.observers < 0:
            raise ConfigError(f"observers = {self.observers!r}: must be >= 0")
        for name in ("step_timeout_s", "startup_timeout_s", "logger_timeout_s"):
            if not getattr(self, name) > 0.0:
                raise ConfigError(f"{name} = {getattr(self, name)!r}: must be > 0")
        # Lockstep: the steps before whose samples the orchestrator carries out a kill (nodes.holds).
        hold_steps = declare_hold_steps(self, self.timing)
        self.holds = FaultHolds(self, hold_steps, timeout_s=self.startup_timeout_s)
        # Per hold step, the corners restarted there: taken back into the lockstep in that hold (nodes.holds).
        self._kills = declare_corner_kills(self, hold_steps, self.config.vehicle.geometry.ids)
        self._restarts = declare_corner_restarts(self, hold_steps, self.config.vehicle.geometry.ids)
        self._rejoining: set[int] = set()  # in such a hold: the restarted corners, and those the plant heard
        self._rejoined: set[int] = set()
        self.scenario = load_scenario(scenario_name)
        suspension = "passive" if self.controller == "hps" else "active"
        self.plant = Plant(self.config, self.scenario, suspension=suspension)
        # Load the compiled kernels now, while the other nodes start, not inside step 0 (seconds).
        scratch = Plant(self.config, self.scenario, suspension=suspension)
        scratch.imu_sample()
        scratch.log_row()
        scratch.advance(np.zeros(len(self.config.vehicle.geometry.ids)))
        self.corners = self.config.vehicle.geometry.ids
        self.sensor_faults = SensorFaults(parse_faults([f for f in fault_specs if f], self.config.axles),
                                          self.corners)
        self.period_ns = period_ns(self.config)
        # Real time: sent steps a corner may leave unanswered before it is lost (its last current is applied
        # meanwhile): step_timeout_s as simulated time, since the clock cannot wait for it. Only steps whose
        # samples went out count: a plant that stalled and skipped steps gave its corners nothing to answer.
        self.lost_after_steps = max(1, math.ceil(round(self.step_timeout_s * 1e9 / self.period_ns, 6)))
        # The record goes to disk block by block (result_path + .rows.f64/.commands.f64/.layout.json): memory
        # stays flat on a long run, and a killed plant leaves its steps readable (engine.recover_record).
        # Without result_path nothing is kept: there is nowhere to write it.
        self.recorder = RunRecorder(self.corners, self.config.simulation.control_period_s, capacity=RECORD_BLOCK_STEPS,
                                    spill_to=self.result_path) if self.result_path else None
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK, CLOCK_QOS)
        # What the orchestrator follows, a few times per wall second instead of every step like /clock.
        self.progress_pub = self.create_publisher(Clock, topics.PLANT_PROGRESS, CLOCK_QOS)
        self._next_progress_wall = 0.0
        self.state_pub = self.create_publisher(PlantState, topics.PLANT_STATE, CONTROL_QOS) \
            if self.logger_attached else None
        # With a logger: what was published per step topic (for the orchestrator's comparison with the bag),
        # and the logger's report of what it wrote (the lockstep's flow control).
        self.step_topics = step_topics(self.config.axles)
        self.published = {t: StepLog() for t in self.step_topics}
        self._logger_newest = [-1] * len(self.step_topics)
        self._logger_in_flow = self.logger_attached
        self._logger_floor = 0
        self._logger_heard = 0.0  # time.monotonic() of the last report that showed progress
        # raw: the report is read with struct (recording.read_written), not deserialized into a message object
        self.logger_sub = self.create_subscription(Int64MultiArray, topics.LOGGER_WRITTEN, self._on_logger_report,
                                                   CLOCK_QOS, raw=True) if self.logger_attached else None
        self._last_sensor_messages: list[tuple[object, object]] = []
        self.longest_logger_wait_s = 0.0
        self.imu_pub = self.create_publisher(Imu, topics.IMU, CONTROL_QOS)
        self.pressure_pubs = [self.create_publisher(ChamberPressures, topics.corner_pressure(c), CONTROL_QOS)
                              for c in self.corners]
        self.stroke_pubs = [self.create_publisher(StrokeState, topics.corner_stroke(c), CONTROL_QOS)
                            for c in self.corners]
        # Each corner's frame id never changes: its two packers are built once (nodes.wire.step_2f_packer).
        self._sensor_packers = [(step_2f_packer(c), step_2f_packer(c)) for c in self.corners]
        self._sensor_topics = [(topics.corner_pressure(c), topics.corner_stroke(c)) for c in self.corners]
        # rclpy's Publisher.publish() only type-checks and enters the handle, about 4 us of Python each time,
        # a third of what sending costs with nobody listening: the per-step samples go straight to the
        # handle's publish_raw (the same call, on this one thread, which alone ever destroys the node).
        self._sensor_raw = [(p.handle.publish_raw, s.handle.publish_raw)
                            for p, s in zip(self.pressure_pubs, self.stroke_pubs)]
        self._clock_readers = self.clock_pub.handle.get_subscription_count
        self._imu_readers = self.imu_pub.handle.get_subscription_count
        # Without sensor faults every corner publishes its own sample of the step: the lean path of _publish_step.
        self._sensor_faults_armed = bool(self.sensor_faults.specs)
        # The step whose log row and commands wait to be recorded until the next step's samples are out.
        self._unrecorded: tuple | None = None
        self.expects_answers = self.controller != "hps"
        self.valve_subs = []
        if self.expects_answers:
            # raw: the answers are read with struct (nodes.wire), not deserialized into message objects
            self.valve_subs = [self.create_subscription(ValveCommand, topics.corner_valve_current(c),
                                                        lambda data, i=i: self._on_valve(i, read_valve_answer(data)),
                                                        CONTROL_READER_QOS, raw=True)
                               for i, c in enumerate(self.corners)]
        self.valve_guards = [PublisherGuard(self, sub, topics.corner_valve_current(c), topics.node_name_corner(c))
                             for sub, c in zip(self.valve_subs, self.corners)]
        self._answers: list = [None] * len(self.corners)  # nodes.wire.ValveAnswer of each corner, this step
        self._answer_wall: list[float] = [math.nan] * len(self.corners)
        self._latest_current = np.zeros(len(self.corners))
        self._lost = [False] * len(self.corners)
        self._silent_steps = [0] * len(self.corners)  # real time: sent steps since each corner's newest answer
        self._foreign_reported = [False] * len(self.corners)
        self._foreign_steps = [0] * len(self.corners)
        self._published_at = 0.0
        # When each corner's last sample of the step went out (time.monotonic()): the start of that corner's own
        # sensor-to-command latency, as against _published_at, when the last corner's had (see write_result).
        self._sample_sent = [math.nan] * len(self.corners)
        self.own_latencies_s: list[float] = []
        self.faults: list[dict] = []
        self.latencies_s: list[float] = []
        self.deadline_misses = 0      # steps that missed their deadline, for either reason below
        self.late_steps = 0           # steps the plant itself began after their deadline
        self.missed_answer_steps = 0  # steps without every corner's answer by the deadline
        self.late_answers = 0
        self.missed_steps: list[int] = []  # which steps missed: a burst at start or spread over the run
        self.clock_start_s = math.nan  # real time: time.monotonic() at which step 1 began (after the handshake)
        # real time: the steps not sent because their period was over before they began (a corner's loss counts
        # only sent steps, so a test can replay the rule from these)
        self.skipped_at: list[int] = []
        # Lockstep: the longest wall time one step waited for its answers, so a run shows how close it
        # came to step_timeout_s (a stalled peer, a loaded machine) even when nothing timed out.
        self.longest_wait_s = 0.0
        self.longest_wait_step: int | None = None
        # Where the wall time and this process's CPU went: start-up (graph wait, step 0) apart from the
        # steady stepping after it, so a benchmark can tell a start-up stall from a slow step.
        self._marks: dict[str, tuple[float, float, int]] = {}
        self._trace = open_trace(topics.PLANT_NODE)  # nodes.trace: off unless VEHICLE_DCC_TRACE_DIR is set

    # -- messages ---------------------------------------------------------------------------------
    def _on_logger_report(self, data: bytes) -> None:
        try:
            newest = read_written(data)
        except ValueError as err:
            self.get_logger().error(f"{topics.LOGGER_WRITTEN}: {err}: ignored", throttle_duration_sec=1.0)
            return
        self._on_logger_written(newest)

    def _on_logger_written(self, newest: list[int]) -> None:
        """The logger's report: the newest step it wrote per step topic (recording.step_topics order)."""
        if len(newest) != len(self.step_topics):
            self.get_logger().error(f"{topics.LOGGER_WRITTEN} reports {len(newest)} topics, expected "
                                    f"{len(self.step_topics)}: ignored", throttle_duration_sec=1.0)
            return
        if newest != self._logger_newest:
            self._logger_heard = time.monotonic()  # it made progress
        self._logger_newest = newest
        if not self._logger_in_flow and self.timing == "lockstep" and self.logger_attached:
            # A restarted logger cannot have what was sent before it came: wait only for steps from here on.
            self._logger_in_flow = True
            self._logger_floor = self.plant.step
            self._fault("recovered", "logger", "reports what it wrote again; back in the flow control from "
                        f"step {self.plant.step} on")

    def _on_valve(self, index: int, msg) -> None:
        """``msg``: the answer as read by nodes.wire.read_valve_answer (the ValveCommand fields)."""
        step = msg.step
        if self._trace is not None:
            self._trace.add("ans", index, step)
        if step == self.plant.step and self._answers[index] is None:
            self._answers[index] = msg
            if self.logger_attached:
                corner = self.corners[index]
                self.published[topics.corner_valve_current(corner)].add(step)
                self.published[topics.corner_telemetry(corner)].add(step)
                # The corner's answer to step k applied the reference of step k - L (the CAN timing,
                # control/mpid.py), so it is that reference the answer proves was published.
                source = step - self.config.mpid.reference_latency_steps
                if self.controller == "mpid" and source >= 0 and not int(msg.faults) & FAULT_REFERENCE_LOST:
                    log = self.published[topics.corner_stroke_reference(corner)]
                    log.add(source)
                    if step == self.plant.total_steps - 1:
                        # The last answer waited for the references of the last L steps too (the corner's
                        # closing handshake), so the central node sent them all.
                        for k in range(source + 1, step + 1):
                            log.add(k)
            self._answer_wall[index] = time.monotonic()
            if self.timing == "realtime" and step > 0:  # step 0 is the start handshake, not timed
                self.latencies_s.append(self._answer_wall[index] - self._published_at)
                self.own_latencies_s.append(self._answer_wall[index] - self._sample_sent[index])
            if self._lost[index]:
                self._lost[index] = False
                self._fault("recovered", self.corners[index], "answered again; its law is back in control")
        elif self._rejoining and index in self._rejoining and step == self.plant.step - 1:
            self._rejoined.add(index)  # a restarted corner answered the samples re-sent in a hold
        elif 0 < step < self.plant.step and self.timing == "realtime":
            self.late_answers += 1
        if self.timing == "realtime":
            self._silent_steps[index] = 0  # alive, even if late
            if math.isfinite(msg.current):
                self._latest_current[index] = msg.current

    def _fault(self, kind: str, where: str, detail: str) -> None:
        entry = {"kind": kind, "where": where, "step": self.plant.step, "time_s": self.plant.time_s,
                 "detail": detail, "wall_monotonic_s": time.monotonic()}
        self.faults.append(entry)
        self.get_logger().warning(f"{kind} at {where}, t = {self.plant.time_s:.3f} s: {detail}")

    def _publish_step(self) -> None:
        k = self.plant.step
        step_t = step_stamp(k, self.period_ns)
        sent = []
        self._last_sensor_messages = []
        # /clock and the IMU go pre-serialized (nodes.wire; as message objects they cost about 70 µs a step
        # for both, even with nobody listening), and only while someone has matched them (the logger, the
        # M-PID node, an outside tool). The matched count is a local query; the IMU sample is a pure read.
        if self._clock_readers():
            self.clock_pub.publish(pack_clock(step_t))
            sent.append(topics.CLOCK)
        if self._imu_readers():
            imu = imu_bytes(self.plant.imu_sample(), self.config.vehicle.gravity_m_s2, step_t)
            self.imu_pub.publish(imu)
            sent.append(topics.IMU)
            if self.controller == "mpid":
                # The keep-alive re-sends the IMU too: the M-PID node reads it best effort, and a lost one
                # is repaired only by a repeat (it answers a repeated IMU with its cached references).
                self._last_sensor_messages.append((self.imu_pub, imu))
        if not self._sensor_faults_armed:
            self._publish_sensors(k, step_t, sent)
        else:
            self._publish_faulted_sensors(k, step_t, sent)
        if self.logger_attached:
            for topic in sent:
                self.published[topic].add(k)
        self._published_at = time.monotonic()

    def _publish_sensors(self, k: int, step_t: tuple[int, int], sent: list[str]) -> None:
        """Every corner's pressure and stroke sample of step k, packed from the plant's signal row."""
        sec, nanosec = step_t
        messages = self._last_sensor_messages
        sample_sent, now = self._sample_sent, time.monotonic
        for i, cap, rod, stroke, rate in zip(range(len(self.corners)), *self.plant.sensor_lists()):
            pack_pressures_i, pack_stroke_i = self._sensor_packers[i]
            pressures = pack_pressures_i(k, sec, nanosec, cap, rod)
            stroke_bytes = pack_stroke_i(k, sec, nanosec, stroke, rate)
            send_pressures, send_stroke = self._sensor_raw[i]
            send_pressures(pressures)
            send_stroke(stroke_bytes)
            sample_sent[i] = now()
            messages.append((self.pressure_pubs[i], pressures))
            messages.append((self.stroke_pubs[i], stroke_bytes))
        if self.logger_attached:
            for pair in self._sensor_topics:
                sent += pair

    def _publish_faulted_sensors(self, k: int, step_t: tuple[int, int], sent: list[str]) -> None:
        """The same with sensor faults armed: each corner's sample through SensorFaults (dropped, frozen ...)."""
        for i, (corner, m) in enumerate(zip(self.corners, self.plant.corner_measurements())):
            published, sample_step_index = self.sensor_faults.apply(corner, m, self.plant.time_s)
            if published is None:
                continue
            sample_t = step_t if sample_step_index == k else step_stamp(sample_step_index, self.period_ns)
            # pre-serialized (nodes.wire): the same CDR rclpy would send, without building message objects
            pressures = pack_pressures(published.step, sample_t, corner, published.cap_pressure_pa,
                                       published.rod_pressure_pa)
            stroke = pack_stroke(published.step, sample_t, corner, published.stroke_m, published.stroke_rate_m_s)
            self.pressure_pubs[i].publish(pressures)
            self.stroke_pubs[i].publish(stroke)
            self._sample_sent[i] = time.monotonic()
            self._last_sensor_messages += [(self.pressure_pubs[i], pressures), (self.stroke_pubs[i], stroke)]
            sent += self._sensor_topics[i]

    def _resend_sensors(self) -> None:
        """Keep-alive of a waiting plant: the last sensor samples again (corners answer them from cache)."""
        for pub, msg in self._last_sensor_messages:
            pub.publish(msg)

    # -- lockstep ---------------------------------------------------------------------------------
    def _pending(self) -> list[int]:
        return [i for i, a in enumerate(self._answers) if a is None and not self._lost[i]]

    def wait_for_graph(self, executor) -> None:
        """Block until every subscriber and publisher this run needs is matched (no sleeping)."""
        deadline = time.monotonic() + self.startup_timeout_s
        while rclpy.ok():
            recorder = (1 if self.logger_attached else 0) + self.observers
            sensor_readers = (1 if self.expects_answers else 0) + recorder
            imu_readers = (1 if self.controller == "mpid" else 0) + recorder
            sensors_matched = all(p.get_subscription_count() >= sensor_readers
                                  for p in self.pressure_pubs + self.stroke_pubs)
            valves_matched = all(s.get_publisher_count() > 0 for s in self.valve_subs)
            imu_matched = self.imu_pub.get_subscription_count() >= imu_readers
            clock_matched = self.clock_pub.get_subscription_count() >= recorder
            progress_matched = self.progress_pub.get_subscription_count() >= self.progress_subscribers
            state_matched = self.state_pub is None or self.state_pub.get_subscription_count() >= 1
            logger_matched = self.logger_sub is None or self.logger_sub.get_publisher_count() >= 1
            if sensors_matched and valves_matched and imu_matched and clock_matched and progress_matched and \
                    state_matched and logger_matched and self.holds.matched():
                return
            if time.monotonic() > deadline:
                raise ConfigError(f"startup_timeout_s = {self.startup_timeout_s}: the graph did not complete "
                                  "(a controller is missing)")
            executor.spin_once(timeout_sec=0.05)

    def _run_first_step(self, executor) -> None:
        """Step 0 is re-sent until every controller answered: a matched count on our side does not
        prove the controllers' writers have matched ours, so early answers may be lost."""
        deadline = time.monotonic() + self.startup_timeout_s
        next_send = 0.0
        while rclpy.ok() and self._pending():
            now = time.monotonic()
            if now >= next_send:
                self._publish_step()
                next_send = now + STARTUP_RESEND_S
            if now > deadline:
                raise ConfigError(f"startup_timeout_s = {self.startup_timeout_s}: corners "
                                  f"{[self.corners[i] for i in self._pending()]} never answered step 0")
            executor.spin_once(timeout_sec=0.01)

    def _collect_answers(self, executor) -> None:
        # One clock read per pass and no list of the pending corners while every corner is still in the
        # loop (None in answers): this loop runs once per answer, six or more times a step.
        started = time.monotonic()
        deadline = started + self.step_timeout_s
        next_keepalive = started + KEEPALIVE_S
        graph_check_at = started + GRAPH_CHECK_AFTER_S
        graph_checked = False
        answers = self._answers
        spin_once = executor.spin_once
        while rclpy.ok():
            if None not in answers or not self._pending():
                self._note_wait(time.monotonic() - started)
                return
            now = time.monotonic()
            if now >= next_keepalive:
                self._resend_sensors()
                next_keepalive = now + KEEPALIVE_S
            # Graph queries cost more than a whole step, so ask only once an answer is overdue.
            if not graph_checked and now > graph_check_at:
                graph_checked = True
                for i in self._pending():
                    if self.valve_subs[i].get_publisher_count() == 0:
                        self._lost[i] = True
                        self._fault("corner_lost", self.corners[i],
                                    "its controller left the graph; valve held at null")
            remaining = deadline - now
            if remaining <= 0.0:
                for i in self._pending():
                    self._lost[i] = True
                    self._fault("timeout", self.corners[i],
                                f"no answer within step_timeout_s = {self.step_timeout_s} s; valve held at null")
                self._note_wait(time.monotonic() - started)
                return
            spin_once(timeout_sec=min(remaining, 0.05))

    def _logger_lagging(self, *, final: bool) -> list[str]:
        """Step topics the logger has not written far enough: before step k every step up to
        k - 1 - LOGGER_WINDOW_STEPS (at the end: every step) of what each topic carried."""
        horizon = self.plant.step - 1 - LOGGER_WINDOW_STEPS
        lagging = []
        for topic, written in zip(self.step_topics, self._logger_newest):
            newest = self.published[topic].newest
            if topic.endswith("/telemetry") and not final:
                newest -= 1  # a corner sends its telemetry just after the valve answer the plant has seen
            need = newest if final else min(newest, horizon)
            if need >= self._logger_floor and written < need:
                lagging.append(topic)
        return lagging

    def _wait_for_logger(self, executor, *, final: bool = False) -> None:
        """Lockstep flow control: hold the next step (or the end) until the logger has written enough.

        A logger that left the graph or showed no progress for logger_timeout_s is a fault: the plant stops
        waiting for it (the orchestrator then reports the bag's gaps) until it reports again. A logger
        that keeps writing, however slowly, is waited for: it is slow, not lost. (Progress, not mere
        reports: a restarted logger reports, but never gets what was sent before it came.)"""
        if not self._logger_in_flow or not self._logger_lagging(final=final):
            return
        started = time.monotonic()
        deadline = started + self.logger_timeout_s
        next_keepalive = started + KEEPALIVE_S
        graph_checked = False
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.01)
            lagging = self._logger_lagging(final=final)
            now = time.monotonic()
            if not lagging:
                self.longest_logger_wait_s = max(self.longest_logger_wait_s, now - started)
                return
            if not graph_checked and now - started > GRAPH_CHECK_AFTER_S:
                graph_checked = True
                if self.logger_sub.get_publisher_count() == 0:
                    self._logger_in_flow = False
                    self._fault("logger_lost", "logger", "the logger left the graph; the run goes on without "
                                "waiting for it, and its bag will lack steps")
                    return
            if now >= max(deadline, self._logger_heard + self.logger_timeout_s):
                self._logger_in_flow = False
                self._fault("logger_timeout", "logger",
                            f"no progress for logger_timeout_s = {self.logger_timeout_s} s while "
                            f"{', '.join(lagging[:3])}{' ...' if len(lagging) > 3 else ''} lagged; the run goes on "
                            "without waiting for it")
                return
            if now >= next_keepalive and not final:
                self._resend_sensors()
                next_keepalive = now + KEEPALIVE_S

    def _note_wait(self, waited_s: float) -> None:
        if waited_s > self.longest_wait_s:
            self.longest_wait_s, self.longest_wait_step = waited_s, self.plant.step

    def _commands_of_step(self) -> list[CornerCommand]:
        commands = []
        for i, answer in enumerate(self._answers):
            foreign = self.valve_guards[i].foreign_publishers()
            if foreign:
                # The valve is held at null at once; the report waits (a few steps at most) until the graph
                # has resolved the intruder's name, which a freshly matched writer lacks.
                self._foreign_steps[i] += 1
                named = any(UNKNOWN_NODE_NAME not in f for f in foreign)
                if not self._foreign_reported[i] and (named or self._foreign_steps[i] > FOREIGN_NAME_WAIT_STEPS):
                    self._fault("foreign_publisher", self.corners[i],
                                f"{', '.join(foreign)} also publish its valve current; valve held at null")
                    self._foreign_reported[i] = True
                commands.append(replace(null_command(self.plant.step), faults=FAULT_FOREIGN_PUBLISHER))
                continue
            self._foreign_reported[i] = False
            self._foreign_steps[i] = 0
            commands.append(applied_command(answer) if answer is not None else null_command(self.plant.step))
        return commands

    def _mark(self, name: str) -> None:
        """Note (wall, CPU, step) at a phase boundary of the run (see timing_summary)."""
        self._marks[name] = (time.monotonic(), time.process_time(), self.plant.step)

    def timing_summary(self) -> dict:
        """Wall and CPU time of the run's phases: the graph wait, step 0 (re-sent until every controller
        answered), and the steady stepping from step 1 to the end."""
        m = self._marks
        out: dict = {}
        if "start" in m and "graph" in m:
            out["graph_wait_s"] = m["graph"][0] - m["start"][0]
        if "graph" in m and "step1" in m:
            out["first_step_s"] = m["step1"][0] - m["graph"][0]
        if "step1" in m and "end" in m:
            steps = m["end"][2] - m["step1"][2]
            out["steady_steps"] = steps
            out["steady_wall_s"] = m["end"][0] - m["step1"][0]
            out["steady_cpu_per_step_s"] = (m["end"][1] - m["step1"][1]) / steps if steps else None
        if "end" in m and "logger_done" in m:
            out["final_logger_wait_s"] = m["logger_done"][0] - m["end"][0]
        if "logger_done" in m and "acked" in m:
            out["final_ack_wait_s"] = m["acked"][0] - m["logger_done"][0]
        if "start" in m and "end" in m:
            out["cpu_s"] = m["end"][1] - m["start"][1]
        return out

    def run_lockstep(self, executor) -> None:
        executor.add_node(self)
        self.wait_for_graph(executor)
        self.rt.apply_once()  # the graph is up (rt_sched: never at start)
        self._mark("graph")
        first = True
        # The critical path of a step runs from the last answer of step k to the samples of step k + 1:
        # on it only what the next samples need (the commands, the integration). Step k's record (and
        # /plant/state) waits in _unrecorded until step k + 1's samples are out, and is then written while
        # the corners compute; so does the progress report.
        while rclpy.ok() and not self.plant.finished:
            if self.plant.step == self.holds.next_step:
                self._hold_for_faults(executor)
            if self.expects_answers:
                if first:
                    self._run_first_step(executor)
                    first = False
                else:
                    self._wait_for_logger(executor)
                    self._publish_step()
                    self._record_unrecorded()
                    self._report_progress()
                    self._collect_answers(executor)
                commands = self._commands_of_step()
                currents = np.array([c.current_a for c in commands])
            else:
                self._wait_for_logger(executor)
                self._publish_step()
                self._record_unrecorded()
                self._report_progress()
                executor.spin_once(timeout_sec=0.0)
                commands = None
                currents = np.zeros(len(self.corners))
            self._keep_unrecorded(commands)
            self._answers = [None] * len(self.corners)
            self.plant.advance(currents)
            if self.plant.step == 1:
                self._mark("step1")
        self._record_unrecorded()
        self._report_progress()
        self._mark("end")
        self._wait_for_logger(executor, final=True)
        self._mark("logger_done")
        if self.observers:
            self._wait_for_acks()
        self._mark("acked")

    def _hold_for_faults(self, executor) -> None:
        """Before step k's samples: hold until the orchestrator has carried out the process faults of step k
        (nodes.holds). Step k - 1's row is recorded first, so a plant killed here has it on disk."""
        self._record_unrecorded()
        step = self.plant.step
        self.holds.hold(step, executor, keepalive=self._resend_sensors, keepalive_s=KEEPALIVE_S,
                        announce=lambda: self.progress_pub.publish(
                            Clock(clock=stamp(step_stamp(step, self.period_ns)))))
        for i in self._kills.get(step, ()):
            if not self._lost[i]:
                self._lost[i] = True
                self._fault("corner_lost", self.corners[i], f"its controller was killed in the hold before step {step} "
                            "(the orchestrator's word); valve held at null")
        if step in self._restarts:
            self._take_back_restarted(executor, step)

    def _take_back_restarted(self, executor, step: int) -> None:
        """In the hold before ``step``, once the orchestrator said the restarts are done: wait until this plant
        has itself heard each corner restarted there answer the re-sent samples of step - 1, and take it back
        into the lockstep (no longer lost), so step's answer is waited for like every other corner's. The
        orchestrator saw such an answer on its own reader before it said so; this reader may match the new
        writer a little later, which the keep-alive covers. The hold also lasts until this node's graph names
        the new writer: a nameless one is held for foreign (its valve at null, FAULT_FOREIGN_PUBLISHER) by the
        valve guard, and it is that for a moment after its first sample has come. A corner not heard (or
        named) within the hold's bound stays as it is, reported, and the run goes on."""
        waiting = set(self._restarts[step])
        self._rejoining, self._rejoined = waiting, set()
        started = time.monotonic()
        next_keepalive = started

        def pending() -> list[int]:
            return sorted(i for i in waiting if i not in self._rejoined or self.valve_guards[i].foreign_publishers())

        try:
            while rclpy.ok() and pending():
                now = time.monotonic()
                if now - started > self.holds.timeout_s:
                    for i in pending():
                        self._fault("restart_unanswered", self.corners[i],
                                    f"its restarted controller did not answer, or was not named in the graph, in the "
                                    f"hold before step {step} within {self.holds.timeout_s} s")
                    break
                if now >= next_keepalive:
                    self._resend_sensors()
                    next_keepalive = now + KEEPALIVE_S
                executor.spin_once(timeout_sec=0.05)
            for i in sorted(self._rejoined):
                if self._lost[i]:
                    self._lost[i] = False
                    self._fault("recovered", self.corners[i], f"its restarted controller answered in the hold before "
                                f"step {step}; its law is back in control from that step")
        finally:
            self._rejoining, self._rejoined = set(), set()

    def _wait_for_acks(self) -> None:
        """Before the plant leaves: every reliable reader acknowledged every sample it was sent.

        Only with observers (a traffic meter): nothing else needs it, and it is dear. A reliable reader
        acknowledges on the writer's periodic heartbeat (Fast DDS: every 3 s), so this wait took 1.9–2.3 s
        at the end of every run, a tenth of a 20 s run's wall time. The controllers' readers are best
        effort (nothing to acknowledge; their answers to the last step prove they had it), and the
        logger has reported every step written (the final flow-control wait) before this point.
        Bounded by step_timeout_s (nodes.common.drain_publishers says why a lost sample needs it)."""
        publishers = [self.clock_pub, self.imu_pub, *self.pressure_pubs, *self.stroke_pubs]
        if self.state_pub is not None:
            publishers.append(self.state_pub)
        drain_publishers(self, publishers, self.observers, timeout_s=self.step_timeout_s)

    def _report_progress(self) -> None:
        """The plant's simulated time on PLANT_PROGRESS: at step 1 (every controller answered step 0),
        then at most every PROGRESS_PERIOD_S of wall time, and at the last step."""
        now = time.monotonic()
        if now < self._next_progress_wall and self.plant.step != 1 and not self.plant.finished:
            return
        self._next_progress_wall = now + PROGRESS_PERIOD_S
        self.progress_pub.publish(Clock(clock=stamp(step_stamp(self.plant.step, self.period_ns))))

    # -- real time --------------------------------------------------------------------------------
    def run_realtime(self, executor) -> None:
        """Step every control period of wall time with the last current each corner sent.

        The clock starts only after a handshake: step 0 runs as in lockstep, re-sent until every controller
        answered it. A controller applies its real-time scheduling just before its first answer
        (nodes.scheduling.RtScheduling), and a servo corner's first answer waits for the central node's first
        references, so when step 0 is answered every node of the loop has matched its readers and writers,
        frozen its start-up garbage and runs under its scheduling. Without it the clock started at the graph
        wait, and the first 150-340 ms of samples queued up behind corners still at ordinary priority and
        still waiting for their writers to match: 30-180 missed deadlines in the first second of every run
        (docs/graph.md, "Real time"). Step 0 is therefore no deadline of its own, and it gives no latency."""
        executor.add_node(self)
        self.wait_for_graph(executor)
        self.rt.apply_once()  # the graph is up (rt_sched: never at start)
        self._mark("graph")
        period = self.config.simulation.control_period_s
        start = math.nan  # the clock, set once step 0 is done: step k >= 1 begins at start + k * period
        while rclpy.ok() and not self.plant.finished:
            if self.plant.step == 0:
                if self.expects_answers:
                    self._run_first_step(executor)
                else:
                    self._publish_step()
                step_deadline, started_late = math.inf, False
            else:
                step_deadline = start + (self.plant.step + 1) * period
                started_late = time.monotonic() > step_deadline
                self.late_steps += started_late
                # A step whose whole period has passed before it began (the plant was held up: the hypervisor
                # stalls a virtual CPU for up to 11 ms here) is not sent: the truck moves on through it with the
                # currents it has, as it would with a controller that missed the cycle, and the run is back on
                # its clock at the first period not yet over. Sending it anyway made every later step late too
                # while the graph caught up, and a graph that needs most of the machine never caught up: a
                # 6-axle run at load 37 missed every step for its last 26 s.
                if self._trace is not None:
                    self._trace.add("begin", self.plant.step, started_late)
                if started_late:
                    self.skipped_at.append(self.plant.step)
                else:
                    # Above the corners while the samples go out (rt_sched.PLANT_SENDING_PRIORITY), back below
                    # them once they are out: the corners the samples woke then take the CPU from here.
                    self.rt.raise_for_sending()
                    self._publish_step()
                    if self._trace is not None:
                        self._trace.add("sent", self.plant.step)
                    self.rt.lower_after_sending()
            sent = not started_late
            while rclpy.ok() and self.plant.step > 0 and not started_late:
                remaining = step_deadline - time.monotonic()
                if remaining <= 0.0 or (self.expects_answers and not self._pending()):
                    break
                executor.spin_once(timeout_sec=remaining)
            if self.expects_answers:
                if sent:
                    self._lose_silent_corners()
                # a lost corner is not waited for (_pending), and its missing answer is no deadline miss
                missed = bool(self._pending()) and self.plant.step > 0
                self.missed_answer_steps += missed
                started_late = started_late or missed
                currents = np.where(self._lost, 0.0, self._latest_current)
                commands = [command_from_valve(a) if a is not None else
                            null_command(self.plant.step) if self._lost[i] else
                            replace(null_command(self.plant.step), current_a=float(currents[i]), fallback=False)
                            for i, a in enumerate(self._answers)]
                self._record(commands)
            else:
                self._record(None)
                currents = np.zeros(len(self.corners))
            self.deadline_misses += started_late
            if self._trace is not None and self.plant.step > 0:
                self._trace.add("end", self.plant.step, started_late)
            if started_late:
                self.missed_steps.append(self.plant.step)
            self._answers = [None] * len(self.corners)
            while self.plant.step > 0 and time.monotonic() < step_deadline:
                executor.spin_once(timeout_sec=max(0.0, step_deadline - time.monotonic()))
            self.plant.advance(currents)
            if self.plant.step == 1:
                start = time.monotonic() - period
                self.clock_start_s = start + period
                self._mark("step1")
            self._report_progress()
        self._mark("end")
        # Real time does not wait for the logger while it runs, only for its last messages at the end.
        self._wait_for_logger(executor, final=True)
        if self.observers:
            self._wait_for_acks()

    def _lose_silent_corners(self) -> None:
        """Real time, after a step whose samples went out: a corner that has answered none of the last
        lost_after_steps such steps (late answers count as answers) is lost, as a lockstep corner is after
        step_timeout_s: its valve at null, with fallback, until it answers a step in time again (_on_valve
        reports it recovered)."""
        for i, answer in enumerate(self._answers):
            if answer is not None or self._lost[i]:
                continue
            self._silent_steps[i] += 1
            if self._silent_steps[i] >= self.lost_after_steps:
                self._lost[i] = True
                self._fault("timeout", self.corners[i],
                            f"no answer to {self.lost_after_steps} steps sent (step_timeout_s = "
                            f"{self.step_timeout_s} s of simulated time); valve held at null")

    def _record(self, commands: list[CornerCommand] | None) -> None:
        """Keep step k's log row and applied commands; with a recorder attached, publish them too."""
        self._keep_unrecorded(commands)
        self._record_unrecorded()

    def _keep_unrecorded(self, commands) -> None:
        """Step k's log row and applied commands, held for :meth:`_record_unrecorded` (a copy of the signal
        row: the plant moves on to k + 1 before they are written)."""
        self._unrecorded = (self.plant.step, self.plant.log_vector().copy(), commands)

    def _record_unrecorded(self) -> None:
        """Write the held step: into the run record (the in-process engine's add_vector path, so both
        engines fill the record alike) and, with a recorder, as /plant/state."""
        if self._unrecorded is None:
            return
        k, vector, commands = self._unrecorded
        self._unrecorded = None
        if self.recorder is not None:
            self.recorder.add_vector(vector, self.plant.row_layout, commands)
        if self.state_pub is not None:
            # the log_row() of step k, read from its copied row vector (the same float64 values)
            row = {key: vector[offset] if width == 0 else vector[offset:offset + width]
                   for key, offset, width in self.plant.row_layout}
            # packed bytes (vehicle_dcc.recording.plant_state): about 14 us a step against about 80 us for the object
            self.state_pub.publish(plant_state.pack(k, step_stamp(k, self.period_ns), row, commands, self.corners))
            self.published[topics.PLANT_STATE].add(k)

    def run(self, executor) -> None:
        started = time.monotonic()
        self._mark("start")
        try:
            if self.timing == "lockstep":
                self.run_lockstep(executor)
            else:
                self.run_realtime(executor)
        finally:
            self.wall_time_s = time.monotonic() - started
            self.write_result()
            if self._trace is not None:
                self._trace.close()

    def write_result(self) -> None:
        if self._unrecorded is not None and self.recorder is not None:
            # a run cut short (an error inside a step): its last integrated step still belongs to the record
            self.recorder.add_vector(self._unrecorded[1], self.plant.row_layout, self._unrecorded[2])
            self._unrecorded = None
        if self.recorder is None or len(self.recorder) == 0:
            return
        path = Path(self.result_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.recorder.finish().save_npz(path.with_suffix(".npz"))
        self.recorder.discard_spill()
        lat = np.array(self.latencies_s) if self.latencies_s else np.array([math.nan])
        own = np.array(self.own_latencies_s) if self.own_latencies_s else np.array([math.nan])
        summary = {
            "steps": len(self.recorder),
            "completed": self.plant.finished,
            "wall_time_s": self.wall_time_s,
            "timing": self.timing,
            "phases": self.timing_summary(),
            "faults": self.faults,
            "lockstep": None if self.timing != "lockstep" else {
                "step_timeout_s": self.step_timeout_s,
                "longest_answer_wait_s": self.longest_wait_s,
                "longest_answer_wait_step": self.longest_wait_step,
                "longest_logger_wait_s": self.longest_logger_wait_s,
                # the holds for process faults (nodes.holds): wall time inside the steady phase, not stepping
                "fault_holds": self.holds.held,
            },
            # per step topic, the steps the plant knows were published (its own, and each corner's answers)
            # under the fully qualified names, as the bag holds them (the node's namespace resolved)
            "published": {self.resolve_topic_name(t): log.runs for t, log in self.published.items() if log.runs}
            if self.logger_attached
            else None,
            "realtime": None if self.timing != "realtime" else {
                "deadline_misses": self.deadline_misses,
                "late_steps": self.late_steps,
                "missed_answer_steps": self.missed_answer_steps,
                "late_answers": self.late_answers,
                "clock_start_monotonic_s": self.clock_start_s,
                "skipped_steps": len(self.skipped_at),
                "skipped_at_steps": self.skipped_at,
                "missed_steps": self.missed_steps,
                "lost_after_steps": self.lost_after_steps,
                # misses per second of simulated time (250 steps): where in the run they fell
                "misses_per_second": np.bincount(
                    np.array(self.missed_steps, dtype=np.int64) // max(1, round(1e9 / self.period_ns)),
                    minlength=math.ceil(len(self.recorder) * self.period_ns / 1e9)).tolist(),
                "latency_s": {f"p{q}": float(np.nanpercentile(lat, q)) for q in (50, 90, 99, 100)},
                # The same answers timed from when their own corner's samples went out, not from when the last
                # corner's had: with the plant above the corners (rt_sched) it sends every sample first and the
                # corners compute after, which latency_s counts from the end of the sending; with the corners
                # above it they computed while it sent, which latency_s did not count. Both are reported.
                "latency_from_own_sample_s": {f"p{q}": float(np.nanpercentile(own, q)) for q in (50, 90, 99, 100)},
            },
        }
        path.with_suffix(".json").write_text(json.dumps(summary, indent=2))


def main(args: list[str] | None = None) -> int:
    return run_node(PlantSimNode, args=args, loop=lambda node, executor: node.run(executor))


if __name__ == "__main__":
    sys.exit(main())
