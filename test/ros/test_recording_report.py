"""The logger's flow-control report (/imu_logger/written) as packed bytes against rclpy's own
serialization of std_msgs/Int64MultiArray, both ways, and the recorder's per-message bookkeeping."""
import subprocess
import sys

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Int64MultiArray, MultiArrayDimension, MultiArrayLayout

from vehicle_dcc.ros.nodes.recording import pack_written, read_written, step_topics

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
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert words in proc.stderr and "Traceback" not in proc.stderr + proc.stdout
