"""The logger's flow-control report (/imu_logger/written) as packed bytes against rclpy's own
serialization of std_msgs/Int64MultiArray, both ways, and the recorder's per-message bookkeeping."""
import subprocess
import sys

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Int64MultiArray, MultiArrayDimension, MultiArrayLayout

from vehicle_dcc.ros.nodes.recording import pack_written, read_written, step_topics

from proc_guard import run_guarded
from proc_wait import CpuIdle, fast_ack_environment, wait_guarded

REPORTS = [[-1], [0, 1, 2], [-1] * 26, list(range(26)), [2**62, -(2**62), 0, 7], [-1] * 50]


@pytest.mark.parametrize("newest", REPORTS)
def test_packed_report_deserializes_to_the_message_rclpy_would_send(newest):
    packed = pack_written(newest)
    assert list(deserialize_message(packed, Int64MultiArray).data) == newest
    assert len(packed) == len(serialize_message(Int64MultiArray(data=newest)))


@pytest.mark.parametrize("newest", REPORTS)
def test_rclpy_report_reads_back(newest):
    # rclpy leaves its buffer's bytes in the padding: the reader must not look at them
    assert read_written(serialize_message(Int64MultiArray(data=newest))) == newest


def test_a_report_of_the_real_step_topics_round_trips():
    for axles in (2, 3, 6):
        newest = [3 * i - 1 for i in range(len(step_topics(axles)))]
        assert read_written(pack_written(newest)) == newest


@pytest.mark.parametrize("data, words", [
    (b"", "0 bytes is not little-endian CDR"),
    (b"\x00\x00\x00\x00" + bytes(12), "not little-endian CDR"),
    (pack_written([1, 2, 3])[:-1], "cannot hold its 3 steps"),
    (serialize_message(Int64MultiArray(layout=MultiArrayLayout(dim=[MultiArrayDimension(label="x", size=1, stride=1)]),
                                       data=[1])),
     "1 layout dimensions"),
])
def test_a_malformed_report_is_named(data, words):
    with pytest.raises(ValueError, match=words):
        read_written(data)


@pytest.mark.parametrize("params, words", [
    (["receive_time:=wall"], "receive_time = 'wall': must be one of node, clock"),
    (["receive_time:=clock", "topic_regex:=/imu/data"], "receive_time = 'clock' needs /clock recorded"),
])
def test_a_bad_receive_time_is_one_line_naming_it(tmp_path, params, words):
    argv = [sys.executable, "-m", "vehicle_dcc.ros.nodes.imu_logger", "--ros-args", "-p", f"output:={tmp_path}/bag"]
    for p in params:
        argv += ["-p", p]
    proc = run_guarded(argv)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert words in proc.stderr and "Traceback" not in proc.stderr + proc.stdout


# The logger's readers exist before these writers (volatile: recording.subscription_qos had no offer), so a
# sample sent before a reader matched its writer is lost to it; get_subscription_count is only the writer's
# side. Step 0 goes first, alone: acknowledged, so every reader has matched its writer (a reader that does
# not know the writer acknowledges nothing). Whether that first copy arrived depends on which side matched
# first; step 0 is then sent again with the rest, and the logger, which writes a step once, counts the
# second copy as a repeat if the first came (received = written + repeats, 0 or 1 repeats).
LOGGER_PUBLISHER = """
import sys, time, rclpy
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from vehicle_dcc_msgs.msg import ChamberPressures, PlantState
count, with_state = int(sys.argv[1]), sys.argv[2] == "1"
rclpy.init()
node = rclpy.create_node("test_publisher")
qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
pressure = node.create_publisher(ChamberPressures, "/corner/l1/pressure", qos)
state = node.create_publisher(PlantState, "/plant/state", qos)
pubs = [pressure] + ([state] if with_state else [])

def send(k):
    stamp = divmod(k * 4_000_000, 1_000_000_000)
    msg = ChamberPressures(step=k, cap_pressure=1.0e6 + k, rod_pressure=2.0e6 - k)
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    pressure.publish(msg)
    if with_state and k % 3 != 2:  # some steps without their /plant/state: the rest comes by the timeout
        s = PlantState(step=k)
        s.header.stamp.sec, s.header.stamp.nanosec = stamp
        state.publish(s)

def all_acked():
    for p in pubs:
        while not p.wait_for_all_acked(Duration(seconds=1)):
            pass

while any(p.get_subscription_count() < 1 for p in pubs):  # the writers matched the logger's readers
    rclpy.spin_once(node, timeout_sec=0.02)
send(0)
all_acked()  # ... and the readers the writers
for k in range(count):
    send(k)
    time.sleep(0.002)  # pacing, not synchronisation
all_acked()  # the tail delivered before the writers go
node.destroy_node()
rclpy.shutdown()
"""


