"""The plant node's outputs (nodes.plant_outputs.PlantOutputs) against a stand-in node and plant: what one
step publishes, in which order and through which call, what the keep-alive sends again, what the logger's
accounting is told, and when the progress goes out. No DDS: the publishers record what they were given."""
from __future__ import annotations

import pytest

from vehicle_dcc import topics
from vehicle_dcc.reliability.faults import FaultSpec
from vehicle_dcc.ros.nodes import plant_outputs
from vehicle_dcc.ros.nodes.common import step_stamp
from vehicle_dcc.ros.nodes.convert import imu_bytes
from vehicle_dcc.ros.nodes.plant_outputs import PROGRESS_PERIOD_S, PlantOutputs
from vehicle_dcc.ros.nodes.wire import pack_clock, pack_pressures, pack_stroke
from vehicle_dcc.ros.protocol.sensor_faults import SensorFaults
from vehicle_dcc.signals import CornerMeasurement, ImuSample

CORNERS = ("l1", "r1", "l2")
PERIOD_NS = 4_000_000
GRAVITY = 9.81


class Handle:
    def __init__(self, pub) -> None:
        self.pub = pub

    def publish_raw(self, data) -> None:
        self.pub.sent.append(("raw", self.pub.topic, data))

    def get_subscription_count(self) -> int:
        return self.pub.readers


class Pub:
    def __init__(self, topic, sent) -> None:
        self.topic, self.sent, self.readers = topic, sent, 1
        self.handle = Handle(self)

    def publish(self, data) -> None:
        self.sent.append(("publish", self.topic, data))

    def get_subscription_count(self) -> int:
        return self.readers


class Node:
    def __init__(self) -> None:
        self.sent, self.pubs = [], {}

    def create_publisher(self, msg_type, topic, qos):
        self.pubs[topic] = Pub(topic, self.sent)
        return self.pubs[topic]


class Plant:
    """Step k's sensors: corner i reads cap 1e6 + 1000 k + i, rod 2e6 + i, stroke 0.01 i, rate -0.1 i."""

    def __init__(self) -> None:
        self.step, self.finished = 3, False

    @property
    def time_s(self) -> float:
        return self.step * PERIOD_NS * 1e-9

    def sensor_lists(self):
        n = range(len(CORNERS))
        return ([1e6 + 1000 * self.step + i for i in n], [2e6 + i for i in n], [0.01 * i for i in n],
                [-0.1 * i for i in n])

    def corner_measurements(self):
        return [CornerMeasurement(step=self.step, cap_pressure_pa=c, rod_pressure_pa=r, stroke_m=s, stroke_rate_m_s=v)
                for c, r, s, v in zip(*self.sensor_lists())]

    def imu_sample(self) -> ImuSample:
        return ImuSample(step=self.step, orientation_xyzw=(0.0, 0.01, 0.0, 1.0), angular_velocity_rad_s=(0.1, 0.2, 0.3),
                         linear_acceleration_m_s2=(0.4, 0.5, 0.6))


class Published:
    def __init__(self) -> None:
        self.told = []

    def sent(self, topics_, k) -> None:
        self.told.append((list(topics_), k))


class Clock:
    def __init__(self) -> None:
        self.sample_sent, self.published_at = [None] * len(CORNERS), None


def _outputs(*, centralized=False, logger_attached=True, faults=()):
    node, plant, published = Node(), Plant(), Published()
    outputs = PlantOutputs(node, plant, CORNERS, period_ns=PERIOD_NS, gravity_m_s2=GRAVITY, centralized=centralized,
                           logger_attached=logger_attached, published=published,
                           sensor_faults=SensorFaults(list(faults), CORNERS))
    return outputs, node, plant, published


