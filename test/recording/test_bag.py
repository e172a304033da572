"""Bags: what vehicle_dcc writes is read back by readers no one here wrote (rosbags, mcap_ros2),
killed recordings are recovered, bad input fails with a message that says what could be read,
and a run's metrics and valve currents are reproduced from its bag alone.

The synthetic run below steps the core plant and corner controllers exactly as the engine does
and stores real CDR messages built by the nodes' own conversion functions, as the graph would.
"""
from __future__ import annotations

import dataclasses
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from proc_guard import run_guarded
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader as Rosbag2Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock

from vehicle_dcc import topics
from vehicle_dcc.commands.replay import verify_controller
from vehicle_dcc.commands.report import report_bag
from vehicle_dcc.control import CornerController
from vehicle_dcc.errors import BagError
from vehicle_dcc.model.plant import Plant
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.recording import (PLANT_STATE_TOPIC, BagReader, BagWriter, TopicSelection, bag_info, bag_runs,
                                   message_definition_text, plant_state, read_bag, record_from_bag, recover,
                                   run_metadata, scenario_name)
from vehicle_dcc.ros.nodes.common import period_ns, step_stamp
from vehicle_dcc.ros.nodes.convert import imu_message, measurement_messages, stamp, telemetry_message, valve_message
from vehicle_dcc.sim.engine import run_inproc
from vehicle_dcc.sim.metrics import MetricContext, compute_metrics

TYPES = {"pressure": "vehicle_dcc_msgs/msg/ChamberPressures", "stroke": "vehicle_dcc_msgs/msg/StrokeState",
         "valve_current": "vehicle_dcc_msgs/msg/ValveCommand", "telemetry": "vehicle_dcc_msgs/msg/CornerTelemetry"}
JAZZY = get_typestore(Stores.ROS2_JAZZY)


def record_synthetic_run(path: Path, *, duration_s: float = 1.0, tamper_step: int | None = None,
                         drop: frozenset = frozenset(), scenario_label: str | None = None,
                         controller_label: str = "dcc"):
    """Step plant + DCC corner controllers like engine.run_inproc and store every message a graph run
    would publish (plus /plant/state), except the (topic, step) pairs in ``drop`` (a lossy recorder).
    Returns (config, scenario, what was published per topic)."""
    config = load_config()
    scenario = dataclasses.replace(load_scenario("bump10"), duration_s=duration_s)
    plant = Plant(config, scenario, suspension="active")
    corners = config.vehicle.geometry.ids
    laws = [CornerController(c, config, "dcc") for c in corners]
    step_ns = period_ns(config)
    published: dict[str, list] = {}
    # scenario_label: what an older logger stored instead of the name (the orchestrator's temporary path)
    meta = run_metadata(scenario=scenario.name if scenario_label is None else scenario_label,
                        controller=controller_label, parameters=config.to_nested())
    with BagWriter(path, run_metadata=meta) as writer:
        for c in corners:
            for role, type_name in TYPES.items():
                writer.add_topic(topics.resolve(topics.corner_topics(c)[role]), type_name)
        writer.add_topic(topics.resolve(topics.IMU), "sensor_msgs/msg/Imu")
        writer.add_topic(topics.resolve(topics.CLOCK), "rosgraph_msgs/msg/Clock")
        writer.add_topic(topics.resolve(PLANT_STATE_TOPIC), plant_state.TYPE)

        def put(topic, msg, t_ns):
            published.setdefault(topic, []).append(msg)
            if (topic, plant.step) not in drop:  # bytes: already serialized, as plant_sim sends /plant/state
                writer.write(topic, msg if isinstance(msg, bytes) else serialize_message(msg), t_ns)

        while not plant.finished:
            k = plant.step
            t = stamp(step_stamp(k, step_ns))
            t_ns = 1_700_000_000_000_000_000 + k * step_ns
            put(topics.resolve(topics.CLOCK), Clock(clock=t), t_ns)
            put(topics.resolve(topics.IMU), imu_message(plant.imu_sample(), config.vehicle.gravity_m_s2, t), t_ns + 1)
            measurements = plant.corner_measurements()
            commands = [law.update(m) for law, m in zip(laws, measurements)]
            for i, (c, m, cmd) in enumerate(zip(corners, measurements, commands)):
                p_msg, s_msg = measurement_messages(m, c, t)
                put(topics.resolve(topics.corner_pressure(c)), p_msg, t_ns + 2 + i)
                put(topics.resolve(topics.corner_stroke(c)), s_msg, t_ns + 2 + i)
                valve = valve_message(cmd, c, t)
                valve.step = k
                if tamper_step == k and c == "l1":
                    valve.current = float(np.nextafter(valve.current, np.inf))  # one ulp off
                put(topics.resolve(topics.corner_valve_current(c)), valve, t_ns + 20 + i)
                telemetry = telemetry_message(cmd, c, t)
                telemetry.step = k
                put(topics.resolve(topics.corner_telemetry(c)), telemetry, t_ns + 20 + i)
            put(topics.resolve(PLANT_STATE_TOPIC),
                plant_state.pack(k, step_stamp(k, step_ns), plant.log_row(), commands, corners), t_ns + 40)
            plant.advance(np.array([cmd.current_a for cmd in commands]))
    return config, scenario, published


