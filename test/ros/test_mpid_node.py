"""The mpid_controller node's handling of its IMU reader, driven in process: the IMU crosses DDS
(one participant, so a sample published is in the node's reader when publish returns) and the
node's callback is called as its executor would call it, with the sample it took."""
import pytest

from vehicle_dcc.params import load_config
from vehicle_dcc.ros.nodes.common import period_ns, step_stamp
from vehicle_dcc.ros.nodes.wire import pack_imu


@pytest.fixture
def central_node(rclpy_context, monkeypatch):
    import rclpy
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import Imu
    from vehicle_dcc_msgs.msg import StrokeReference

    from vehicle_dcc import topics
    from vehicle_dcc.bus.secoc import KEY_ENV
    from vehicle_dcc.ros.nodes.common import CONTROL_QOS
    from vehicle_dcc.ros.nodes.mpid_controller import MpidControllerNode

    monkeypatch.delenv(KEY_ENV, raising=False)
    node = MpidControllerNode(context=rclpy_context)
    plant = rclpy.create_node(topics.PLANT_NODE, context=rclpy_context)
    imu_pub = plant.create_publisher(Imu, topics.IMU, CONTROL_QOS)
    # the servo corners: the first references wait until every reference writer has its reader
    corners = rclpy.create_node("corners", context=rclpy_context)
    for corner in node.corners:
        corners.create_subscription(StrokeReference, topics.corner_stroke_reference(corner), lambda _: None,
                                    CONTROL_QOS)
    # The steps of the new references sent (corner 0's; a re-sent answer goes by Publisher.publish, not
    # here): the packed bytes read back as the message a corner would get.
    answered: list[int] = []
    node._send = [lambda ref: answered.append(deserialize_message(ref, StrokeReference).step)] + \
        [lambda ref: None] * (len(node.corners) - 1)
    period = period_ns(load_config())

    def publish(step: int) -> None:
        imu_pub.handle.publish_raw(pack_imu(step_stamp(step, period), "base_link", (0.0, 0.0, 0.0, 1.0),
                                            (0.0, 0.0, 0.0), (0.0, 0.0, 9.81)))

    def take_and_call() -> None:
        """What the executor does once the reader is ready: take one sample, hand it to the callback."""
        taken = node._imu_sub.handle.take_message(Imu, True)
        assert taken is not None
        node._on_imu(taken[0])

    try:
        assert node._readers_matched()  # same participant: matched at once
        yield node, publish, take_and_call, answered
    finally:
        corners.destroy_node()
        plant.destroy_node()
        node.destroy_node()


def test_a_backlog_of_imu_samples_is_answered_from_its_two_newest_steps(central_node):
    """A central node that fell behind (restarted mid-run, or its first references ignored while the
    lockstep ran on) answers only step k - 1 and step k of its backlog: the references the corners can
    still apply. Answering each queued sample in turn sent dozens the corners rejected as stale
    (docs/reliability.md)."""
    node, publish, take_and_call, answered = central_node
    publish(0)
    take_and_call()
    for step in range(1, 41):
        publish(step)
    take_and_call()
    assert answered == [0, 39, 40]
    assert node._imu_sub.handle.take_message(node._imu_sub.msg_type, True) is None  # the backlog is gone


def test_in_a_running_lockstep_each_step_is_answered_and_a_resent_sample_gets_the_same_answer(central_node):
    """Two steps queued (the most a running lockstep can queue) and re-sent samples: nothing skipped."""
    node, publish, take_and_call, answered = central_node
    publish(0)
    take_and_call()
    publish(1)
    publish(2)
    take_and_call()
    assert answered == [0, 1, 2]
    publish(2)  # the plant re-sends step 2's samples while it waits
    take_and_call()
    publish(3)
    take_and_call()
    assert answered == [0, 1, 2, 3]