def _samples(plant, corners=CORNERS):
    """Each corner's pressures then stroke bytes of the plant's step, as the corners are sent them."""
    k, t = plant.step, step_stamp(plant.step, PERIOD_NS)
    out = []
    for i, (cap, rod, stroke, rate) in enumerate(zip(*plant.sensor_lists())):
        if CORNERS[i] in corners:
            out += [(topics.corner_pressure(CORNERS[i]), pack_pressures(k, t, CORNERS[i], cap, rod)),
                    (topics.corner_stroke(CORNERS[i]), pack_stroke(k, t, CORNERS[i], stroke, rate))]
    return out


def test_a_step_sends_the_clock_the_imu_then_each_corners_pressures_and_stroke_to_the_raw_handles():
    outputs, node, plant, published = _outputs()
    clock = Clock()
    outputs.publish_step(clock)
    t = step_stamp(plant.step, PERIOD_NS)
    assert node.sent == [("publish", topics.CLOCK, pack_clock(t)),
                         ("publish", topics.IMU, imu_bytes(plant.imu_sample(), GRAVITY, t)),
                         *[("raw", topic, data) for topic, data in _samples(plant)]]
    assert published.told == [([topics.CLOCK, topics.IMU, *[topic for topic, _ in _samples(plant)]], plant.step)]
    assert None not in clock.sample_sent and clock.published_at >= max(clock.sample_sent)


def test_the_clock_and_the_imu_go_out_only_while_matched_and_without_a_logger_nothing_is_accounted():
    outputs, node, plant, published = _outputs(logger_attached=False)
    node.pubs[topics.CLOCK].readers = node.pubs[topics.IMU].readers = 0
    outputs.publish_step(Clock())
    assert node.sent == [("raw", topic, data) for topic, data in _samples(plant)]
    assert published.told == []


@pytest.mark.parametrize("centralized", [False, True])
def test_the_keep_alive_sends_the_steps_samples_again_and_the_imu_only_to_a_central_node(centralized):
    outputs, node, plant, _ = _outputs(centralized=centralized)
    outputs.publish_step(Clock())
    imu = [("publish", topics.IMU, imu_bytes(plant.imu_sample(), GRAVITY, step_stamp(plant.step, PERIOD_NS)))]
    del node.sent[:]
    plant.step += 1  # the plant has moved on, as when it waits: the keep-alive is the step already sent
    outputs.resend()
    plant.step -= 1
    assert node.sent == (imu if centralized else []) + [("publish", topic, data) for topic, data in _samples(plant)]


def test_a_dropped_corner_is_sent_nothing_and_accounted_for_nothing():
    outputs, node, plant, published = _outputs(faults=[FaultSpec("drop", "r1", 0.0)])
    clock = Clock()
    outputs.publish_step(clock)
    kept = [(topic, data) for topic, data in _samples(plant, ("l1", "l2"))]
    assert node.sent[2:] == [("publish", topic, data) for topic, data in kept]
    assert published.told == [([topics.CLOCK, topics.IMU, *[topic for topic, _ in kept]], plant.step)]
    assert clock.sample_sent[CORNERS.index("r1")] is None


def test_the_progress_goes_out_at_step_1_at_the_end_and_otherwise_once_a_period(monkeypatch):
    outputs, node, plant, _ = _outputs()
    now = [100.0]
    monkeypatch.setattr(plant_outputs.time, "monotonic", lambda: now[0])
    progress = []
    node.pubs[topics.PLANT_PROGRESS].publish = lambda msg: progress.append(msg.clock.nanosec)

    def at(step, t, finished=False):
        plant.step, plant.finished, now[0] = step, finished, t
        outputs.report_progress()

    at(0, 100.0)
    at(1, 100.0)                             # step 1 at once (the orchestrator's start)
    at(2, 100.0 + PROGRESS_PERIOD_S / 2)     # too soon
    at(3, 100.0 + PROGRESS_PERIOD_S)         # a period after step 1's
    at(4, 100.0 + PROGRESS_PERIOD_S, finished=True)  # the last, at once
    assert progress == [step_stamp(k, PERIOD_NS)[1] for k in (0, 1, 3, 4)]