@pytest.mark.parametrize("paced", [True, False], ids=["waits-on-plant-state", "waits-on-every-reader"])
def test_the_logger_loop_records_every_message_and_reports_it(tmp_path, paced):
    """The logger's wait-set loop (ImuLoggerNode.spin) over real DDS: paced by /plant/state (some steps lack
    theirs, so the rest must come by the loop's timeout) or, with /plant/state not recorded, waiting on
    every reader; either way every message is written, the report names the newest step, SIGTERM finishes."""
    import json
    import signal

    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from vehicle_dcc.recording import BagReader

    count = 120
    bag, stats = tmp_path / "bag", tmp_path / "stats.json"
    argv = [sys.executable, "-m", "vehicle_dcc.ros.nodes.imu_logger", "--ros-args", "-p", f"output:={bag}",
            "-p", f"stats_file:={stats}", "-p", "receive_time:=node"]
    if not paced:
        argv += ["-p", "topic_regex:=/corner/l1/pressure"]
    logger = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    topics = step_topics(3)
    pressure_index = topics.index("corner/l1/pressure")
    reports: list[list[int]] = []
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("report_reader", context=context)
    node.create_subscription(Int64MultiArray, "/imu_logger/written", lambda d: reports.append(read_written(d)),
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE), raw=True)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        publisher = subprocess.Popen([sys.executable, "-c", LOGGER_PUBLISHER, str(count), "1" if paced else "0"],
                                     env=fast_ack_environment())
        # Hang guards on CPU time, not on the wall clock: the logger hangs if it uses no CPU for a minute, or
        # spins through 5 s of CPU without its report moving on.
        idle, progress = CpuIdle(logger), (None, 0.0)
        while not (reports and reports[-1][pressure_index] == count - 1):
            assert logger.poll() is None, f"the logger exited with {logger.returncode}: {logger.stdout.read()}"
            assert publisher.poll() in (None, 0), f"the publisher exited with {publisher.returncode}"
            assert not idle.hung(), f"the logger used no CPU for 60 s; its report: {reports[-1:]}"
            if (reports[-1:] or None) != progress[0]:
                progress = (reports[-1:], idle.used)
            assert idle.used - progress[1] < 5.0, f"the report never reached step {count - 1}: {reports[-1:]}"
            executor.spin_once(timeout_sec=0.05)
        assert wait_guarded(publisher)[0] == 0
    finally:
        logger.send_signal(signal.SIGTERM)
        _, out = wait_guarded(logger)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert logger.returncode == 0, out
    counts = json.loads(stats.read_text())
    pressure = counts["/corner/l1/pressure"]
    assert pressure["repeats"] in (0, 1), pressure  # step 0's first copy, when it came (LOGGER_PUBLISHER)
    assert pressure == {"received": count + pressure["repeats"], "written": count, "failed": 0,
                        "repeats": pressure["repeats"]}
    if paced:
        state = counts["/plant/state"]
        assert state["written"] == count - count // 3 and state["repeats"] in (0, 1), state
    reader = BagReader(bag)
    assert reader.topics["/corner/l1/pressure"].message_count == count
