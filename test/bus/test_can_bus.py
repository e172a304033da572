"""CAN mapping: frame lengths against the hand values of docs/paper.md §8, load arithmetic,
the committed DBC, and cantools encode/decode round trips at the stated signal resolution."""
from __future__ import annotations

import cantools
import pytest

from vehicle_dcc.bus import can as can_bus
from vehicle_dcc.errors import ConfigError


@pytest.mark.parametrize("dlc, nominal, worst", [(0, 47, 55), (4, 79, 95), (8, 111, 135)])
def test_frame_bits_match_reading_table(dlc, nominal, worst):
    assert can_bus.frame_bits_nominal(dlc) == nominal
    assert can_bus.frame_bits_worst(dlc) == worst


def test_worst_case_stuffing_counts_one_bit_per_four_after_the_first():
    # 34 + 8n stuffable bits; the first stuff bit needs 5 equal bits, each further one 4 more.
    for dlc in range(9):
        stuffable = 34 + 8 * dlc
        stuff_bits = (stuffable - 1) // 4
        assert can_bus.frame_bits_worst(dlc) - can_bus.frame_bits_nominal(dlc) == stuff_bits


@pytest.mark.parametrize("bad", [-1, 9, 2.0, True])
def test_bad_dlc_is_a_config_error(bad):
    with pytest.raises(ConfigError, match="CAN data length"):
        can_bus.frame_bits_worst(bad)


def test_cycle_capacity_is_2000_bits_at_4ms_500kbit():
    assert can_bus.cycle_bits(0.004, 500_000) == pytest.approx(2000.0)


def test_three_axle_centralized_matches_reading_example():
    # docs/paper.md §8: 6 up + 6 down + 1 extra 8-byte frame = 87.8 % of the worst-case capacity.
    load = can_bus.bus_load("centralized", 3)
    assert load.control_frames == 13
    assert load.control_bits_worst == 13 * 135
    assert load.control_load_pct == pytest.approx(100.0 * 13 * 135 / 2000)
    assert round(load.control_load_pct, 1) == 87.8


def test_dcc_needs_no_control_frames_and_monitoring_is_reported_apart():
    for axles in range(1, 7):
        load = can_bus.bus_load("dcc", axles)
        assert load.control_frames == 0 and load.control_load_pct == 0.0
        # one telemetry frame per corner plus the two IMU frames, 8 bytes each
        assert load.monitoring_frames == 2 * axles + 2
        assert load.monitoring_load_pct == pytest.approx(100.0 * (2 * axles + 2) * 135 / 2000)


def test_centralized_frames_grow_by_four_per_axle():
    counts = [can_bus.bus_load("centralized", a).control_frames for a in range(1, 8)]
    assert counts == [1 + 4 * a for a in range(1, 8)]
    lighter = [can_bus.bus_load("centralized", a, corner_status_up=False).control_frames for a in range(1, 8)]
    assert lighter == [1 + 2 * a for a in range(1, 8)]


