"""mpid_controller: the centralized attitude controller (M-PID baseline) as a ROS 2 node.

It subscribes to the body IMU and publishes one stroke reference per corner, which the corner
controllers in ``servo`` mode track with the same inner loop the DCC uses. All references cross
the shared vehicle bus, which is what the bus-traffic comparison measures. A repeated IMU sample
of a step already answered gets the same references again, so the law runs once per step.

Timing (the prototype's CAN bus, control/mpid.py): the references answering step k's IMU carry
step k, and the corners apply them at step k + ``mpid.reference_latency_steps``. So the plant does
not wait for this node within a step: it waits for the corners, which wait for the previous step's
references, and this node computes step k while the corners answer it.

In real time (``newest_sample_only:=true``, set by the orchestrator) the IMU reader keeps only the newest
sample, as a CAN receive mailbox does: a node held up (it runs at the lowest priority) computes the
references of the step now sampled instead of working through every IMU sample it missed, whose
references would come too late to be applied anyway (nodes.common.NEWEST_SAMPLE_QOS).

Per step it takes the IMU as raw CDR and reads it with struct (nodes.wire.read_imu), and sends its
six references as CDR bytes packed with struct (nodes.wire.reference_packer), the MAC from a
per-corner HMAC state keyed once (secoc.ReferenceSigner): the same bytes and values rclpy's message
objects would carry (test_wire.py), without building, serializing and deserializing seven of them a step.

Run alone:  mpid_controller --ros-args --params-file config/vehicle_dcc.yaml
"""
from __future__ import annotations

import sys
import time
from dataclasses import replace

from rclpy.node import Node
from sensor_msgs.msg import Imu
from vehicle_dcc_msgs.msg import StrokeReference

from ... import topics
from ...bus.secoc import ReferenceSigner, key_from_environment
from ...control.registry import make_central_law
from ...signals import ImuSample, StrokeReferenceSample
from .common import (CONTROL_QOS, CONTROL_READER_QOS, NEWEST_SAMPLE_QOS, BusLink, PublisherGuard,
                     declare_bus_impairment, declare_node_parameters, declare_outside_readers,
                     declare_project_parameters, drain_publishers, hold_back, period_ns, run_node)
from .scheduling import RtScheduling
from .trace import open_trace
from .wire import read_imu, read_imu_stamp, reference_packer


