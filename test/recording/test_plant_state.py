"""/plant/state as vehicle_dcc_msgs/PlantState: every record signal named, the packed bytes against rclpy's
serialization, and bags of the previous version (std_msgs/Float64MultiArray) still loading."""
from __future__ import annotations

import json
import math
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from vehicle_dcc_msgs.msg import BodyState, CornerState, PlantState

from vehicle_dcc import topics
from vehicle_dcc.control import CornerController
from vehicle_dcc.errors import BagError
from vehicle_dcc.model.plant import LOG_ARRAYS, LOG_SCALARS, Plant
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.recording import BagReader, BagWriter, plant_state, record_from_bag, run_metadata
from vehicle_dcc.recording.completeness import message_step, same_message
from vehicle_dcc.ros.nodes.recording import plant_state_message
from vehicle_dcc.signals import CornerCommand
from vehicle_dcc.sim.engine import COMMAND_FIELDS

# Made by the previous version (commit f2503c7, /plant/state as std_msgs/Float64MultiArray) with
# test_bag.record_synthetic_run(path, duration_s=0.1): 25 steps of bump10 under DCC, every topic.
LEGACY_BAG = Path(__file__).resolve().parents[1] / "data" / "legacy_float64multiarray_state"
VALUES = [0.0, -0.0, 1.0e-310, 6.123456789e6, -2.5e-3, math.inf, -math.inf, math.nan, 1.7976931348623157e308]


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


def test_every_record_signal_has_a_named_field_and_every_field_is_a_record_signal():
    assert {k for k, _ in [plant_state.TIME_FIELD, *plant_state.BODY_FIELDS]} == set(LOG_SCALARS)
    assert [k for k, _ in plant_state.CORNER_FIELDS] == list(LOG_ARRAYS)
    assert {k for k, _, _ in plant_state.COMMAND_FIELDS} == {k for k, _, _ in COMMAND_FIELDS}
    # the message holds these fields and nothing else (no unnamed or unfilled value)
    assert list(PlantState.get_fields_and_field_types()) == ["header", "step", "time", "commanded", "body", "corners"]
    assert list(BodyState.get_fields_and_field_types()) == [name for _, name in plant_state.BODY_FIELDS]
    assert list(CornerState.get_fields_and_field_types()) == (
        ["id"] + [name for _, name in plant_state.CORNER_FIELDS] + [name for _, _, name in plant_state.COMMAND_FIELDS])
    # every real value is float64, so the record survives the bag bit for bit
    types = {**BodyState.get_fields_and_field_types(), **CornerState.get_fields_and_field_types()}
    assert {t for f, t in types.items() if f not in ("id", "saturated", "fallback", "faults")} == {"double"}
    assert PlantState.get_fields_and_field_types()["time"] == "double"


def _row(n: int, values: list[float], shift: int) -> dict:
    pick = [values[(shift + j) % len(values)] for j in range(len(LOG_SCALARS) + len(LOG_ARRAYS) * n)]
    row = {key: pick[i] for i, key in enumerate(LOG_SCALARS)}
    for j, key in enumerate(LOG_ARRAYS):
        start = len(LOG_SCALARS) + j * n
        row[key] = np.array(pick[start:start + n])
    return row


def _commands(n: int, values: list[float], shift: int) -> list[CornerCommand]:
    v = [values[(shift + j) % len(values)] for j in range(5 * n)]
    return [CornerCommand(step=0, current_a=v[5 * i], saturated=bool(i % 2), fallback=i == 1, mode=0,
                          actuator_force_n=0.0, force_error_n=v[5 * i + 1], stroke_reference_m=v[5 * i + 2],
                          stroke_reference_rate_m_s=0.0, sliding_variable=v[5 * i + 3],
                          disturbance_estimate=v[5 * i + 4], faults=(0xFFFF if i == 0 else 0x0101 * i))
            for i in range(n)]


# every padding length after a corner id (the ids are variable-length strings) and 2 to 6 axles
CORNER_SETS = [("l1", "r1", "l2", "r2"), ("l1", "r1", "l2", "r2", "l3", "r3"),
               tuple(f"{s}{a}" for a in range(1, 7) for s in "lr"), ("", "a", "abcdefg", "abcdefgh", "x" * 13)]


