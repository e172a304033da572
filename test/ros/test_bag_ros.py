"""Recording and replay on a real ROS 2 graph: a separate process publishes at 250 Hz, the recorder
process (RawTopicRecorder over raw subscriptions) writes every message, SIGTERM finishes the bag,
and replay republishes the stored bytes unchanged. conftest.py isolates the DDS domain.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from vehicle_dcc.recording import BagReader

PUBLISHER = """
import sys, time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from vehicle_dcc_msgs.msg import ChamberPressures
count, rate = int(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = rclpy.create_node("test_publisher")
pub = node.create_publisher(ChamberPressures, "/corner/l1/pressure",
                            QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE))
deadline = time.monotonic() + 30
while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
    time.sleep(0.02)
time.sleep(0.3)  # the recorder's reader must have matched our writer too
start = time.perf_counter()
for k in range(count):
    pub.publish(ChamberPressures(step=k, cap_pressure=1.0e6 + k, rod_pressure=2.0e6 - k))
    due = start + (k + 1) / rate
    while time.perf_counter() < due:
        time.sleep(0.0005)
print(count, flush=True)
time.sleep(1.0)  # reliable delivery of the tail before the writer goes away
node.destroy_node()
rclpy.shutdown()
"""


def _wait_for(path: Path, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while not path.exists():
        assert time.monotonic() < deadline, f"{path} did not appear"
        time.sleep(0.05)


def test_recorder_writes_every_published_message_and_sigterm_finishes(tmp_path):
    bag, stats, ready = tmp_path / "rec", tmp_path / "stats.json", tmp_path / "ready"
    recorder = subprocess.Popen([sys.executable, "-m", "vehicle_dcc.ros.nodes.recording", str(bag),
                                 "--topics", "/corner/l1/pressure", "--stats-file", str(stats),
                                 "--ready-file", str(ready)])
    try:
        _wait_for(ready, 30)
        published = subprocess.run([sys.executable, "-c", PUBLISHER, "750", "250"], capture_output=True,
                                   text=True, timeout=60)
        assert published.returncode == 0, published.stderr
        assert int(published.stdout.split()[-1]) == 750
    finally:
        recorder.send_signal(signal.SIGTERM)
        assert recorder.wait(timeout=30) == 0
    counts = json.loads(stats.read_text())["topics"]["/corner/l1/pressure"]
    assert counts == {"received": 750, "written": 750, "failed": 0, "repeats": 0}
    reader = BagReader(bag)  # finished: summary present, no recovery needed
    assert (bag / "metadata.yaml").is_file()
    assert reader.message_count == 750
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as any_reader:
        msgs = [any_reader.deserialize(raw, c.msgtype) for c, _, raw in any_reader.messages()]
    assert [m.step for m in msgs] == list(range(750))
    assert [m.rod_pressure for m in msgs] == [2.0e6 - k for k in range(750)]
    qos = reader.topics["/corner/l1/pressure"].offered_qos_yaml
    assert "reliability: reliable" in qos  # what the publisher offered, from the graph
    stored = list(reader.messages())
    assert all(m.publish_time_ns <= m.log_time_ns for m in stored)  # source timestamp before reception
    # replay: the same bytes arrive at a subscriber in another process, in order
    listener = subprocess.Popen([sys.executable, "-c", LISTENER, str(tmp_path / "heard.json"), "750",
                                 str(tmp_path / "listening")])
    try:
        _wait_for(tmp_path / "listening", 30)
        played = subprocess.run([sys.executable, "-m", "vehicle_dcc.cli", "replay", str(bag), "--rate", "5",
                                 "--wait-for-subscribers", "1", "--delay", "0.5"], capture_output=True, text=True, timeout=120)
        assert played.returncode == 0, played.stderr
        assert listener.wait(timeout=60) == 0
    finally:
        if listener.poll() is None:
            listener.kill()
    heard = json.loads((tmp_path / "heard.json").read_text())
    assert heard == [m.data.hex() for m in stored]


LISTENER = """
import json, sys, time, pathlib, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from vehicle_dcc_msgs.msg import ChamberPressures
out, expected, ready = sys.argv[1], int(sys.argv[2]), pathlib.Path(sys.argv[3])
rclpy.init()
node = rclpy.create_node("test_listener")
heard = []
node.create_subscription(ChamberPressures, "/corner/l1/pressure", lambda data: heard.append(bytes(data).hex()),
                         QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
ready.write_text("")
deadline = time.monotonic() + 45
while len(heard) < expected and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
pathlib.Path(out).write_text(json.dumps(heard))
node.destroy_node()
rclpy.shutdown()
"""
