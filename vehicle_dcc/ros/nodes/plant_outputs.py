"""What the plant node sends: its publishers and the samples of each step (nodes.plant_sim's outputs).

:class:`PlantOutputs` owns ``/clock``, ``/plant/progress``, the body IMU, each corner's pressure and stroke
publishers and, with a logger, ``/plant/state``. Per step it publishes, in this order, the clock, the IMU
and each corner's pressures then stroke (:meth:`publish_step`). It keeps the samples a waiting plant sends
again as its keep-alive (:meth:`resend`) and paces the progress report (:meth:`report_progress`). The
step's samples go pre-serialized (nodes.wire); the corners' straight to each publisher's raw handle.
"""
from __future__ import annotations

import time

from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from vehicle_dcc_msgs.msg import ChamberPressures, PlantState, StrokeState

from ... import topics
from .common import CLOCK_QOS, CONTROL_QOS, step_stamp
from .convert import imu_bytes, stamp
from .wire import pack_clock, pack_pressures, pack_stroke, step_2f_packer

PROGRESS_PERIOD_S = 0.05  # wall time between two PLANT_PROGRESS samples


class PlantOutputs:
    """The plant node's publishers. ``plant`` is the node's core Plant, ``published`` its
    protocol.accounting.PublishedSteps (told what went out when a logger is attached), ``sensor_faults`` its
    protocol.sensor_faults.SensorFaults (without specs the lean path is taken)."""

    def __init__(self, node, plant, corners, *, period_ns: int, gravity_m_s2: float, centralized: bool,
                 logger_attached: bool, published, sensor_faults) -> None:
        self.plant, self.corners, self.period_ns, self.gravity_m_s2 = plant, corners, period_ns, gravity_m_s2
        self.centralized, self.logger_attached, self.published = centralized, logger_attached, published
        self.sensor_faults, self._sensor_faults_armed = sensor_faults, bool(sensor_faults.specs)
        self.clock_pub = node.create_publisher(Clock, topics.CLOCK, CLOCK_QOS)
        self.progress_pub = node.create_publisher(Clock, topics.PLANT_PROGRESS, CLOCK_QOS)
        self._next_progress_wall = 0.0
        self.state_pub = node.create_publisher(PlantState, topics.PLANT_STATE, CONTROL_QOS) \
            if logger_attached else None
        self.last_sensor_messages: list[tuple[object, object]] = []  # the step's samples, for the keep-alive
        self.imu_pub = node.create_publisher(Imu, topics.IMU, CONTROL_QOS)
        self.pressure_pubs = [node.create_publisher(ChamberPressures, topics.corner_pressure(c), CONTROL_QOS)
                              for c in corners]
        self.stroke_pubs = [node.create_publisher(StrokeState, topics.corner_stroke(c), CONTROL_QOS) for c in corners]
        # Each corner's frame id never changes: its two packers are built once (nodes.wire.step_2f_packer).
        self._sensor_packers = [(step_2f_packer(c), step_2f_packer(c)) for c in corners]
        self._sensor_topics = [(topics.corner_pressure(c), topics.corner_stroke(c)) for c in corners]
        # Publisher.publish() only type-checks and enters the handle (about 4 us of Python): the per-step samples
        # go straight to the handle's publish_raw (on this one thread, which alone ever destroys the node).
        self._sensor_raw = [(p.handle.publish_raw, s.handle.publish_raw)
                            for p, s in zip(self.pressure_pubs, self.stroke_pubs)]
        self._clock_readers, self._imu_readers = self.clock_pub.handle.get_subscription_count, \
            self.imu_pub.handle.get_subscription_count

    def publish_step(self, clock) -> None:
        """Step k's samples; ``clock`` (the node's timing) is told when they, and each corner's, went out."""
        k = self.plant.step
        step_t = step_stamp(k, self.period_ns)
        sent = []
        self.last_sensor_messages = []
        # /clock and the IMU go pre-serialized (nodes.wire), and only while someone has matched them (a local query)
        if self._clock_readers():
            self.clock_pub.publish(pack_clock(step_t))
            sent.append(topics.CLOCK)
        if self._imu_readers():
            imu = imu_bytes(self.plant.imu_sample(), self.gravity_m_s2, step_t)
            self.imu_pub.publish(imu)
            sent.append(topics.IMU)
            if self.centralized:
                # re-sent by the keep-alive too: the M-PID node reads it best effort and answers a repeat from cache
                self.last_sensor_messages.append((self.imu_pub, imu))
        if not self._sensor_faults_armed:
            self._publish_sensors(k, step_t, sent, clock.sample_sent)
        else:
            self._publish_faulted_sensors(k, step_t, sent, clock.sample_sent)
        if self.logger_attached:
            self.published.sent(sent, k)
        clock.published_at = time.monotonic()  # (and each corner's own: protocol.timing.SendTimes)

    def _publish_sensors(self, k: int, step_t: tuple[int, int], sent: list[str], sample_sent) -> None:
        """Every corner's pressure and stroke sample of step k, packed from the plant's signal row."""
        sec, nanosec = step_t
        messages = self.last_sensor_messages
        now = time.monotonic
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

    def _publish_faulted_sensors(self, k: int, step_t: tuple[int, int], sent: list[str], sample_sent) -> None:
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
            sample_sent[i] = time.monotonic()
            self.last_sensor_messages += [(self.pressure_pubs[i], pressures), (self.stroke_pubs[i], stroke)]
            sent += self._sensor_topics[i]

    def resend(self) -> None:
        """Keep-alive of a waiting plant: the last sensor samples again (corners answer them from cache)."""
        for pub, msg in self.last_sensor_messages:
            pub.publish(msg)

    def announce(self, step: int) -> None:
        """The plant's time at ``step`` on PLANT_PROGRESS (the orchestrator's clock)."""
        self.progress_pub.publish(Clock(clock=stamp(step_stamp(step, self.period_ns))))

    def report_progress(self) -> None:
        """The plant's time on PLANT_PROGRESS: at step 1, at the last, else at most every PROGRESS_PERIOD_S."""
        now = time.monotonic()
        if now < self._next_progress_wall and self.plant.step != 1 and not self.plant.finished:
            return
        self._next_progress_wall = now + PROGRESS_PERIOD_S
        self.announce(self.plant.step)

    def matched(self, corners_read: bool, recorders: int, progress_readers: int) -> bool:
        """Every publisher has its readers: ``recorders`` (a logger, observers) on each, the corners (when
        ``corners_read``) on their sensors, the central node on the IMU, ``progress_readers`` on the progress."""
        sensor_readers, imu_readers = int(corners_read) + recorders, int(self.centralized) + recorders
        return all(p.get_subscription_count() >= sensor_readers for p in self.pressure_pubs + self.stroke_pubs) \
            and self.imu_pub.get_subscription_count() >= imu_readers \
            and self.clock_pub.get_subscription_count() >= recorders \
            and self.progress_pub.get_subscription_count() >= progress_readers \
            and (self.state_pub is None or self.state_pub.get_subscription_count() >= 1)

    def reliable_publishers(self) -> list:
        """The publishers an observer's acknowledgements are waited for on (common.drain_publishers)."""
        publishers = [self.clock_pub, self.imu_pub, *self.pressure_pubs, *self.stroke_pubs, self.state_pub]
        return [p for p in publishers if p is not None]