@pytest.mark.parametrize("corners", CORNER_SETS)
@pytest.mark.parametrize("with_commands", [True, False])
def test_packed_bytes_are_the_message_rclpy_would_send(corners, with_commands):
    n = len(corners)
    for shift in range(len(VALUES)):
        row = _row(n, VALUES, shift)
        commands = _commands(n, VALUES, shift) if with_commands else None
        stamp = (12345 + shift, 999_999_999 - shift)
        packed = plant_state.pack(2**40 + shift, stamp, row, commands, corners)
        expected = plant_state_message(2**40 + shift, row, commands, corners, stamp)
        assert same_message(deserialize_message(packed, PlantState), expected)
        assert len(packed) == len(serialize_message(expected))  # no trailing bytes either way
        assert message_step(plant_state.TYPE, packed, 4_000_000) == 2**40 + shift


@pytest.mark.parametrize("with_commands", [True, False])
def test_the_row_read_back_from_a_message_is_the_row_bit_for_bit(with_commands):
    corners = ("l1", "r1", "l2", "r2", "l3", "r3")
    row = _row(6, VALUES, 3)
    commands = _commands(6, VALUES, 5) if with_commands else None
    decoded = deserialize_message(plant_state.pack(7, (0, 28_000_000), row, commands, corners), PlantState)
    step, back, cmds = plant_state.row_from_message(decoded)
    assert step == 7 and list(back) == [*LOG_SCALARS, *LOG_ARRAYS]
    for key in LOG_SCALARS:
        assert bits(back[key]) == bits(row[key]), key
    for key in LOG_ARRAYS:
        assert back[key].dtype == np.float64 and back[key].tobytes() == row[key].tobytes(), key
    if not with_commands:
        assert cmds is None
        return
    for key, attr, _ in plant_state.COMMAND_FIELDS:
        assert [bits(float(v)) for v in cmds[key]] == [bits(float(getattr(c, attr))) for c in commands], key
    assert [c.id for c in decoded.corners] == list(corners) and decoded.header.frame_id == "base_link"


def test_a_log_signal_without_a_field_is_refused_by_name():
    corners = ("l1", "r1")
    row = {**_row(2, VALUES, 0), "brake_torque_nm": np.zeros(2)}
    with pytest.raises(BagError, match=r"no field for the log signal\(s\) \['brake_torque_nm'\]"):
        plant_state.pack(0, (0, 0), row, None, corners)


def test_a_live_plant_row_goes_through_the_message_unchanged():
    """The real log_row() and DCC commands (numpy types, bools, fault bits) of a few steps of bump10."""
    config = load_config()
    plant = Plant(config, load_scenario("bump10"), suspension="active")
    corners = config.vehicle.geometry.ids
    laws = [CornerController(c, config, "dcc") for c in corners]
    for _ in range(30):
        commands = [law.update(m) for law, m in zip(laws, plant.corner_measurements())]
        row = plant.log_row()
        packed = plant_state.pack(plant.step, (0, plant.step * 4_000_000), row, commands, corners)
        step, back, cmds = plant_state.row_from_message(deserialize_message(packed, PlantState))
        assert step == plant.step
        assert all(np.array_equal(np.asarray(back[k]), np.asarray(row[k])) for k in row)
        assert cmds["current_a"] == [c.current_a for c in commands]
        plant.advance(np.array([c.current_a for c in commands]))


# --------------------------------------------------------------------------- bags of the previous version