@pytest.fixture(scope="module")
def run_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("bags") / "run"
    config, scenario, published = record_synthetic_run(path)
    return path, config, scenario, published


def test_layout_is_a_rosbag2_directory(run_bag):
    path, *_ = run_bag
    assert sorted(p.name for p in path.iterdir()) == ["metadata.yaml", "run_0.mcap"]


def test_rosbags_reads_types_counts_and_values(run_bag):
    path, config, _, published = run_bag
    with AnyReader([path], default_typestore=JAZZY) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        assert counts == {t: len(v) for t, v in published.items()}
        assert types[topics.resolve(topics.IMU)] == "sensor_msgs/msg/Imu"
        assert types[topics.resolve(topics.corner_pressure("l1"))] == TYPES["pressure"]
        pressures = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()
                     if c.topic == topics.resolve(topics.corner_pressure("r2"))]
        imu = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages() if c.topic == topics.resolve(topics.IMU)]
    sent = published[topics.resolve(topics.corner_pressure("r2"))]
    assert [m.step for m in pressures] == [m.step for m in sent]
    assert [m.cap_pressure for m in pressures] == [m.cap_pressure for m in sent]
    assert [m.rod_pressure for m in pressures] == [m.rod_pressure for m in sent]
    assert [m.header.frame_id for m in pressures] == ["r2"] * len(sent)
    assert [m.linear_acceleration.z for m in imu] == [m.linear_acceleration.z for m in published[topics.resolve(topics.IMU)]]
    assert [m.orientation.y for m in imu] == [m.orientation.y for m in published[topics.resolve(topics.IMU)]]
    # The rosbag2 metadata.yaml path of rosbags (not the MCAP summary) agrees on the total.
    with Rosbag2Reader(path) as plain:
        assert plain.message_count == sum(len(v) for v in published.values())


