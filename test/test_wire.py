"""The struct-packed control messages against rclpy's own serialization, both ways."""
import math

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from vehicle_dcc_msgs.msg import ChamberPressures, CornerTelemetry, StrokeState, ValveCommand

from vehicle_dcc.completeness import same_message
from vehicle_dcc.nodes import wire

FRAMES = ["l1", "r12", "", "abcdefg", "abcdefgh"]  # every padding length after the frame id
VALUES = [0.0, -0.0, 1.0e-310, 6.123456789e6, -2.5e-3, math.inf, math.nan, 1.7976931348623157e308]


def with_header(msg, step, stamp, frame_id):
    msg.step = step
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame_id
    return msg


@pytest.mark.parametrize("frame_id", FRAMES)
def test_packed_bytes_deserialize_to_the_message_rclpy_would_send(frame_id):
    stamp = (123, 456_000_000)
    for a, b in zip(VALUES, reversed(VALUES)):
        step = 2**40 + 7
        assert same_message(deserialize_message(wire.pack_pressures(step, stamp, frame_id, a, b), ChamberPressures),
                            with_header(ChamberPressures(cap_pressure=a, rod_pressure=b), step, stamp, frame_id))
        assert same_message(deserialize_message(wire.pack_stroke(step, stamp, frame_id, a, b), StrokeState),
                            with_header(StrokeState(stroke=a, stroke_rate=b), step, stamp, frame_id))
        valve = with_header(ValveCommand(current=a, saturated=True, fallback=False, faults=0x1234), step, stamp,
                            frame_id)
        assert same_message(deserialize_message(wire.pack_valve(step, stamp, frame_id, a, True, False, 0x1234),
                                                ValveCommand), valve)
        fields = dict(mode=1, actuator_force=a, force_error=b, stroke_reference=a, stroke_reference_rate=b,
                      sliding_variable=a, disturbance_estimate=b, current=a, saturated=True, faults=0x8001)
        telemetry = with_header(CornerTelemetry(**fields), step, stamp, frame_id)
        assert same_message(deserialize_message(wire.pack_telemetry(step, stamp, frame_id, **fields), CornerTelemetry),
                            telemetry)
        # the same length as rclpy's bytes (no trailing padding either way)
        assert len(wire.pack_telemetry(step, stamp, frame_id, **fields)) == len(serialize_message(telemetry))
        assert len(wire.pack_valve(step, stamp, frame_id, a, True, False, 0x1234)) == len(serialize_message(valve))


@pytest.mark.parametrize("frame_id", FRAMES)
def test_reading_rclpy_bytes_gives_every_field_bit_for_bit(frame_id):
    import struct

    def bits(x):
        return struct.pack("<d", x)

    stamp = (7, 999_999_999)
    for a, b in zip(VALUES, reversed(VALUES)):
        p = wire.read_pressures(serialize_message(with_header(ChamberPressures(cap_pressure=a, rod_pressure=b), 9,
                                                              stamp, frame_id)))
        assert (p.step, p.header.stamp.sec, p.header.stamp.nanosec, p.header.frame_id) == (9, *stamp, frame_id)
        assert (bits(p.cap_pressure), bits(p.rod_pressure)) == (bits(a), bits(b))
        s = wire.read_stroke(serialize_message(with_header(StrokeState(stroke=a, stroke_rate=b), 10, stamp, frame_id)))
        assert (s.step, bits(s.stroke), bits(s.stroke_rate)) == (10, bits(a), bits(b))
        v = wire.read_valve(serialize_message(with_header(ValveCommand(current=a, saturated=False, fallback=True,
                                                                       faults=65535), 11, stamp, frame_id)))
        assert (v.step, bits(v.current), v.saturated, v.fallback, v.faults) == (11, bits(a), False, True, 65535)
        assert (v.header.stamp.sec, v.header.stamp.nanosec) == stamp


