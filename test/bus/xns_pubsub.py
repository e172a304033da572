"""Helper process for test_netns.py (not a test): publish or receive StrokeReference samples.

``python xns_pubsub.py pub N`` publishes N samples 4 ms apart once the match is confirmed from both
sides, and leaves when every sample is acknowledged; ``python xns_pubsub.py sub N`` prints the steps
and MAC bytes it received, one line of JSON, after N samples or once the publisher has left.

The match, from both sides, without sleeping: the publisher waits until its writer has matched the
subscriber's reader (``get_subscription_count``), and the subscriber, once its reader has matched the
publisher's writer (``get_publisher_count``), says so on READY_TOPIC (reliable, transient-local: the
word reaches the publisher whichever of the two matched that topic first). A sample sent before the
reader side matched would be lost to a volatile reader (the start-up race a fixed sleep used to cover).
"""
import json
import sys

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Empty
from vehicle_dcc_msgs.msg import StrokeReference

TOPIC = "/xns/stroke_reference"
READY_TOPIC = "/xns/subscriber_ready"
READY_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
POLL_S = 0.02  # how often a wait looks again (spin_once's timeout), not a time anything is given


def publish(node: Node, count: int, qos: QoSProfile) -> None:
    import time  # pacing only

    pub = node.create_publisher(StrokeReference, TOPIC, qos)
    ready: list[Empty] = []
    node.create_subscription(Empty, READY_TOPIC, ready.append, READY_QOS)
    while not (ready and pub.get_subscription_count() >= 1):
        rclpy.spin_once(node, timeout_sec=POLL_S)
    for step in range(count):
        msg = StrokeReference(step=step, stroke=1e-3 * step, freshness=step + 1, mac=[step % 256, 7, 9])
        msg.header.frame_id = "l1"
        pub.publish(msg)
        time.sleep(0.004)  # one sample per 4 ms, as on the bus (pacing, not synchronisation)
    # every sample acknowledged by the reader before the writer goes (a lost one is sent again meanwhile)
    while not pub.wait_for_all_acked(Duration(seconds=1)):
        pass


def subscribe(node: Node, count: int, qos: QoSProfile) -> None:
    received = []
    sub = node.create_subscription(StrokeReference, TOPIC,
                                   lambda m: received.append((m.step, m.stroke, list(m.mac), m.header.frame_id)), qos)
    ready = node.create_publisher(Empty, READY_TOPIC, READY_QOS)
    while sub.get_publisher_count() == 0:
        rclpy.spin_once(node, timeout_sec=POLL_S)
    ready.publish(Empty())
    # until every sample came, or the publisher has gone (it leaves only once all it sent was acknowledged)
    while len(received) < count and sub.get_publisher_count() > 0:
        rclpy.spin_once(node, timeout_sec=POLL_S)
    while len(received) < count:  # what the reader acknowledged before the writer left, still in its queue
        before = len(received)
        rclpy.spin_once(node, timeout_sec=0.05)  # the writer is gone: an empty wait is an empty queue
        if len(received) == before:
            break
    print(json.dumps(received), flush=True)


def main() -> None:
    role, count = sys.argv[1], int(sys.argv[2])
    qos = QoSProfile(depth=count, reliability=ReliabilityPolicy.RELIABLE)
    rclpy.init()
    node = Node(f"xns_{role}")
    try:
        (publish if role == "pub" else subscribe)(node, count, qos)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