def test_mcap_ros2_decodes_from_the_stored_schemas(run_bag):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path, _, _, published = run_bag
    decoded: dict[str, list] = {}
    with open(path / "run_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, _, ros_msg in reader.iter_decoded_messages():
            decoded.setdefault(channel.topic, []).append(ros_msg)
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            assert "offered_qos_profiles" in channel.metadata
    assert {t: len(v) for t, v in decoded.items()} == {t: len(v) for t, v in published.items()}
    valves = decoded[topics.resolve(topics.corner_valve_current("l2"))]
    assert [v.current for v in valves] == [v.current for v in published[topics.resolve(topics.corner_valve_current("l2"))]]
    clocks = decoded[topics.resolve(topics.CLOCK)]
    assert [(c.clock.sec, c.clock.nanosec) for c in clocks] == [
        (c.clock.sec, c.clock.nanosec) for c in published[topics.resolve(topics.CLOCK)]]


def test_schema_text_carries_every_dependency_once_and_parses_like_jazzy():
    text = message_definition_text("sensor_msgs/msg/Imu")
    for dep in ("geometry_msgs/Quaternion", "geometry_msgs/Vector3", "std_msgs/Header", "builtin_interfaces/Time"):
        assert text.count(f"\nMSG: {dep}\n") == 1, dep
    assert text.count("=" * 80) == 4
    parsed = get_types_from_msg(text, "sensor_msgs/msg/Imu")
    assert set(parsed) == {"sensor_msgs/msg/Imu", "geometry_msgs/msg/Quaternion", "geometry_msgs/msg/Vector3",
                           "std_msgs/msg/Header", "builtin_interfaces/msg/Time"}
    # Field names and types as rosbags' own Jazzy store knows them (an independent source).
    ours = [name for name, _ in parsed["sensor_msgs/msg/Imu"][1]]
    theirs = [name for name, _ in JAZZY.fielddefs["sensor_msgs/msg/Imu"][1]]
    assert ours == theirs


def test_report_from_bag_equals_live_metrics(run_bag):
    path, config, scenario, _ = run_bag
    record, _, metadata = record_from_bag(path)
    live = run_inproc(config, scenario, "dcc")
    assert metadata["controller"] == "dcc" and metadata["scenario"] == "bump10"
    # the report's context: parameters and scenario (its speed) from the bag alone
    payload, _ = report_bag(path)
    assert payload["metrics"] == live.metrics
    assert compute_metrics(record, MetricContext.from_config(config, scenario)) == live.metrics
    for key, values in live.record.signals.items():
        assert np.array_equal(record.signals[key], values, equal_nan=True), key


def test_verify_controller_reproduces_valve_currents_bit_for_bit(run_bag):
    path, *_ = run_bag
    result = verify_controller(path, "l1")
    assert result.ok and result.compared == 250 and result.matches == 250 and not result.unanswered_steps


def test_verify_controller_catches_one_ulp(tmp_path):
    record_synthetic_run(tmp_path / "run", duration_s=0.2, tamper_step=20)
    result = verify_controller(tmp_path / "run", "l1")
    # The law runs on the recorded inputs, so only the tampered answer differs.
    assert not result.ok
    assert [m["step"] for m in result.mismatches] == [20] and result.matches == 49


def test_verify_controller_names_missing_input_steps_instead_of_mismatches(tmp_path):
    record_synthetic_run(tmp_path / "run", duration_s=0.4, drop=frozenset({(topics.resolve(topics.corner_pressure("l1")), 30),
                                                                           (topics.resolve(topics.corner_pressure("l1")), 61)}))
    result = verify_controller(tmp_path / "run", "l1")
    assert not result.ok
    assert result.missing_inputs == {topics.resolve(topics.corner_pressure("l1")): [30, 61]}
    # compared up to the gap, where the law's state is still the recorded one; nothing after it
    assert result.mismatches == [] and result.compared == result.matches == 30


def test_step_of_each_recorded_message_read_from_its_bytes_matches_the_decoded_message(run_bag):
    from vehicle_dcc.recording.completeness import message_step

    path, config, _, published = run_bag
    reader = BagReader(path)
    step_ns = period_ns(config)
    seen = 0
    for msg, decoded in reader.decoded():
        if hasattr(decoded, "step"):  # our messages, /plant/state (PlantState) among them
            truth = int(decoded.step)
        else:
            stamp_of = decoded.clock if msg.topic == topics.resolve(topics.CLOCK) else decoded.header.stamp
            truth = (stamp_of.sec * 10**9 + stamp_of.nanosec) // step_ns
        assert message_step(msg.type_name, msg.data, step_ns) == truth, msg.topic
        seen += 1
    assert seen == sum(len(v) for v in published.values())


def test_a_resent_message_with_other_padding_bytes_is_the_same_message():
    from rclpy.serialization import deserialize_message
    from vehicle_dcc_msgs.msg import ChamberPressures

    from vehicle_dcc.recording.completeness import same_message

    msg = ChamberPressures(step=3, cap_pressure=float("nan"), rod_pressure=2.0e6)
    msg.header.frame_id = "l1"
    original = serialize_message(msg)
    data = bytearray(original)
    data[4 + 12 + 3] ^= 0xFF  # the padding byte after "l1\0", before the 8-aligned step
    assert bytes(data) != original
    first, again = deserialize_message(original, ChamberPressures), deserialize_message(bytes(data), ChamberPressures)
    assert same_message(first, again)  # NaN included: floats compare bit for bit
    other = deserialize_message(serialize_message(ChamberPressures(step=3, cap_pressure=1.0)), ChamberPressures)
    assert not same_message(first, other)
    imu = imu_message(Plant(load_config(), load_scenario("convex10"), suspension="passive").imu_sample(), 9.81,
                      stamp((0, 4_000_000)))
    assert same_message(imu, deserialize_message(serialize_message(imu), type(imu)))
    imu2 = deserialize_message(serialize_message(imu), type(imu))
    imu2.orientation_covariance[4] = 1e-9
    assert not same_message(imu, imu2)


def test_completeness_check_names_the_topics_and_steps_a_bag_lacks(tmp_path):
    from vehicle_dcc.recording.completeness import bag_steps, compare, ranges

    lost = {(topics.resolve(topics.corner_stroke("r2")), 7), (topics.resolve(topics.corner_stroke("r2")), 8), (topics.resolve(PLANT_STATE_TOPIC), 40)}
    config, _, published = record_synthetic_run(tmp_path / "run", duration_s=0.2, drop=frozenset(lost))
    step_ns = period_ns(config)
    sent = {t: ranges(range(len(msgs))) for t, msgs in published.items()}  # one message per step, 0..49
    check = compare(sent, bag_steps(tmp_path / "run", step_ns, sent))
    assert check["complete"] is False
    assert check["missing"] == {topics.resolve(PLANT_STATE_TOPIC): {"count": 1, "steps": [40]},
                                topics.resolve(topics.corner_stroke("r2")): {"count": 2, "steps": [7, 8]}}
    assert "/corner/r2/stroke lacks 2 step(s) [7, 8]" in check["summary"]
    with pytest.raises(BagError, match=r"/plant/state lacks steps \[40\]"):
        record_from_bag(tmp_path / "run")  # `report` names the missing step too


def test_completeness_check_counts_an_unfinished_file_as_far_as_it_reads(run_bag, tmp_path):
    from vehicle_dcc.recording.completeness import bag_steps, compare, ranges

    path, config, _, published = run_bag
    damaged = tmp_path / "damaged"
    shutil.copytree(path, damaged)
    with open(damaged / "run_0.mcap", "r+b") as f:
        f.truncate(int((damaged / "run_0.mcap").stat().st_size * 0.6))
    sent = {t: ranges(range(len(msgs))) for t, msgs in published.items()}
    counts = bag_steps(damaged, period_ns(config), sent)
    check = compare(sent, counts)
    assert not check["complete"] and set(check["missing"]) == set(sent)
    assert 0 < sum(len(c) for c in counts.values()) < sum(len(v) for v in published.values())
    assert (damaged / "run_0.mcap").stat().st_size == int((path / "run_0.mcap").stat().st_size * 0.6)  # untouched


def test_truncated_bag_says_how_many_messages_and_recovers(run_bag, tmp_path):
    path, *_ = run_bag
    damaged = tmp_path / "damaged"
    shutil.copytree(path, damaged)
    file = damaged / "run_0.mcap"
    size = file.stat().st_size
    with open(file, "r+b") as f:
        f.truncate(int(size * 0.6))
    with pytest.raises(BagError, match=r"truncated or corrupt .*: (\d+) messages can be read") as err:
        BagReader(damaged)
    import re

    readable = int(re.search(r"(\d+) messages can be read", str(err.value)).group(1))
    total = BagReader(path).message_count
    assert 0 < readable < total
    reports = recover(damaged)
    assert [r.messages for r in reports] == [readable]
    assert (damaged / "run_0.mcap.truncated").is_file()
    recovered = list(read_bag(damaged))
    assert len(recovered) == readable
    original = {(m.topic, m.log_time_ns): m.data for m in read_bag(path)}
    assert all(original[(m.topic, m.log_time_ns)] == m.data for m in recovered)
    assert BagReader(damaged).run_metadata["controller"] == "dcc"  # written first, survives
    with AnyReader([damaged], default_typestore=JAZZY) as reader:
        assert sum(c.msgcount for c in reader.connections) == readable


def test_hard_killed_writer_is_recoverable(tmp_path):
    script = f"""
import os, signal
from rclpy.serialization import serialize_message
from vehicle_dcc_msgs.msg import ChamberPressures
from vehicle_dcc.recording import BagWriter
w = BagWriter({str(tmp_path / 'bag')!r}, chunk_size_bytes=8192)
w.add_topic('/p', 'vehicle_dcc_msgs/msg/ChamberPressures')
for k in range(5000):
    w.write('/p', serialize_message(ChamberPressures(step=k)), k)
os.kill(os.getpid(), signal.SIGKILL)
"""
    proc = run_guarded([sys.executable, "-c", script])
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    with pytest.raises(BagError, match="messages can be read"):
        BagReader(tmp_path / "bag")
    (report,) = recover(tmp_path / "bag")
    steps = [m.log_time_ns for m in read_bag(tmp_path / "bag")]
    # Every finished chunk survives: all but the last partial chunk (< 8 KiB of ~50-byte messages).
    assert report.messages == len(steps) and 5000 - 200 < len(steps) < 5000
    assert steps == list(range(len(steps)))


def test_restarted_writer_appends_a_file_and_readers_see_both(tmp_path):
    for start in (0, 1000):
        with BagWriter(tmp_path / "run") as w:
            w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
            for k in range(10):
                w.write("/clock", serialize_message(Clock()), start + k)
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["metadata.yaml", "run_0.mcap", "run_1.mcap"]
    assert [m.log_time_ns for m in read_bag(tmp_path / "run")] == [*range(10), *range(1000, 1010)]
    with Rosbag2Reader(tmp_path / "run") as reader:
        assert reader.message_count == 20


def test_not_mcap_unknown_topic_and_bad_arguments_are_clear_errors(tmp_path, run_bag):
    path, *_ = run_bag
    text = tmp_path / "notes.mcap"
    text.write_text("just text")
    with pytest.raises(BagError, match="is not an MCAP file"):
        BagReader(text)
    with pytest.raises(BagError, match=r"topic\(s\) /nope not in bag"):
        BagReader(path, topics=["/nope"])
    with pytest.raises(BagError, match="no bag at"):
        BagReader(tmp_path / "missing")
    with pytest.raises(BagError, match="compression 'gzip' unknown"):
        BagWriter(tmp_path / "x", compression="gzip")
    with BagWriter(tmp_path / "y") as w:
        with pytest.raises(BagError, match="was not declared"):
            w.write("/undeclared", b"\x00\x01\x00\x00", 0)
    with pytest.raises(BagError, match="not a valid regular expression"):
        TopicSelection(regex="(")
    with pytest.raises(BagError, match="has no corner controller"):
        record = tmp_path / "hps"
        with BagWriter(record, run_metadata=run_metadata(scenario="bump10", controller="hps",
                                                         parameters=load_config().to_nested())) as w:
            pass
        verify_controller(record, "l1")


def test_topic_selection_by_name_and_regex(tmp_path):
    selection = TopicSelection(names=("/imu",), regex=r"/corner/l1/.*", exclude_regex=r".*/telemetry")
    with BagWriter(tmp_path / "sel", selection=selection) as w:
        declared = {t: w.add_topic(t, ty) for t, ty in [
            ("/imu", "sensor_msgs/msg/Imu"), ("/corner/l1/pressure", TYPES["pressure"]),
            ("/corner/l1/telemetry", TYPES["telemetry"]), ("/corner/r1/pressure", TYPES["pressure"])]}
    assert declared == {"/imu": True, "/corner/l1/pressure": True, "/corner/l1/telemetry": False,
                        "/corner/r1/pressure": False}


def test_cli_report_and_bag_info(run_bag, tmp_path):
    path, *_ = run_bag
    out = tmp_path / "m.json"
    proc = run_guarded([sys.executable, "-m", "vehicle_dcc.cli", "report", str(path), "--json", str(out)])
    assert proc.returncode == 0, proc.stderr
    import json

    assert json.loads(out.read_text())["engine"] == "bag"
    proc = run_guarded([sys.executable, "-m", "vehicle_dcc.cli", "replay", str(tmp_path / "nothing")])
    assert proc.returncode == 2 and "no bag at" in proc.stderr and "Traceback" not in proc.stderr


def _write_clock_messages(writer: BagWriter, count: int, spacing_ns: int) -> list[int]:
    writer.add_topic(topics.resolve(topics.CLOCK), "rosgraph_msgs/msg/Clock")
    writer.add_topic(topics.resolve(topics.IMU), "sensor_msgs/msg/Imu")
    stamps = []
    for k in range(count):
        t_ns = 1_700_000_000_000_000_000 + k * spacing_ns
        writer.write(topics.resolve(topics.CLOCK), serialize_message(Clock(clock=stamp(divmod(k * spacing_ns, 10**9)))), t_ns)
        stamps.append(t_ns)
    return stamps


def test_a_bag_split_by_duration_reads_back_whole_and_every_file_stands_alone(tmp_path):
    bag = tmp_path / "split"
    with BagWriter(bag, max_file_duration_s=1.0, chunk_size_bytes=4096) as writer:
        stamps = _write_clock_messages(writer, 1000, 4_000_000)  # 4 s of /clock at 250 Hz
        assert writer.message_count == 1000
    names = [p.name for p in writer.files]
    assert names == ["split_0.mcap", "split_1.mcap", "split_2.mcap", "split_3.mcap"]
    reader = BagReader(bag)
    assert [m.log_time_ns for m in reader.messages()] == stamps  # nothing lost or doubled at a split
    for path in writer.files:  # each file is a finished bag of its own, with every declared topic
        alone = BagReader(path)
        assert set(alone.topics) == {topics.resolve(topics.CLOCK), topics.resolve(topics.IMU)}
        assert 0 < alone.message_count <= 251
    import yaml  # noqa: PLC0415

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["relative_file_paths"] == names and info["message_count"] == 1000
    with Rosbag2Reader(bag) as listed:  # rosbags reads the split bag through metadata.yaml
        assert listed.message_count == 1000
        assert sum(1 for _ in listed.messages()) == 1000


def test_a_bag_split_by_size_keeps_files_near_the_limit(tmp_path):
    with BagWriter(tmp_path / "bysize", max_file_bytes=64 * 1024, chunk_size_bytes=4096,
                   compression="none") as writer:
        _write_clock_messages(writer, 5000, 4_000_000)
    sizes = [p.stat().st_size for p in writer.files]
    assert len(sizes) > 2
    assert all(size < 64 * 1024 + 16 * 1024 for size in sizes)  # at most a chunk and a summary beyond
    assert BagReader(tmp_path / "bysize").message_count == 5000


@pytest.mark.parametrize("kwargs, needle", [
    ({"max_file_bytes": -1}, "max_file_bytes = -1"),
    ({"max_file_bytes": 1.5}, "max_file_bytes = 1.5"),
    ({"max_file_bytes": True}, "max_file_bytes = True"),
    ({"max_file_duration_s": float("nan")}, "max_file_duration_s = nan"),
    ({"max_file_duration_s": -2.0}, "max_file_duration_s = -2.0"),
])
def test_bad_split_limits_are_rejected_by_name(tmp_path, kwargs, needle):
    with pytest.raises(BagError, match=needle):
        BagWriter(tmp_path / "bad", **kwargs)
    assert not list((tmp_path).glob("bad/*.mcap"))  # nothing created


def test_a_single_file_bag_cannot_be_split(tmp_path):
    with pytest.raises(BagError, match="single-file bag cannot be split"):
        BagWriter(tmp_path / "one.mcap", max_file_duration_s=60.0)


def _cli(*argv: str) -> subprocess.CompletedProcess:
    # Guarded by the child's CPU use, not wall time: report --plots once ran out of a 120 s timeout at
    # load average 35 while still plotting (test/proc_guard.py).
    return run_guarded([sys.executable, "-m", "vehicle_dcc.cli", *argv])


def test_bag_info_shows_size_duration_start_and_per_topic_count_and_rate(run_bag):
    path, config, _, published = run_bag
    info = bag_info(path)
    period = config.simulation.control_period_s
    steps = len(published[topics.resolve(topics.IMU)])
    assert info.size_bytes == sum(p.stat().st_size for p in path.iterdir())
    # the synthetic run stamps step k at t0 + k * period (+ a few ns per topic inside the step)
    assert info.duration_s == pytest.approx((steps - 1) * period, abs=1e-6)
    imu = next(t for t in info.topics if t.topic == topics.resolve(topics.IMU))
    assert info.rate_hz(imu) == pytest.approx(1.0 / period, rel=1e-5)
    proc = _cli("bag", "info", str(path))
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for field in ("Bag size:", "Duration:", "Start:", "End:", "Messages:", "Recorded:"):
        assert field in out, field
    assert f"Messages:          {sum(len(v) for v in published.values())}" in out
    assert "UTC" in out.split("Start:")[1].splitlines()[0]  # a wall-clock stamp, not simulated time
    line = next(l for l in out.splitlines() if f" {topics.resolve(topics.IMU)} " in l)
    assert line.split()[-2:] == [str(steps), f"{1.0 / period:.2f}"]


def test_a_directory_of_old_bare_mcap_files_is_reported_run_by_run(tmp_path):
    """compare --record before bag directories: DIR/<scenario>_<controller>.mcap, no metadata.yaml, and a
    logger that stored the orchestrator's temporary scenario path. Each file is its own run; the plots
    stay inside --plots; a reader over the whole directory says it holds several runs."""
    old = tmp_path / "old_compare"
    old.mkdir()
    temp_path = "/tmp/vehicle_dcc_run_k2j4/scenario.yaml"
    for controller in ("hps", "dcc"):
        record_synthetic_run(old / f"convex10_{controller}.mcap", duration_s=0.2, scenario_label=temp_path,
                             controller_label=controller)
    assert bag_runs(old) == [old / "convex10_dcc.mcap", old / "convex10_hps.mcap"]
    with pytest.raises(BagError, match="holds the recordings of different runs"):
        BagReader(old)
    plots = tmp_path / "figures"
    proc = _cli("report", str(old), "--json", str(tmp_path / "r.json"), "--plots", str(plots))
    assert proc.returncode == 0, proc.stderr
    import json

    runs = json.loads((tmp_path / "r.json").read_text())["runs"]
    assert [r["controller"] for r in runs] == ["dcc", "hps"]
    assert [r["scenario"] for r in runs] == ["", ""]  # the temporary path names no scenario
    written = sorted(p.name for p in plots.iterdir())
    assert len(written) == 4 and all(n.startswith("run_") for n in written), written
    assert not Path(temp_path).parent.exists()
    proc = _cli("bag", "info", str(old))
    assert proc.returncode == 0 and proc.stdout.count("Bag:") == 2, proc.stderr


def test_scenario_name_of_old_and_new_metadata():
    assert scenario_name({"scenario": "convex10"}) == "convex10"
    assert scenario_name({"scenario": "/home/u/roads/my_road.yaml"}) == "my_road"
    assert scenario_name({"scenario": "/tmp/vehicle_dcc_run_x1/scenario.yaml"}) == ""
    assert scenario_name({"scenario": "bump10", "scenario_yaml": "name: bump10\n"}) == "bump10"


def test_figure_files_stay_in_the_plots_directory_whatever_the_scenario_name(run_bag, tmp_path):
    path, *_ = run_bag
    record, _, _ = record_from_bag(path)
    from vehicle_dcc.report.plots import file_stem, write_comparison_plots

    assert file_stem("/tmp/vehicle_dcc_run_x/scenario.yaml") == "scenario.yaml"
    assert file_stem("../../etc/x y") == "x_y"
    written = write_comparison_plots({"dcc": record}, tmp_path / "p", "/abs/olé", fmt="svg")
    assert [p.parent for p in written] == [tmp_path / "p"] * 4
    assert all(p.suffix == ".svg" and p.stat().st_size > 0 for p in written)