def test_max_axles_from_hand_arithmetic():
    # (1 + 4A) * 135 <= limit * 2000: A <= (limit*2000/135 - 1)/4
    for limit in (30.0, 50.0, 80.0, 100.0):
        expected = int((limit / 100.0 * 2000 / 135 - 1) // 4)
        assert can_bus.max_axles_within(limit) == expected
    assert can_bus.max_axles_within(50.0) == 1
    assert can_bus.max_axles_within(50.0, corner_status_up=False) == 3  # 7 frames = 47.25 %
    # at 1 Mbit/s the capacity doubles
    assert can_bus.max_axles_within(50.0, bitrate_bit_s=1_000_000) == 3  # 13 frames = 87.75 % of 2000 of 4000


def test_max_axles_rejects_a_meaningless_limit():
    with pytest.raises(ConfigError, match="load limit"):
        can_bus.max_axles_within(0.0)
    with pytest.raises(ConfigError, match="architecture"):
        can_bus.bus_load("federated", 3)


def test_committed_dbc_is_the_generated_one_and_loads(tmp_path):
    committed = can_bus.default_dbc_path()
    assert committed.read_text() == can_bus.dbc_text(6)
    db = cantools.database.load_file(str(committed))
    assert len(db.messages) == 2 + 3 * 12
    assert all(m.length == 8 and not m.is_extended_frame and m.frame_id < 0x800 for m in db.messages)
    assert {m.cycle_time for m in db.messages} == {4}
    ids = [m.frame_id for m in db.messages]
    assert len(set(ids)) == len(ids)
    # control-critical frames win arbitration over monitoring frames
    imu = db.get_message_by_name("ImuAttitude").frame_id
    refs = [db.get_message_by_name(can_bus.stroke_reference_name(c)).frame_id for c in ("l1", "r6")]
    telemetry = db.get_message_by_name(can_bus.corner_telemetry_name("l1")).frame_id
    assert imu < min(refs) <= max(refs) < telemetry
    written = can_bus.write_dbc(tmp_path / "two.dbc", axles=2)
    assert len(cantools.database.load_file(str(written)).messages) == 2 + 3 * 4


def test_corner_status_round_trip_within_half_a_count():
    db = can_bus.load_dbc()
    values = dict(cap_pressure_pa=9.70e6, rod_pressure_pa=0.3e6 + 123.0, stroke_m=-0.0123456, current_a=-0.0071234)
    data = can_bus.encode_corner_status(db, "r2", **values)
    assert len(data) == 8
    back = can_bus.decode_corner_status(db, "r2", data)
    assert back["CapPressure"] == pytest.approx(values["cap_pressure_pa"], abs=can_bus.PRESSURE_SCALE_PA / 2)
    assert back["RodPressure"] == pytest.approx(values["rod_pressure_pa"], abs=can_bus.PRESSURE_SCALE_PA / 2)
    assert back["Stroke"] == pytest.approx(values["stroke_m"], abs=can_bus.STROKE_SCALE_M / 2 + 1e-12)
    assert back["ValveCurrent"] == pytest.approx(values["current_a"], abs=can_bus.CURRENT_SCALE_A / 2 + 1e-12)


def test_corner_status_byte_layout_is_little_endian_raw_counts():
    db = can_bus.build_database(2)
    # 1 MPa = 2000 counts of 500 Pa; stroke 0 m = (0 - (-0.2)) / 5e-6 = 40000 counts; 1 mA = 1000 counts
    data = can_bus.encode_corner_status(db, "l1", cap_pressure_pa=1.0e6, rod_pressure_pa=0.0, stroke_m=0.0,
                                        current_a=0.001)
    assert data == (2000).to_bytes(2, "little") + bytes(2) + (40000).to_bytes(2, "little") + \
        (1000).to_bytes(2, "little", signed=True)


def test_status_beyond_signal_range_is_refused():
    db = can_bus.build_database(2)
    with pytest.raises(cantools.database.EncodeError):
        can_bus.encode_corner_status(db, "l1", cap_pressure_pa=40e6, rod_pressure_pa=0.0, stroke_m=0.0,
                                     current_a=0.0)


def test_secured_stroke_reference_round_trip_and_rejections():
    db = can_bus.build_database(3)
    key = b"run-key"
    data = can_bus.encode_stroke_reference(db, "l3", 0.01234, -0.0567, freshness=513, key=key)
    ok = can_bus.verify_stroke_reference(db, "l3", data, freshness=513, key=key)
    assert ok is not None
    assert ok["Stroke"] == pytest.approx(0.01234, abs=can_bus.STROKE_SCALE_M / 2 + 1e-12)
    assert ok["StrokeRate"] == pytest.approx(-0.0567, abs=can_bus.STROKE_RATE_SCALE_M_S / 2 + 1e-12)
    assert ok["Freshness"] == 513 % 256
    # a replay one counter later, a different key, another corner's id, a flipped bit: all rejected
    assert can_bus.verify_stroke_reference(db, "l3", data, freshness=514, key=key) is None
    # same 8 truncated bits, different full freshness value: the MAC still differs
    assert can_bus.verify_stroke_reference(db, "l3", data, freshness=513 + 256, key=key) is None
    assert can_bus.verify_stroke_reference(db, "l3", data, freshness=513, key=b"other") is None
    assert can_bus.verify_stroke_reference(db, "r3", data, freshness=513, key=key) is None
    tampered = bytes([data[0] ^ 1]) + data[1:]
    assert can_bus.verify_stroke_reference(db, "l3", tampered, freshness=513, key=key) is None
