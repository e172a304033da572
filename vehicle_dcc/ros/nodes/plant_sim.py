"""plant_sim: the truck and its six (2N) electro-hydraulic actuators as a ROS 2 node.

It integrates the core :class:`vehicle_dcc.model.plant.Plant`, publishes ``/clock``, the body IMU, each
corner's pressures and stroke and ``/plant/progress`` (the orchestrator's clock), and applies the valve
currents the corners answer, in lockstep (step k advances once every expected corner answered it or timed
out) or in real time (a step every control period of wall time). This module is the shell: parameters,
publishers and subscriptions, message translation, and one step routine (:meth:`PlantSimNode._run_steps`)
calling into the plain protocol objects of :mod:`vehicle_dcc.ros.protocol` (docs/node-protocols.md). The
run record goes to disk in blocks (``sim.engine.recover_record``), at the end to ``result_path`` + ``.npz``
beside the run summary (``.json``).

Run alone:  plant_sim --ros-args -p scenario:=convex10 -p controller:=hps
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import Int64MultiArray
from vehicle_dcc_msgs.msg import ChamberPressures, PlantState, StrokeState, ValveCommand

from ... import architectures, topics
from ...errors import ConfigError
from ...model.plant import Plant
from ...model.scenarios import load_scenario
from ...recording import plant_state
from ...reliability.faults import parse_faults
from ...sim.engine import RunRecorder, check_controller
from ..protocol.accounting import PublishedSteps
from ..protocol.answers import ACCEPTED, RECOVERED, AnswerTable, Rejoin
from ..protocol.intruders import IntruderGuard
from ..protocol.lockstep import KEEPALIVE_S, Handshake, LockstepTiming
from ..protocol.logger_pacing import LOGGER_WINDOW_STEPS, LoggerPacing  # noqa: F401 - the tests read it here
from ..protocol.realtime_clock import RealtimeClock, lost_after_steps
from ..protocol.run_summary import PhaseMarks, plant_summary
from ..protocol.sensor_faults import SensorFaults
from ..protocol.timing import CHECK_GRAPH, DEPARTED, LOSE, OVER, PUBLISH, RESEND, TIMED_OUT
from .common import (CLOCK_QOS, CONTROL_QOS, CONTROL_READER_QOS, PublisherGuard, declare_node_parameters,
                     declare_project_parameters, drain_publishers, period_ns, run_node, step_stamp)
from .convert import imu_bytes, stamp
from .holds import FaultHolds, declare_corner_kills, declare_corner_restarts, declare_hold_steps
from .recording import read_written, step_topics
from .scheduling import RtScheduling
from .trace import open_trace
from .wire import pack_clock, pack_pressures, pack_stroke, read_valve_answer, step_2f_packer

PROGRESS_PERIOD_S = 0.05  # wall time between two PLANT_PROGRESS samples
RECORD_BLOCK_STEPS = 250  # run-record rows held in memory before they go to disk (1 s at 4 ms)


class PlantSimNode(Node):
    def __init__(self) -> None:
        super().__init__(topics.PLANT_NODE)
        self.config = declare_project_parameters(self, "plant_sim")
        # the node's own parameters (params.NODE_LOCAL_PARAMETERS["plant_sim"]: type, unit, range, checked there)
        own = self.params = declare_node_parameters(self, "plant_sim")
        self.controller = check_controller(own.controller)
        self.architecture = architectures.architecture(self.controller)   # what the name runs where
        self.timing, self.step_timeout_s, self.startup_timeout_s = own.timing, own.step_timeout_s, own.startup_timeout_s
        self.result_path, self.logger_attached, self.observers = own.result_path, own.logger_attached, own.observers
        self.logger_timeout_s = own.logger_timeout_s  # long (30 s): a starved logger may not write for seconds
        self.rt = RtScheduling(self, sending=True)
        # Lockstep: the steps to hold at for process faults, and the corners killed or restarted there (nodes.holds)
        hold_steps = declare_hold_steps(self, self.timing)
        self.holds = FaultHolds(self, hold_steps, timeout_s=self.startup_timeout_s)
        self._kills = declare_corner_kills(self, hold_steps, self.config.vehicle.geometry.ids)
        self._restarts = declare_corner_restarts(self, hold_steps, self.config.vehicle.geometry.ids)
        self.scenario = load_scenario(own.scenario)
        suspension = self.architecture.suspension
        self.plant = Plant(self.config, self.scenario, suspension=suspension)
        self.corners = corners = self.config.vehicle.geometry.ids
        # Load the compiled kernels now, while the other nodes start, not inside step 0 (seconds).
        scratch = Plant(self.config, self.scenario, suspension=suspension)
        scratch.imu_sample()
        scratch.log_row()
        scratch.advance(np.zeros(len(corners)))
        self.sensor_faults = SensorFaults(parse_faults([f for f in own.faults if f], self.config.axles), corners)
        self.period_ns = period_ns(self.config)
        realtime = self.timing == "realtime"
        self.lost_after_steps = lost_after_steps(self.step_timeout_s, self.period_ns)
        self.answers = AnswerTable(len(corners), realtime=realtime, lost_after_steps=self.lost_after_steps)
        self.recorder = RunRecorder(corners, self.config.simulation.control_period_s, capacity=RECORD_BLOCK_STEPS,
                                    spill_to=self.result_path) if self.result_path else None
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK, CLOCK_QOS)
        self.progress_pub = self.create_publisher(Clock, topics.PLANT_PROGRESS, CLOCK_QOS)
        self._next_progress_wall = 0.0
        self.state_pub = self.create_publisher(PlantState, topics.PLANT_STATE, CONTROL_QOS) \
            if self.logger_attached else None
        # With a logger: what went out per step topic (for the bag's check), and the logger's pacing.
        self.step_topics = step_topics(self.config.axles)
        latency = self.config.mpid.reference_latency_steps if self.architecture.centralized else None
        self.published = PublishedSteps(self.step_topics, corners, total_steps=self.plant.total_steps,
                                        references_latency=latency)
        self._state_log = self.published.logs.get(topics.PLANT_STATE)
        self.logger = LoggerPacing(self.step_topics, [self.published.logs[t] for t in self.step_topics],
                                   attached=self.logger_attached, lockstep=not realtime, timeout_s=own.logger_timeout_s)
        # raw (here and for the valves): read with struct (recording.read_written, nodes.wire), no message objects
        self.logger_sub = self.create_subscription(Int64MultiArray, topics.LOGGER_WRITTEN, self._on_logger_report,
                                                   CLOCK_QOS, raw=True) if self.logger_attached else None
        self._last_sensor_messages: list[tuple[object, object]] = []
        self.imu_pub = self.create_publisher(Imu, topics.IMU, CONTROL_QOS)
        self.pressure_pubs = [self.create_publisher(ChamberPressures, topics.corner_pressure(c), CONTROL_QOS)
                              for c in corners]
        self.stroke_pubs = [self.create_publisher(StrokeState, topics.corner_stroke(c), CONTROL_QOS) for c in corners]
        # Each corner's frame id never changes: its two packers are built once (nodes.wire.step_2f_packer).
        self._sensor_packers = [(step_2f_packer(c), step_2f_packer(c)) for c in corners]
        self._sensor_topics = [(topics.corner_pressure(c), topics.corner_stroke(c)) for c in corners]
        # Publisher.publish() only type-checks and enters the handle (about 4 us of Python): the per-step samples
        # go straight to the handle's publish_raw (on this one thread, which alone ever destroys the node).
        self._sensor_raw = [(p.handle.publish_raw, s.handle.publish_raw)
                            for p, s in zip(self.pressure_pubs, self.stroke_pubs)]
        self._clock_readers, self._imu_readers = self.clock_pub.handle.get_subscription_count, \
            self.imu_pub.handle.get_subscription_count
        self._sensor_faults_armed, self._unrecorded = bool(self.sensor_faults.specs), None
        self.expects_answers = self.architecture.active
        self.valve_subs = [self.create_subscription(ValveCommand, topics.corner_valve_current(c),
                                                    lambda data, i=i: self._on_valve(i, read_valve_answer(data)),
                                                    CONTROL_READER_QOS, raw=True)
                           for i, c in enumerate(corners)] if self.expects_answers else []
        self.valve_guards = [PublisherGuard(self, sub, topics.corner_valve_current(c), topics.node_name_corner(c))
                             for sub, c in zip(self.valve_subs, corners)]
        self.intruders = IntruderGuard([g.foreign_publishers for g in self.valve_guards])
        # the timing mode: how a step's answers are waited for and applied, and its deadline (real time)
        self.clock = RealtimeClock(self.config.simulation.control_period_s, self.answers) if realtime else \
            LockstepTiming(self.step_timeout_s, self.answers, self.intruders)
        self.faults, self.phases = [], PhaseMarks()  # the run's faults (_fault), its phases (_mark)
        self._trace = open_trace(topics.PLANT_NODE)  # nodes.trace: off unless VEHICLE_DCC_TRACE_DIR is set

    def _on_logger_report(self, data: bytes) -> None:
        try:
            newest = read_written(data)
        except ValueError as err:
            self.get_logger().error(f"{topics.LOGGER_WRITTEN}: {err}: ignored", throttle_duration_sec=1.0)
            return
        taken = self.logger.report(newest, time.monotonic(), self.plant.step)
        if taken is None:
            self.get_logger().error(f"{topics.LOGGER_WRITTEN} reports {len(newest)} topics, expected "
                                    f"{len(self.step_topics)}: ignored", throttle_duration_sec=1.0)
        elif taken:
            self._fault("recovered", "logger", "reports what it wrote again; back in the flow control from "
                        f"step {self.plant.step} on")

    def _on_valve(self, index: int, msg) -> None:
        """``msg``: the answer as read by nodes.wire.read_valve_answer (the ValveCommand fields)."""
        if self._trace is not None:
            self._trace.add("ans", index, msg.step)
        outcome = self.answers.accept(index, msg, self.plant.step)
        if outcome >= ACCEPTED:
            if self.logger_attached:
                self.published.answered(index, msg.step, msg.faults)
            if self.clock.realtime and msg.step > 0:  # step 0 is the start handshake, not timed
                self.clock.answered(index, time.monotonic())
            if outcome == RECOVERED:
                self._fault("recovered", self.corners[index], "answered again; its law is back in control")

    def _fault(self, kind: str, where: str, detail: str) -> None:
        self.faults.append({"kind": kind, "where": where, "step": self.plant.step, "time_s": self.plant.time_s,
                            "detail": detail, "wall_monotonic_s": time.monotonic()})
        self.get_logger().warning(f"{kind} at {where}, t = {self.plant.time_s:.3f} s: {detail}")

    def _publish_step(self) -> None:
        k = self.plant.step
        step_t = step_stamp(k, self.period_ns)
        sent = []
        self._last_sensor_messages = []
        # /clock and the IMU go pre-serialized (nodes.wire), and only while someone has matched them (a local query)
        if self._clock_readers():
            self.clock_pub.publish(pack_clock(step_t))
            sent.append(topics.CLOCK)
        if self._imu_readers():
            imu = imu_bytes(self.plant.imu_sample(), self.config.vehicle.gravity_m_s2, step_t)
            self.imu_pub.publish(imu)
            sent.append(topics.IMU)
            if self.architecture.centralized:
                # re-sent by the keep-alive too: the M-PID node reads it best effort and answers a repeat from cache
                self._last_sensor_messages.append((self.imu_pub, imu))
        if not self._sensor_faults_armed:
            self._publish_sensors(k, step_t, sent)
        else:
            self._publish_faulted_sensors(k, step_t, sent)
        if self.logger_attached:
            self.published.sent(sent, k)
        self.clock.published_at = time.monotonic()  # (and each corner's own: protocol.timing.SendTimes)

    def _publish_sensors(self, k: int, step_t: tuple[int, int], sent: list[str]) -> None:
        """Every corner's pressure and stroke sample of step k, packed from the plant's signal row."""
        sec, nanosec = step_t
        messages = self._last_sensor_messages
        sample_sent, now = self.clock.sample_sent, time.monotonic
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
            pressures = pack_pressures(published.step, sample_t, corner, published.cap_pressure_pa,
                                       published.rod_pressure_pa)
            stroke = pack_stroke(published.step, sample_t, corner, published.stroke_m, published.stroke_rate_m_s)
            self.pressure_pubs[i].publish(pressures)
            self.stroke_pubs[i].publish(stroke)
            self.clock.sample_sent[i] = time.monotonic()
            self._last_sensor_messages += [(self.pressure_pubs[i], pressures), (self.stroke_pubs[i], stroke)]
            sent += self._sensor_topics[i]

    def _resend_sensors(self) -> None:
        """Keep-alive of a waiting plant: the last sensor samples again (corners answer them from cache)."""
        for pub, msg in self._last_sensor_messages:
            pub.publish(msg)

    def _report_progress(self) -> None:
        """The plant's time on PLANT_PROGRESS: at step 1, at the last, else at most every PROGRESS_PERIOD_S."""
        now = time.monotonic()
        if now < self._next_progress_wall and self.plant.step != 1 and not self.plant.finished:
            return
        self._next_progress_wall = now + PROGRESS_PERIOD_S
        self.progress_pub.publish(Clock(clock=stamp(step_stamp(self.plant.step, self.period_ns))))

    def _mark(self, name: str) -> None:  # a phase boundary of the run (protocol.run_summary.PhaseMarks)
        self.phases.mark(name, time.monotonic(), time.process_time(), self.plant.step)

    def wait_for_graph(self, executor) -> None:
        """Block until every subscriber and publisher this run needs is matched (no sleeping)."""
        deadline = time.monotonic() + self.startup_timeout_s
        recorder = int(self.logger_attached) + self.observers
        sensor_readers, imu_readers = int(self.expects_answers) + recorder, int(self.architecture.centralized) + recorder
        while rclpy.ok():
            if all(p.get_subscription_count() >= sensor_readers for p in self.pressure_pubs + self.stroke_pubs) \
                    and all(s.get_publisher_count() > 0 for s in self.valve_subs) \
                    and self.imu_pub.get_subscription_count() >= imu_readers \
                    and self.clock_pub.get_subscription_count() >= recorder \
                    and self.progress_pub.get_subscription_count() >= self.params.progress_subscribers \
                    and (self.state_pub is None or self.state_pub.get_subscription_count() >= 1) \
                    and (self.logger_sub is None or self.logger_sub.get_publisher_count() >= 1) \
                    and self.holds.matched():
                return
            if time.monotonic() > deadline:
                raise ConfigError(f"startup_timeout_s = {self.startup_timeout_s}: the graph did not complete "
                                  "(a controller is missing)")
            executor.spin_once(timeout_sec=0.05)

    def run(self, executor) -> None:
        started = time.monotonic()
        self._mark("start")
        try:
            self._run_steps(executor)
        finally:
            self.wall_time_s = time.monotonic() - started
            self.write_result()
            if self._trace is not None:
                self._trace.close()

    def _run_steps(self, executor) -> None:
        """Both timing modes' step: publish step k, gather its answers under the mode's timing (self.clock),
        apply and record, advance (docs/node-protocols.md, "The plant's step"). Lockstep records step k once
        k + 1's samples are out: the path from the last answer of k to them carries only the integration."""
        executor.add_node(self)
        self.wait_for_graph(executor)
        self.rt.apply_once()  # the graph is up (rt_sched: never at start)
        self._mark("graph")
        clock, table, plant, spin_once = self.clock, self.answers, self.plant, executor.spin_once
        realtime, expects, n = clock.realtime, self.expects_answers, len(self.corners)
        while rclpy.ok() and not plant.finished:
            k = plant.step
            if k == self.holds.next_step:
                self._hold_for_faults(executor)
            sent = clock.begin(k, time.monotonic())
            if k == 0 and expects:
                self._run_first_step(executor)
            elif not realtime:
                self._wait_for_logger(executor)
                self._publish_step()
                self._record_unrecorded()
                self._report_progress()
            else:
                self._send_on_time(k, sent)
            if k > 0 and sent and (expects or realtime):
                self._gather(executor)
            elif not realtime and not expects:
                spin_once(timeout_sec=0.0)
            if expects:
                commands, currents = clock.commands(k, sent)
                for i in clock.newly_lost:
                    self._fault("timeout", self.corners[i], f"no answer to {self.lost_after_steps} steps sent "
                                f"(step_timeout_s = {self.step_timeout_s} s of simulated time); valve held at null")
                for i, foreign in self.intruders.take_reports():
                    self._fault("foreign_publisher", self.corners[i],
                                f"{', '.join(foreign)} also publish its valve current; valve held at null")
            else:
                commands, currents = None, np.zeros(n)
            self._keep_unrecorded(commands)
            if realtime:
                self._record_unrecorded()
                missed = clock.end(k)
                if self._trace is not None and k > 0:
                    self._trace.add("end", k, missed)
            table.next_step()
            if realtime and k > 0:
                deadline = clock.deadline
                while time.monotonic() < deadline:
                    spin_once(timeout_sec=max(0.0, deadline - time.monotonic()))
            plant.advance(currents)
            if plant.step == 1:
                clock.started(time.monotonic())
                self._mark("step1")
            if realtime:
                self._report_progress()
        if not realtime:
            self._record_unrecorded()
            self._report_progress()
        self._mark("end")
        # Real time does not wait for the logger while it runs, only for its last messages at the end.
        self._wait_for_logger(executor, final=True)
        if not realtime:
            self._mark("logger_done")
        if self.observers:
            self._wait_for_acks()
        if not realtime:
            self._mark("acked")

    def _send_on_time(self, k: int, sent: bool) -> None:
        """Real time: step k's samples unless it began late (RealtimeClock.begin); from step 1 on sent above the
        corners' priority (rt_sched.PLANT_SENDING_PRIORITY), which the plant leaves once they are out."""
        if k == 0:
            return self._publish_step()
        trace = self._trace
        if trace is not None:
            trace.add("begin", k, not sent)
        if sent:
            self.rt.raise_for_sending()
            self._publish_step()
            if trace is not None:
                trace.add("sent", k)
            self.rt.lower_after_sending()

    def _wait(self, executor, waiter, on_graph=None) -> int:
        """Spin until ``waiter`` (protocol.timing) says OVER, doing what it says is due meanwhile (``on_graph()``:
        True if the peer left the graph, which ends the wait: DEPARTED). Returns the flags that ended it."""
        poll, spin_s, spin_once, now = waiter.poll, waiter.spin_s, executor.spin_once, time.monotonic
        waiter.start_wait(now())
        due = 0
        while rclpy.ok():
            t = now()
            due = poll(t)
            if due:
                if due & RESEND:
                    self._resend_sensors()
                if due & PUBLISH:
                    self._publish_step()
                if due & CHECK_GRAPH and on_graph():
                    due = DEPARTED
                    break
                if due & OVER:
                    break
            spin_once(timeout_sec=spin_s(t))
        waiter.end_wait(now())
        return due

    def _run_first_step(self, executor) -> None:
        if self._wait(executor, Handshake(self.answers, timeout_s=self.startup_timeout_s)) & TIMED_OUT:
            raise ConfigError(f"startup_timeout_s = {self.startup_timeout_s}: corners "
                              f"{[self.corners[i] for i in self.answers.pending()]} never answered step 0")

    def _gather(self, executor) -> None:
        """Wait for every expected corner's answer to the step under the mode's timing (self.clock)."""
        if self._wait(executor, self.clock, self._lose_departed) & LOSE:
            for i in self.answers.pending():
                self.answers.lose(i)
                self._fault("timeout", self.corners[i], f"no answer within step_timeout_s = {self.step_timeout_s} "
                            "s; valve held at null")

    def _lose_departed(self) -> bool:
        for i in self.answers.pending():
            if self.valve_subs[i].get_publisher_count() == 0 and self.answers.lose(i):
                self._fault("corner_lost", self.corners[i], "its controller left the graph; valve held at null")
        return False

    def _wait_for_logger(self, executor, *, final: bool = False) -> None:
        """Hold the next step (lockstep) or the end until the logger wrote enough (protocol.logger_pacing)."""
        pacing = self.logger
        if not pacing.must_wait(self.plant.step, final=final):
            return
        due = self._wait(executor, pacing, lambda: self.logger_sub.get_publisher_count() == 0)
        if due & (DEPARTED | TIMED_OUT):
            pacing.give_up()
        if due & DEPARTED:
            self._fault("logger_lost", "logger", "the logger left the graph; the run goes on without waiting for it, "
                        "and its bag will lack steps")
        elif due & TIMED_OUT:
            lagging = pacing.lagging_now
            self._fault("logger_timeout", "logger", f"no progress for logger_timeout_s = {self.logger_timeout_s} s "
                        f"while {', '.join(lagging[:3])}{' ...' if len(lagging) > 3 else ''} lagged; the run goes on "
                        "without waiting for it")

    def _hold_for_faults(self, executor) -> None:
        """Before step k's samples, until the orchestrator carried out step k's process faults (nodes.holds); step
        k - 1's row is recorded first, so a plant killed here has it on disk."""
        self._record_unrecorded()
        step = self.plant.step
        self.holds.hold(step, executor, keepalive=self._resend_sensors, keepalive_s=KEEPALIVE_S,
                        announce=lambda: self.progress_pub.publish(
                            Clock(clock=stamp(step_stamp(step, self.period_ns)))))
        for i in self._kills.get(step, ()):
            if self.answers.lose(i):
                self._fault("corner_lost", self.corners[i], f"its controller was killed in the hold before step {step} "
                            "(the orchestrator's word); valve held at null")
        if step in self._restarts:
            self._take_back_restarted(executor, step)

    def _take_back_restarted(self, executor, step: int) -> None:
        """In the hold before ``step``: take the corners restarted there back (protocol.answers.Rejoin)."""
        guards = self.valve_guards
        rejoin = Rejoin(self.answers, self._restarts[step], lambda i: bool(guards[i].foreign_publishers()),
                        timeout_s=self.holds.timeout_s, keepalive_s=KEEPALIVE_S)
        try:
            if self._wait(executor, rejoin) & TIMED_OUT:
                for i in rejoin.pending():
                    self._fault("restart_unanswered", self.corners[i],
                                f"its restarted controller did not answer, or was not named in the graph, in the "
                                f"hold before step {step} within {self.holds.timeout_s} s")
            for i in self.answers.end_rejoin():
                self._fault("recovered", self.corners[i], f"its restarted controller answered in the hold before "
                            f"step {step}; its law is back in control from that step")
        finally:
            self.answers.begin_rejoin(())

    def _wait_for_acks(self) -> None:
        """With observers (a traffic meter) only: every reliable reader acknowledged (common.drain_publishers)."""
        publishers = [self.clock_pub, self.imu_pub, *self.pressure_pubs, *self.stroke_pubs, self.state_pub]
        drain_publishers(self, [p for p in publishers if p is not None], self.observers, timeout_s=self.step_timeout_s)

    def _keep_unrecorded(self, commands) -> None:
        """Step k's log row (a copy: the plant moves on) and applied commands, for :meth:`_record_unrecorded`."""
        self._unrecorded = (self.plant.step, self.plant.log_vector().copy(), commands)

    def _record_unrecorded(self) -> None:
        """Write the held step into the run record (the in-process engine's add_vector) and as /plant/state."""
        if self._unrecorded is None:
            return
        k, vector, commands = self._unrecorded
        self._unrecorded = None
        if self.recorder is not None:
            self.recorder.add_vector(vector, self.plant.row_layout, commands)
        if self.state_pub is not None:
            row = {key: vector[offset] if width == 0 else vector[offset:offset + width]
                   for key, offset, width in self.plant.row_layout}
            # the log_row() of step k from its row vector, packed (recording.plant_state): 14 us against 80 as an object
            self.state_pub.publish(plant_state.pack(k, step_stamp(k, self.period_ns), row, commands, self.corners))
            self._state_log.add(k)

    def write_result(self) -> None:
        if self._unrecorded is not None and self.recorder is not None:
            # a run cut short (an error inside a step): its last integrated step still belongs to the record
            self.recorder.add_vector(self._unrecorded[1], self.plant.row_layout, self._unrecorded[2])
            self._unrecorded = None
        if not self.recorder:  # none, or nothing in it
            return
        path = Path(self.result_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.recorder.finish().save_npz(path.with_suffix(".npz"))
        self.recorder.discard_spill()
        # published: under the fully qualified names, as the bag holds them (the node's namespace resolved)
        summary = plant_summary(
            steps=len(self.recorder), completed=self.plant.finished, wall_time_s=self.wall_time_s, timing=self.timing,
            phases=self.phases.phases(), faults=self.faults, clock=self.clock, logger=self.logger, answers=self.answers,
            holds_held=self.holds.held, step_timeout_s=self.step_timeout_s, period_ns=self.period_ns,
            published=self.published.runs(self.resolve_topic_name) if self.logger_attached else None)
        path.with_suffix(".json").write_text(json.dumps(summary, indent=2))


def main(args: list[str] | None = None) -> int:
    return run_node(PlantSimNode, args=args, loop=lambda node, executor: node.run(executor))


if __name__ == "__main__":
    sys.exit(main())
