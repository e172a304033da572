"""plant_sim: the truck and its six (2N) electro-hydraulic actuators as a ROS 2 node.

It integrates the core :class:`vehicle_dcc.model.plant.Plant`, publishes ``/clock``, the body IMU, each
corner's pressures and stroke and ``/plant/progress`` (the orchestrator's clock), and applies the valve
currents the corners answer, in lockstep (step k advances once every expected corner answered it or timed
out) or in real time (a step every control period of wall time). This module is the shell: parameters, one
step routine (:meth:`PlantSimNode._run_steps`) and one wait loop calling into the plain protocol objects of
:mod:`vehicle_dcc.ros.protocol` (docs/node-protocols.md). The node's parts: its publishers (``plant_outputs``),
subscriptions (``plant_inputs``), run record (``plant_record``: to disk in blocks, at the end ``result_path`` +
``.npz`` beside the run summary ``.json``) and holds for process faults (``plant_holds``).

Run alone:  plant_sim --ros-args -p scenario:=convex10 -p controller:=hps
"""
from __future__ import annotations

import json
import sys
import time

import numpy as np
import rclpy
from rclpy.node import Node

from ... import architectures, topics
from ...errors import ConfigError
from ...model.plant import Plant
from ...model.scenarios import load_scenario
from ...reliability.faults import parse_faults
from ...sim.engine import check_controller
from ..protocol.accounting import PublishedSteps
from ..protocol.answers import ACCEPTED, RECOVERED, AnswerTable
from ..protocol.intruders import IntruderGuard
from ..protocol.lockstep import Handshake, LockstepTiming
from ..protocol.logger_pacing import LOGGER_WINDOW_STEPS, LoggerPacing  # noqa: F401 - the tests read it here
from ..protocol.realtime_clock import RealtimeClock, lost_after_steps
from ..protocol.run_summary import PhaseMarks, plant_summary
from ..protocol.sensor_faults import SensorFaults
from ..protocol.timing import CHECK_GRAPH, DEPARTED, LOSE, OVER, PUBLISH, RESEND, TIMED_OUT
from .common import declare_node_parameters, declare_project_parameters, drain_publishers, period_ns, run_node
from .plant_holds import PlantHolds
from .plant_inputs import PlantInputs
from .plant_outputs import PlantOutputs
from .plant_record import RECORD_BLOCK_STEPS, PlantRecord  # noqa: F401 - the tests read RECORD_BLOCK_STEPS here
from .recording import step_topics
from .scheduling import RtScheduling
from .trace import open_trace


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
        # Lockstep: the steps to hold at for process faults, and the corners killed or restarted there
        self.holds = PlantHolds(self, self.timing, self.config.vehicle.geometry.ids, timeout_s=self.startup_timeout_s)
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
        # With a logger: what went out per step topic (for the bag's check), and the logger's pacing.
        self.step_topics = step_topics(self.config.axles)
        latency = self.config.mpid.reference_latency_steps if self.architecture.centralized else None
        self.published = PublishedSteps(self.step_topics, corners, total_steps=self.plant.total_steps,
                                        references_latency=latency)
        self.logger = LoggerPacing(self.step_topics, [self.published.logs[t] for t in self.step_topics],
                                   attached=self.logger_attached, lockstep=not realtime, timeout_s=own.logger_timeout_s)
        self.expects_answers = self.architecture.active
        self.outputs = PlantOutputs(self, self.plant, corners, period_ns=self.period_ns, published=self.published,
                                    gravity_m_s2=self.config.vehicle.gravity_m_s2, sensor_faults=self.sensor_faults,
                                    centralized=self.architecture.centralized, logger_attached=self.logger_attached)
        self.inputs = PlantInputs(self, corners, expects_answers=self.expects_answers,
                                  logger_attached=self.logger_attached)
        self.intruders = IntruderGuard(self.inputs.foreign_publisher_queries())
        self.record = PlantRecord(self.plant, corners, control_period_s=self.config.simulation.control_period_s,
                                  period_ns=self.period_ns, result_path=self.result_path,
                                  state_pub=self.outputs.state_pub,
                                  state_log=self.published.logs.get(topics.PLANT_STATE))
        # the timing mode: how a step's answers are waited for and applied, and its deadline (real time)
        self.clock = RealtimeClock(self.config.simulation.control_period_s, self.answers) if realtime else \
            LockstepTiming(self.step_timeout_s, self.answers, self.intruders)
        self.faults, self.phases = [], PhaseMarks()  # the run's faults (_fault), its phases (_mark)
        self._trace = open_trace(topics.PLANT_NODE)  # nodes.trace: off unless VEHICLE_DCC_TRACE_DIR is set

    def _on_logger_report(self, data: bytes) -> None:  # read by nodes.plant_inputs, taken by protocol.logger_pacing
        if self.inputs.logger_report(data, self.logger, self.plant.step):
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

    def _publish_step(self) -> None:  # step k's samples (nodes.plant_outputs), the clock told when they went out
        self.outputs.publish_step(self.clock)

    def _mark(self, name: str) -> None:  # a phase boundary of the run (protocol.run_summary.PhaseMarks)
        self.phases.mark(name, time.monotonic(), time.process_time(), self.plant.step)

    def wait_for_graph(self, executor) -> None:
        """Block until every subscriber and publisher this run needs is matched (no sleeping)."""
        deadline = time.monotonic() + self.startup_timeout_s
        recorders = int(self.logger_attached) + self.observers
        while rclpy.ok():
            if self.outputs.matched(self.expects_answers, recorders, self.params.progress_subscribers) \
                    and self.inputs.matched() and self.holds.matched():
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
        keep, write, report_progress = self.record.keep, self.record.write, self.outputs.report_progress
        realtime, expects, n = clock.realtime, self.expects_answers, len(self.corners)
        while rclpy.ok() and not plant.finished:
            k = plant.step
            if k == self.holds.next_step:
                self.holds.hold_before(k, executor, self)
            sent = clock.begin(k, time.monotonic())
            if k == 0 and expects:
                self._run_first_step(executor)
            elif not realtime:
                self._wait_for_logger(executor)
                self._publish_step()
                write()
                report_progress()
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
            keep(commands)
            if realtime:
                write()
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
                report_progress()
        if not realtime:
            write()
            report_progress()
        self._mark("end")
        # Real time does not wait for the logger while it runs, only for its last messages at the end.
        self._wait_for_logger(executor, final=True)
        if not realtime:
            self._mark("logger_done")
        if self.observers:  # a traffic meter: every reliable reader acknowledged (common.drain_publishers)
            drain_publishers(self, self.outputs.reliable_publishers(), self.observers, timeout_s=self.step_timeout_s)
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
                    self.outputs.resend()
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
            if self.inputs.valve_writer_left(i) and self.answers.lose(i):
                self._fault("corner_lost", self.corners[i], "its controller left the graph; valve held at null")
        return False

    def _wait_for_logger(self, executor, *, final: bool = False) -> None:
        """Hold the next step (lockstep) or the end until the logger wrote enough (protocol.logger_pacing)."""
        pacing = self.logger
        if not pacing.must_wait(self.plant.step, final=final):
            return
        due = self._wait(executor, pacing, self.inputs.logger_left)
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

    def write_result(self) -> None:
        """The run record (``.npz``, nodes.plant_record) and beside it the summary (``.json``)."""
        path = self.record.save()
        if path is None:
            return
        # published: under the fully qualified names, as the bag holds them (the node's namespace resolved)
        summary = plant_summary(
            steps=len(self.record.recorder), completed=self.plant.finished, wall_time_s=self.wall_time_s,
            timing=self.timing, phases=self.phases.phases(), faults=self.faults, clock=self.clock, logger=self.logger,
            answers=self.answers, holds_held=self.holds.held, step_timeout_s=self.step_timeout_s,
            period_ns=self.period_ns,
            published=self.published.runs(self.resolve_topic_name) if self.logger_attached else None)
        path.with_suffix(".json").write_text(json.dumps(summary, indent=2))


def main(args: list[str] | None = None) -> int:
    return run_node(PlantSimNode, args=args, loop=lambda node, executor: node.run(executor))


if __name__ == "__main__":
    sys.exit(main())