def test_a_bag_of_the_previous_version_still_loads_value_for_value():
    reader = BagReader(LEGACY_BAG)
    assert reader.topics[topics.resolve(topics.PLANT_STATE)].type_name == plant_state.LEGACY_TYPE  # the old type indeed
    record, config, metadata = record_from_bag(LEGACY_BAG)
    assert metadata["controller"] == "dcc" and record.steps == 25
    # The same values decoded by an independent reader (rosbags, from the schema stored in the bag),
    # sliced by the layout labels the old writer put into each message.
    with AnyReader([LEGACY_BAG], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as any_reader:
        states = [any_reader.deserialize(raw, c.msgtype) for c, _, raw in any_reader.messages()
                  if c.topic == topics.resolve(topics.PLANT_STATE)]
    assert len(states) == 25
    for k, msg in enumerate(states):
        offset = 0
        for dim in msg.layout.dim:
            block = msg.data[offset:offset + dim.size]
            offset += dim.size
            if dim.label == "step":
                assert block[0] == k
                continue
            key = dim.label.removeprefix("command.")
            ours = np.asarray(record.signals[key][k], dtype=np.float64).reshape(-1)
            assert ours.tobytes() == np.asarray(block, dtype=np.float64).tobytes(), (k, dim.label)
    # and the step reader of the logger's flow control / the completeness check reads the old type too
    for msg in BagReader(LEGACY_BAG, topics=[topics.resolve(topics.PLANT_STATE)]).messages():
        assert message_step(plant_state.LEGACY_TYPE, msg.data, 4_000_000) in range(25)


def test_report_of_a_previous_version_bag_through_the_command_line(tmp_path):
    out = tmp_path / "report.json"
    proc = subprocess.run([sys.executable, "-m", "vehicle_dcc.cli", "report", str(LEGACY_BAG), "--json", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    payload = json.loads(out.read_text())
    assert payload["steps"] == 25 and payload["controller"] == "dcc"
    assert payload["metrics"]["body_accel_rms"] > 0.0


def test_a_plant_state_of_an_unknown_type_fails_naming_the_type_and_the_version(tmp_path):
    from std_msgs.msg import String

    meta = run_metadata(scenario="bump10", controller="dcc", parameters=load_config().to_nested())
    with BagWriter(tmp_path / "odd", run_metadata={**meta, "project_version": "0.0.7"}) as writer:
        writer.add_topic(topics.resolve(topics.PLANT_STATE), "std_msgs/msg/String")
        writer.write(topics.resolve(topics.PLANT_STATE), serialize_message(String(data="step 0")), 1)
    with pytest.raises(BagError, match=r"recorded as 'std_msgs/msg/String' \(bag written by vehicle_dcc 0\.0\.7\)"):
        record_from_bag(tmp_path / "odd")
    proc = subprocess.run([sys.executable, "-m", "vehicle_dcc.cli", "report", str(tmp_path / "odd")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "std_msgs/msg/String" in proc.stderr


def test_bags_from_before_the_hydraulic_arrays_read_them_as_nan_and_their_power_metrics_as_nan():
    """The legacy bag (Float64MultiArray, no valve_opening/supply_flow/valve_power/friction arrays) and a
    PlantState of the earlier definition (corners without those fields): NaN per corner, never 0."""
    from types import SimpleNamespace  # noqa: PLC0415

    from vehicle_dcc.commands.report import report_bag  # noqa: PLC0415

    record, _, _ = record_from_bag(LEGACY_BAG)
    for key in plant_state.ADDED_CORNER_FIELDS:
        assert record.signals[key].shape == (record.steps, len(record.corners)), key
        assert np.isnan(record.signals[key]).all(), key
    metrics = report_bag(LEGACY_BAG)[0]["metrics"]
    assert math.isnan(metrics["supply_power_kw_total"]) and math.isnan(metrics["valve_power_kw_total"])
    assert math.isnan(metrics["supply_energy_kj_per_km"])
    assert math.isfinite(metrics["tire_load_rms_ratio_worst"]) and math.isfinite(metrics["stroke_rms_m_worst"])
    old = {name: 1.5 for key, name in plant_state.CORNER_FIELDS if key not in plant_state.ADDED_CORNER_FIELDS}
    corner = SimpleNamespace(id="l1", **old)
    msg = SimpleNamespace(step=3, time=0.012, commanded=False, corners=[corner, corner],
                          body=SimpleNamespace(**{name: 0.0 for _, name in plant_state.BODY_FIELDS}))
    step, row, commands = plant_state.row_from_message(msg)
    assert step == 3 and commands is None
    for key, _ in plant_state.CORNER_FIELDS:
        expected = [math.nan] * 2 if key in plant_state.ADDED_CORNER_FIELDS else [1.5, 1.5]
        assert np.array_equal(row[key], expected, equal_nan=True), key
