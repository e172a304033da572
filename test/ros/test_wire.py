"""The struct-packed control messages against rclpy's own serialization, both ways."""
import math

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from vehicle_dcc_msgs.msg import ChamberPressures, CornerTelemetry, StrokeState, ValveCommand

from vehicle_dcc.recording.completeness import same_message
from vehicle_dcc.ros.nodes import wire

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

    from vehicle_dcc.model.plant import Plant
    from vehicle_dcc.model.scenarios import load_scenario
    from vehicle_dcc.params import load_config
    from vehicle_dcc.ros.nodes.convert import imu_bytes, imu_message, stamp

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


@pytest.mark.parametrize("frame_id", FRAMES)
def test_the_per_step_packers_and_readers_agree_with_rclpy(frame_id):
    """The plant's precompiled sensor packer, its answer reader, and the M-PID node's IMU reader and
    reference packer (nodes.wire), against rclpy's serialization: the same fields bit for bit, the same length."""
    import struct

    from sensor_msgs.msg import Imu
    from vehicle_dcc_msgs.msg import StrokeReference

    def bits(*xs):
        return struct.pack(f"<{len(xs)}d", *xs)

    stamp = (123, 456_000_000)
    step = 2**40 + 7
    pack = wire.step_2f_packer(frame_id)
    for a, b in zip(VALUES, reversed(VALUES)):
        assert pack(step, *stamp, a, b) == wire.pack_pressures(step, stamp, frame_id, a, b) == \
            wire.pack_stroke(step, stamp, frame_id, a, b)
        assert same_message(deserialize_message(pack(step, *stamp, a, b), StrokeState),
                            with_header(StrokeState(stroke=a, stroke_rate=b), step, stamp, frame_id))
        answer = wire.read_valve_answer(serialize_message(with_header(
            ValveCommand(current=a, saturated=True, fallback=False, faults=0xBEEF), step, stamp, frame_id)))
        assert (answer.step, bits(answer.current), answer.saturated, answer.fallback, answer.faults) == \
            (step, bits(a), True, False, 0xBEEF)
        for mac in (b"", bytes(range(1, 9)), b"\xff\x00\x7f"):
            reference = with_header(StrokeReference(stroke=a, stroke_rate=b, stroke_acceleration=a,
                                                    freshness=2**63 + 11, mac=list(mac)), step, stamp, frame_id)
            packed = wire.reference_packer(frame_id)(step, *stamp, a, b, a, 2**63 + 11, mac)
            assert same_message(deserialize_message(packed, StrokeReference), reference)
            assert len(packed) == len(serialize_message(reference))
        imu = Imu()
        imu.header.stamp.sec, imu.header.stamp.nanosec = stamp
        imu.header.frame_id = frame_id
        o, w, acc = imu.orientation, imu.angular_velocity, imu.linear_acceleration
        o.x, o.y, o.z, o.w, w.x, w.y, w.z, acc.x, acc.y, acc.z = a, b, a, b, b, a, b, a, b, a
        imu.orientation_covariance = [b] * 9  # skipped by the reader, but in the bytes between the fields
        sec, nanosec, orientation, rates, acceleration = wire.read_imu(serialize_message(imu))
        assert (sec, nanosec) == stamp
        assert bits(*orientation, *rates, *acceleration) == bits(a, b, a, b, b, a, b, a, b, a)
    data = bytearray(pack(1, 0, 0, 0.0, 0.0))
    data[1] = 0
    for reader in (wire.read_valve_answer, wire.read_imu):
        with pytest.raises(ValueError, match="not little-endian CDR"):
            reader(bytes(data))


def test_the_signer_gives_reference_mac():
    """secoc.ReferenceSigner (the M-PID node's per-corner HMAC state) against reference_mac, whole-message HMAC."""
    from vehicle_dcc.bus.secoc import ReferenceSigner, new_run_key, reference_mac
    from vehicle_dcc.signals import StrokeReferenceSample

    key = new_run_key()
    for corner in ("l1", "r3", "l12"):
        signer = ReferenceSigner(key, corner)
        for step, value in enumerate(VALUES):
            reference = StrokeReferenceSample(step, value, -value, 0.5 * value)
            assert signer.mac(step, value, -value, 0.5 * value, 10**18 + step) == \
                reference_mac(key, corner, reference, 10**18 + step)
