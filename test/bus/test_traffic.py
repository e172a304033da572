"""Traffic classification and aggregation (pure), the raw-stamp reader of the meter, and one real
bus-traffic run on the ROS graph with one network namespace per ECU."""
from __future__ import annotations

import os
import struct

import pytest

from vehicle_dcc import topics
from vehicle_dcc.bus.traffic import TopicCount, classify, counts_from_json, summarize
from vehicle_dcc.errors import ConfigError


def test_classification_follows_the_prototype_wiring():
    assert classify("/corner/l1/pressure", "dcc") == "corner_local"
    assert classify("/corner/l1/valve_current", "centralized") == "corner_local"
    assert classify("/corner/l1/stroke_reference", "centralized") == "bus_control"
    assert classify("/corner/l1/telemetry", "dcc") == "bus_monitoring"
    assert classify(topics.IMU, "centralized") == "bus_control"
    assert classify(topics.IMU, "dcc") == "bus_monitoring"
    # a namespaced truck's graph names, classified in its namespace; another truck's are none of its control
    assert classify("/truck2/corner/l1/stroke_reference", "centralized", "/truck2") == "bus_control"
    assert classify("/truck2/clock", "dcc", "/truck2") == "infrastructure"
    assert classify("/truck1/corner/l1/pressure", "dcc", "/truck2") == "bus_monitoring"
    for t in ("/clock", "/rosout", "/parameter_events"):
        assert classify(t, "dcc") == "infrastructure"
    with pytest.raises(ConfigError, match="architecture"):
        classify("/imu", "mpid")


def test_summary_sums_by_hand():
    counts = {
        "/imu": TopicCount(500, 500 * 324),
        "/corner/l1/stroke_reference": TopicCount(500, 500 * 64),
        "/corner/l1/telemetry": TopicCount(500, 500 * 96),
        "/corner/l1/pressure": TopicCount(500, 500 * 44),
        "/clock": TopicCount(500, 500 * 12),
    }
    s = summarize(counts, "centralized", 2.0)
    assert s["control_bus_bytes_per_s"] == pytest.approx(250 * (324 + 64))
    assert s["bus_bytes_per_s"] == pytest.approx(250 * (324 + 64 + 96))
    assert s["bus_msgs_per_s"] == pytest.approx(750)
    assert s["corner_local_bytes_per_s"] == pytest.approx(250 * 44)
    assert s["infrastructure_bytes_per_s"] == pytest.approx(250 * 12)
    d = summarize(counts, "dcc", 2.0)
    # same counts, but for DCC the IMU is only monitoring (a stray reference topic would still be control)
    assert d["control_bus_bytes_per_s"] == pytest.approx(250 * 64)
    assert d["per_topic"]["/imu"]["link"] == "bus_monitoring"


def test_bad_counts_and_windows_are_refused():
    with pytest.raises(ConfigError, match="window"):
        summarize({}, "dcc", 0.0)
    with pytest.raises(ConfigError, match="negative"):
        TopicCount(-1, 0)
    with pytest.raises(ConfigError, match="malformed"):
        counts_from_json({"/imu": {"messages": 3}})


def test_leading_stamp_is_read_from_raw_cdr_like_a_deserializer_would():
    from rclpy.serialization import serialize_message
    from vehicle_dcc_msgs.msg import StrokeState

    from vehicle_dcc.ros.nodes.traffic_meter import leading_stamp_s

    msg = StrokeState(step=7, stroke=0.01)
    msg.header.stamp.sec = 12
    msg.header.stamp.nanosec = 500_000_000
    data = serialize_message(msg)
    assert leading_stamp_s(data) == pytest.approx(12.5)
    big_endian = bytes([0, 0, 0, 0]) + struct.pack(">iI", 3, 250_000_000)
    assert leading_stamp_s(big_endian) == pytest.approx(3.25)
    assert leading_stamp_s(b"\x00\x01\x00\x00") is None


