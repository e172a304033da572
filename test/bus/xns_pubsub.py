"""Helper process for test_netns.py (not a test): publish or receive StrokeReference samples.

``python xns_pubsub.py pub N`` waits for a subscriber, publishes N samples 4 ms apart and
lingers so the last ones are acknowledged; ``python xns_pubsub.py sub N`` prints the steps and
MAC bytes it received, one line of JSON, after N samples or 20 s.
"""
import json
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from vehicle_dcc_msgs.msg import StrokeReference

TOPIC = "/xns/stroke_reference"


def main() -> None:
    role, count = sys.argv[1], int(sys.argv[2])
    qos = QoSProfile(depth=count, reliability=ReliabilityPolicy.RELIABLE)
    rclpy.init()
    node = Node(f"xns_{role}")
    try:
        if role == "pub":
            pub = node.create_publisher(StrokeReference, TOPIC, qos)
            deadline = time.monotonic() + 20.0
            while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            time.sleep(0.3)  # the subscriber side must match the writer too (performance.md: start-up race)
            for step in range(count):
                msg = StrokeReference(step=step, stroke=1e-3 * step, freshness=step + 1, mac=[step % 256, 7, 9])
                msg.header.frame_id = "l1"
                pub.publish(msg)
                time.sleep(0.004)
            time.sleep(1.0)
        else:
            received = []
            node.create_subscription(StrokeReference, TOPIC,
                                     lambda m: received.append((m.step, m.stroke, list(m.mac), m.header.frame_id)),
                                     qos)
            deadline = time.monotonic() + 20.0
            while len(received) < count and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            print(json.dumps(received), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