class MpidControllerNode(Node):
    def __init__(self, **node_options) -> None:
        # node_options: rclpy Node's (context, parameter_overrides), for a node built in a test's process
        super().__init__(topics.MPID_NODE, **node_options)
        self.config = declare_project_parameters(self, "mpid_controller")
        own = declare_node_parameters(self, "mpid_controller")   # params.NODE_LOCAL_PARAMETERS["mpid_controller"]
        self.law = make_central_law(own.law, self.config)   # a registered central law, by name
        self.corners = self.config.vehicle.geometry.ids
        self._period_ns = period_ns(self.config)
        self._gravity = self.config.vehicle.gravity_m_s2
        self._last_step = -1
        self._last_answer: list[bytes] = []   # the references last sent, as sent (re-sent as they are)
        self._last_references: list[StrokeReferenceSample] = []
        # Freshness starts from the wall clock in ns (SecOC's time-based freshness), not 0: a restarted
        # central node must count above what the corners accepted from its predecessor, or every
        # reference it sends is rejected as a replay.
        self._freshness = time.time_ns()
        self.reference_pubs = [self.create_publisher(StrokeReference, topics.corner_stroke_reference(c), CONTROL_QOS)
                               for c in self.corners]
        self._packers = [reference_packer(c) for c in self.corners]
        # the handles' publish_raw: Publisher.publish() adds only a type check and a context manager (~4 us)
        self._send = [pub.handle.publish_raw for pub in self.reference_pubs]
        self.newest_sample_only = own.newest_sample_only
        # raw: the IMU is read with struct (nodes.wire), not deserialized into a message object
        imu_sub = self.create_subscription(Imu, topics.IMU, self._on_imu,
                                           NEWEST_SAMPLE_QOS if self.newest_sample_only else CONTROL_READER_QOS,
                                           raw=True)
        self._imu_sub = imu_sub
        self.imu_guard = PublisherGuard(self, imu_sub, topics.IMU, topics.PLANT_NODE)
        self.key = key_from_environment()
        self._signers = [ReferenceSigner(self.key, c) for c in self.corners] if self.key is not None else None
        self.recorders, self.observers = declare_outside_readers(self)
        self.delay_at_s, self.delay_s = own.delay_at_s, own.delay_s
        self._delayed = False
        self.rt = RtScheduling(self)
        self.imu_link = BusLink(declare_bus_impairment(self, topics.IMU))
        self._trace = open_trace(topics.MPID_NODE)  # nodes.trace: off unless VEHICLE_DCC_TRACE_DIR is set
        # The compiled law's first call (numba's start, ~0.5 s) now, the writers and the reader already made, so
        # discovery goes on meanwhile and the first IMU sample is answered at once.
        warm_up = getattr(self.law, "warm_up", None)   # not part of the CentralLaw protocol: a user's may have none
        if warm_up is not None:
            warm_up()

    def close(self) -> None:
        if self._trace is not None:
            self._trace.close()

    def drain(self) -> None:
        drain_publishers(self, self.reference_pubs, self.observers)

    def _readers_matched(self) -> bool:
        return all(pub.get_subscription_count() >= 1 + self.recorders for pub in self.reference_pubs)

    def _due_imu_samples(self, data: bytes) -> list[bytes]:
        """``data`` and the IMU samples queued behind it, reduced to the newest sample of each of the two
        newest steps: the references the corners can still use (step k - 1's, applied at step k, and step
        k's, applied at k + 1; an older one is stale by the time it arrives, bus/secoc.py).

        In a running lockstep at most two steps are ever queued (the corners at step k + 1 wait for step
        k's references, so the plant cannot send step k + 2 before this node answered k), so this skips
        nothing there and the run stays bit-identical with the in-process engine. It skips a backlog: a
        node (re)started mid-run, or one whose first references the corners ignored (its writer not yet
        named by discovery, nodes.common.PublisherGuard), while the lockstep ran on without waiting for
        it. Answering such a backlog in turn made each answer a stale reference (19-80 per corner in the
        restarted central node's test under load, docs/reliability.md), and the lockstep, waiting for
        this node again, waited for all of them."""
        taken = self._imu_sub.handle.take_message(Imu, True)
        if taken is None:
            return [data]  # the usual case: nothing queued behind it
        newest: dict[int, bytes] = {}
        while True:
            sec, nanosec = read_imu_stamp(data)
            newest[(sec * 1_000_000_000 + nanosec) // self._period_ns] = data
            if taken is None:
                break
            data = taken[0]
            taken = self._imu_sub.handle.take_message(Imu, True)
        return [newest[step] for step in sorted(newest)[-2:]]

    def _on_imu(self, data: bytes) -> None:
        if not self._last_answer and not self._readers_matched():
            # The first references wait until every reader matched every reference writer (the corner,
            # and the recorders): a sample sent before that is lost to the late reader. The plant re-sends
            # the IMU while it waits for the corners, which retries this.
            return
        for sample in self._due_imu_samples(data):
            self._answer(sample)

    def _answer(self, data: bytes) -> None:
        sec, nanosec, orientation, angular_velocity, acceleration = read_imu(data)
        step = (sec * 1_000_000_000 + nanosec) // self._period_ns   # common.sample_step of the stamp
        if self._trace is not None:
            self._trace.add("imu", step)
        if step <= self._last_step:
            if step == self._last_step:
                for pub, ref in zip(self.reference_pubs, self._last_answer):
                    pub.publish(ref)
            return
        if self.imu_guard.foreign_publishers() and self._last_answer:
            # An intruder shares the IMU topic: hold the last set-points rather than act on its data.
            references = [replace(r, step=step) for r in self._last_references]
        else:
            # nodes.convert.imu_from_message's sample: the accelerometer's gravity taken out of z again
            imu = ImuSample(step=step, orientation_xyzw=orientation, angular_velocity_rad_s=angular_velocity,
                            linear_acceleration_m_s2=(acceleration[0], acceleration[1],
                                                      acceleration[2] - self._gravity))
            delivered = self.imu_link.use(step, imu)
            if delivered is None:
                # Nothing has crossed the impaired bus yet: command the nominal stroke x_r = 0.
                references = [StrokeReferenceSample(step, 0.0, 0.0, 0.0) for _ in self.corners]
            else:
                # Tag the answer with the step it answers, whatever sample the impaired bus let through
                # (dataclasses.replace costs about 3 us: only where the tag differs, i.e. on an impaired bus).
                references = [r if r.step == step else replace(r, step=step) for r in self.law.update(delivered)]
        answer = []
        for i, r in enumerate(references):
            self._freshness += 1
            mac = b"" if self._signers is None else self._signers[i].mac(
                r.step, r.stroke_m, r.stroke_rate_m_s, r.stroke_acceleration_m_s2, self._freshness)
            answer.append(self._packers[i](r.step, sec, nanosec, r.stroke_m, r.stroke_rate_m_s,
                                           r.stroke_acceleration_m_s2, self._freshness, mac))
        if not self._delayed and 0.0 <= self.delay_at_s <= step * self._period_ns * 1e-9:
            self._delayed = True  # fault injection: one set of references arrives late
            self.get_logger().warning(f"delay fault: holding back the references of step {step} for {self.delay_s} s")
            if not hold_back(self, self.delay_s):
                return  # stopped while it held the references back
        # At the start, before the first references (every reader matched: the graph is up; rt_sched: never at
        # start), so that a servo corner's answer to step 0, which waits for them, proves this node's
        # scheduling too. A node restarted mid-run takes it only after its first references: its corners have
        # stopped waiting for the killed one (reference_timeout_s), so the lockstep runs on at their pace, and
        # every step that passes during the collection and the scheduling call (apply_once) is one more IMU
        # sample queued here, each answered with a reference the corners reject as stale. Taken before the
        # first send, 7-126 stale per corner (test_fault_campaign, restarted central node, load 8-19); after
        # it, 0: the first references make the corners wait again, so the plant waits during the call.
        if step == 0:
            self.rt.apply_once()
        for send, ref in zip(self._send, answer):
            send(ref)
        if self._trace is not None:
            self._trace.add("sent", step)
        self.rt.apply_once()  # done already at step 0; a restarted node's, once its first references are out
        self._last_step = step
        self._last_answer = answer
        self._last_references = references


def main(args: list[str] | None = None) -> int:
    return run_node(MpidControllerNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