@pytest.mark.parametrize("frame_id", FRAMES)
def test_the_corner_tuple_readers_give_every_field_of_rclpy_bytes_bit_for_bit(frame_id):
    """read_sensor_values / read_reference_values (the corner's per-step path) on rclpy's own bytes."""
    import struct

    from vehicle_dcc_msgs.msg import StrokeReference

    def bits(*xs):
        return struct.pack(f"<{len(xs)}d", *xs)

    stamp = (7, 999_999_999)
    for a, b in zip(VALUES, reversed(VALUES)):
        step, sec, nanosec, cap, rod = wire.read_sensor_values(serialize_message(
            with_header(ChamberPressures(cap_pressure=a, rod_pressure=b), 2**40 + 9, stamp, frame_id)))
        assert (step, sec, nanosec, bits(cap, rod)) == (2**40 + 9, *stamp, bits(a, b))
        step, sec, nanosec, x, rate = wire.read_sensor_values(serialize_message(
            with_header(StrokeState(stroke=a, stroke_rate=b), 10, stamp, frame_id)))
        assert (step, sec, nanosec, bits(x, rate)) == (10, *stamp, bits(a, b))
        for mac in ([], [0, 255, 7, 1, 2, 3, 4, 5], list(range(33))):
            msg = with_header(StrokeReference(stroke=a, stroke_rate=b, stroke_acceleration=-a, freshness=2**63 + 5,
                                              mac=mac), 11, stamp, frame_id)
            step, sec, nanosec, x, rate, acceleration, freshness, got = wire.read_reference_values(
                serialize_message(msg))
            assert (step, sec, nanosec, bits(x, rate, acceleration), freshness, got) == (
                11, *stamp, bits(a, b, -a), 2**63 + 5, bytes(mac))


@pytest.mark.parametrize("frame_id", FRAMES)
def test_the_per_corner_packers_give_the_bytes_of_pack_valve_and_pack_telemetry(frame_id):
    valve, telemetry = wire.valve_packer(frame_id), wire.telemetry_packer(frame_id)
    for a, b in zip(VALUES, reversed(VALUES)):
        for stamp in ((0, 0), (-5, 999_999_999), (2**31 - 1, 4)):
            for saturated, fallback, faults in ((True, False, 0x1234), (False, True, 0), (False, False, 65535)):
                assert valve(2**40 + 7, *stamp, a, saturated, fallback, faults) == wire.pack_valve(
                    2**40 + 7, stamp, frame_id, a, saturated, fallback, faults)
                fields = dict(mode=1, actuator_force=a, force_error=b, stroke_reference=-a, stroke_reference_rate=b,
                              sliding_variable=a, disturbance_estimate=-b, current=a, saturated=saturated,
                              faults=faults)
                assert telemetry(3, *stamp, *fields.values()) == wire.pack_telemetry(3, stamp, frame_id, **fields)


def test_a_reference_whose_mac_runs_past_the_end_is_refused():
    from vehicle_dcc_msgs.msg import StrokeReference

    data = serialize_message(with_header(StrokeReference(mac=[1, 2, 3, 4, 5, 6, 7, 8]), 1, (0, 0), "l1"))
    with pytest.raises(ValueError, match="past the end"):
        wire.read_reference_values(data[:-3])


def test_a_big_endian_message_is_refused():
    data = bytearray(wire.pack_valve(1, (0, 0), "l1", 0.0, False, False, 0))
    data[1] = 0
    with pytest.raises(ValueError, match="not little-endian CDR"):
        wire.read_valve(bytes(data))
    with pytest.raises(ValueError, match="not little-endian CDR"):
        wire.read_sensor_values(bytes(data))
    with pytest.raises(ValueError, match="not little-endian CDR"):
        wire.read_reference_values(bytes(data))


def test_clock_and_imu_bytes_are_what_rclpy_would_send():
    """The plant's pre-serialized /clock and IMU against the message objects they replace (/plant/state:
    test_plant_state)."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    from vehicle_dcc.nodes.convert import imu_bytes, imu_message, stamp
    from vehicle_dcc.params import load_config
    from vehicle_dcc.plant import Plant
    from vehicle_dcc.scenarios import load_scenario

    for sec_nsec in ((0, 0), (7, 999_999_999), (2**31 - 1, 4_000_000)):
        clock = Clock(clock=stamp(sec_nsec))
        assert wire.pack_clock(sec_nsec) == serialize_message(clock)
    config = load_config()
    plant = Plant(config, load_scenario("convex10"), suspension="active")
    for _ in range(3):
        plant.advance([0.5 * (i + 1) for i in range(len(config.vehicle.geometry.ids))])
    sample = plant.imu_sample()
    stamp_ = (1, 12_000_000)
    packed = imu_bytes(sample, config.vehicle.gravity_m_s2, stamp_)
    built = imu_message(sample, config.vehicle.gravity_m_s2, stamp(stamp_))
    assert same_message(deserialize_message(packed, Imu), built)
    assert len(packed) == len(serialize_message(built))
