"""Recording and replay on a real ROS 2 graph: a separate process publishes at 250 Hz, the recorder
process (RawTopicRecorder over raw subscriptions) writes every message, SIGTERM finishes the bag,
and replay republishes the stored bytes unchanged. conftest.py isolates the DDS domain.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from vehicle_dcc.recording import BagReader

from proc_guard import run_guarded
from proc_wait import fast_ack_environment, wait_for_file, wait_guarded

# The recorder's reader exists before this writer, so it is volatile (recording.subscription_qos: no offer
# yet) and loses what is sent before it has matched the writer. The writer's own match
# (get_subscription_count) does not say that; an acknowledgement does: the probe sample is acknowledged
# only by a reader that knows the writer. Whether the probe itself arrived depends on which side matched
# first, so it is marked (PROBE_STEP) and the test allows it 0 or 1 times, ahead of the counted ones.
# Transient-local, deep enough for every sample: the bag then offers it, and the replay below publishes with
# it, so its reader gets every sample whichever side of that match comes first.
PROBE_STEP = 2**63
PUBLISHER = f"""
import sys, time, rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from vehicle_dcc_msgs.msg import ChamberPressures
count, rate = int(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = rclpy.create_node("test_publisher")
pub = node.create_publisher(ChamberPressures, "/corner/l1/pressure",
                            QoSProfile(depth=count + 1, reliability=ReliabilityPolicy.RELIABLE,
                                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
while pub.get_subscription_count() < 1:  # the writer matched the recorder's reader
    rclpy.spin_once(node, timeout_sec=0.02)
pub.publish(ChamberPressures(step={PROBE_STEP}))
while not pub.wait_for_all_acked(Duration(seconds=1)):  # ... and the reader the writer: it acknowledged
    pass
start = time.perf_counter()
for k in range(count):
    pub.publish(ChamberPressures(step=k, cap_pressure=1.0e6 + k, rod_pressure=2.0e6 - k))
    due = start + (k + 1) / rate
    while time.perf_counter() < due:  # pacing at the rate, not synchronisation
        time.sleep(0.0005)
while not pub.wait_for_all_acked(Duration(seconds=1)):  # the tail delivered before the writer goes
    pass
print(count, flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def test_recorder_writes_every_published_message_and_sigterm_finishes(tmp_path):
    bag, stats, ready = tmp_path / "rec", tmp_path / "stats.json", tmp_path / "ready"
    recorder = subprocess.Popen([sys.executable, "-m", "vehicle_dcc.ros.nodes.recording", str(bag),
                                 "--topics", "/corner/l1/pressure", "--stats-file", str(stats),
                                 "--ready-file", str(ready)])
    try:
        wait_for_file(ready, recorder)
        published = run_guarded([sys.executable, "-c", PUBLISHER, "750", "250"], env=fast_ack_environment())
        assert published.returncode == 0, published.stderr
        assert int(published.stdout.split()[-1]) == 750
    finally:
        recorder.send_signal(signal.SIGTERM)
        assert wait_guarded(recorder)[0] == 0
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as any_reader:
        msgs = [any_reader.deserialize(raw, c.msgtype) for c, _, raw in any_reader.messages()]
    probes = sum(m.step == PROBE_STEP for m in msgs)
    assert probes <= 1 and all(m.step == PROBE_STEP for m in msgs[:probes]), [m.step for m in msgs[:3]]
    counts = json.loads(stats.read_text())["topics"]["/corner/l1/pressure"]
    assert counts == {"received": 750 + probes, "written": 750 + probes, "failed": 0, "repeats": 0}
    reader = BagReader(bag)  # finished: summary present, no recovery needed
    assert (bag / "metadata.yaml").is_file()
    assert reader.message_count == 750 + probes
    assert [m.step for m in msgs[probes:]] == list(range(750))
    assert [m.rod_pressure for m in msgs[probes:]] == [2.0e6 - k for k in range(750)]
    qos = reader.topics["/corner/l1/pressure"].offered_qos_yaml
    assert "reliability: reliable" in qos and "durability: transient_local" in qos  # offered, from the graph
    stored = list(reader.messages())
    assert all(m.publish_time_ns <= m.log_time_ns for m in stored)  # source timestamp before reception
    # real reception times (no simulated clock here: the wall clock), in the order they came in
    log_times = [m.log_time_ns for m in stored]
    assert min(log_times) > 0 and log_times == sorted(log_times)
    # replay: the same bytes arrive at a subscriber in another process, in order. The replay offers what the
    # bag says was offered (transient-local), so the listener gets every sample whichever side matched first:
    # no --delay for the readers to match.
    listener = subprocess.Popen([sys.executable, "-c", LISTENER, str(tmp_path / "heard.json"), str(len(stored)),
                                 str(tmp_path / "listening"), str(tmp_path / "replayed")])
    try:
        wait_for_file(tmp_path / "listening", listener)
        played = run_guarded([sys.executable, "-m", "vehicle_dcc.cli", "replay", str(bag), "--rate", "5",
                              "--wait-for-subscribers", "1", "--delay", "0"])
        (tmp_path / "replayed").write_text("")
        assert played.returncode == 0, played.stderr
        assert wait_guarded(listener)[0] == 0
    finally:
        if listener.poll() is None:
            listener.kill()
    listened = json.loads((tmp_path / "heard.json").read_text())
    # (the replay's output and when the listener saw its writer go: what a failure needs to be told apart)
    assert listened["heard"] == [m.data.hex() for m in stored], (
        {k: v for k, v in listened.items() if k != "heard"}, len(listened["heard"]), played.stdout, played.stderr)


LISTENER = """
import json, sys, pathlib, rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from vehicle_dcc_msgs.msg import ChamberPressures
out, expected, ready, done = sys.argv[1], int(sys.argv[2]), pathlib.Path(sys.argv[3]), pathlib.Path(sys.argv[4])
rclpy.init()
node = rclpy.create_node("test_listener")
heard = []
sub = node.create_subscription(ChamberPressures, "/corner/l1/pressure", lambda data: heard.append(bytes(data).hex()),
                               QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                                          durability=DurabilityPolicy.TRANSIENT_LOCAL), raw=True)
ready.write_text("")
seen = False  # until every sample came, or the replay was seen and has gone (or has exited, seen or not)
while len(heard) < expected and not ((seen or done.exists()) and sub.get_publisher_count() == 0):
    seen = seen or sub.get_publisher_count() > 0
    rclpy.spin_once(node, timeout_sec=0.05)
when_gone = len(heard)
# What arrived before the writer left (the replay leaves once every sample is acknowledged, so all of it is in
# the reader's queue), taken until the queue is empty: a take that finds nothing is an empty queue, where a spin
# that brings nothing may only have woken for something else.
with sub.handle:
    while len(heard) < expected and (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
        heard.append(bytes(taken[0]).hex())
pathlib.Path(out).write_text(json.dumps({"heard": heard, "seen_writer": seen, "heard_when_writer_gone": when_gone}))
node.destroy_node()
rclpy.shutdown()
"""