def test_bus_traffic_on_the_graph_with_one_namespace_per_ecu(tmp_path):
    from vehicle_dcc.bus import can as can_bus
    from vehicle_dcc.bus import netns
    from vehicle_dcc.commands import bus_traffic
    from vehicle_dcc.model.scenarios import load_scenario, with_duration
    from vehicle_dcc.ros import traffic_runs

    assert netns.available() is None
    environ = dict(os.environ)
    scenario = traffic_runs.scenario_file(with_duration(load_scenario("unpaved30"), 0.8, 0.004), tmp_path)
    measured = traffic_runs.measure_run(2, "centralized", scenario, timing="lockstep", wire=True, netns_mode=True,
                                        run_dir=tmp_path / "run", warmup_s=0.4)
    assert dict(os.environ) == environ  # the wire settings went to the worker's environment, not into this one
    entry = bus_traffic.run_entry(2, "centralized", measured, cycle_s=0.004, bitrate=500_000)
    assert entry["steps"] == 200
    per_topic = entry["per_topic"]
    # the window [0.4, 0.8) s holds exactly 100 control steps of every per-step topic
    for corner in ("l1", "r1", "l2", "r2"):
        assert per_topic[topics.resolve(topics.corner_stroke_reference(corner))]["messages"] == 100
        assert per_topic[topics.resolve(topics.corner_telemetry(corner))]["messages"] == 100
    assert per_topic[topics.resolve(topics.IMU)]["messages"] == 100
    assert entry["control_bus_bytes_per_s"] == pytest.approx(
        sum(per_topic[t]["payload_bytes"] for t in per_topic if per_topic[t]["link"] == "bus_control") / 0.4)
    hosts = measured["wire"]["per_host"]
    assert set(hosts) == {"plant", "central", "monitor", "l1", "r1", "l2", "r2"}
    # the central node sent 4 references per step over its eth0 for 200 steps: at least their payload
    assert hosts["central"]["tx_bytes"] > 4 * 200 * per_topic[topics.resolve(topics.corner_stroke_reference("l1"))]["payload_bytes"] / 100
    assert entry["wire_bytes_per_s"] > entry["bus_bytes_per_s"]
    assert entry["can_frames_per_cycle"] == can_bus.bus_load("centralized", 2).control_frames == 9
    mine = f"{netns.NAME_PREFIX}-{os.getpid()}-"
    assert not [n for n in netns.list_namespaces() if n.startswith(mine)]  # the run removed its namespaces


def _layout_result() -> dict:
    """bus-traffic results for 2-6 axles with graph-side rates scaled from the CAN schedule: any
    positive numbers serve a layout check."""
    from vehicle_dcc.bus import can as can_bus

    runs = []
    for axles in (2, 3, 4, 5, 6):
        for arch in ("dcc", "centralized"):
            load = can_bus.bus_load(arch, axles)
            frames = load.control_frames + axles
            runs.append({"axles": axles, "architecture": arch, **load.as_dict(),
                         "control_bus_bytes_per_s": 250.0 * 8 * load.control_frames,
                         "bus_bytes_per_s": 250.0 * 8 * frames, "wire_bytes_per_s": 4e4 + 1e3 * frames})
    return {"runs": runs, "can_load_limit_pct": 50.0, "can_bitrate_bit_s": 500_000, "wire_mode": "lo tx bytes"}


def test_bus_figure_has_whole_axle_ticks_axes_from_zero_legends_off_the_data_and_a_named_100_percent_line():
    from vehicle_dcc.report.traffic import bus_figure

    fig = bus_figure(_layout_result())
    try:
        for ax in fig.axes:
            assert list(ax.get_xticks()) == [2, 3, 4, 5, 6]
            assert ax.get_ylim()[0] == 0.0
            legend = ax.get_legend()
            # the legend box lies below the axes, not over the lines
            fig.canvas.draw()
            box = legend.get_window_extent()
            assert box.y1 <= ax.get_window_extent().y0
        capacity = [line for line in fig.axes[2].get_lines() if line.get_label() == "bus capacity (100 %)"]
        assert len(capacity) == 1 and list(capacity[0].get_ydata()) == [100.0, 100.0]
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)


def test_bus_figure_is_written_in_the_format_asked_for_and_a_bad_format_is_named(tmp_path):
    from vehicle_dcc.report.traffic import plot
    from vehicle_dcc.errors import ConfigError

    svg = plot(_layout_result(), tmp_path, "svg")
    assert svg == tmp_path / "bus_traffic.svg" and b"<svg" in svg.read_bytes()[:400]
    assert plot(_layout_result(), tmp_path, "pdf").read_bytes().startswith(b"%PDF")
    with pytest.raises(ConfigError, match="'bmp'"):
        plot(_layout_result(), tmp_path, "bmp")
