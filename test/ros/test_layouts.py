"""The named message layouts (nodes/layouts.py) against the message definitions in msg_defs/msg/*.msg, and
the named packers and readers of nodes/wire.py built from them against rclpy's serialization."""
import math
import re
from pathlib import Path

import pytest

from vehicle_dcc.ros.nodes import layouts, wire
from vehicle_dcc.signals import CornerCommand

MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"


def msg_fields(name: str) -> list[tuple[str, str]]:
    """(field, type) of msg_defs/msg/<name>.msg in order: comments, blank lines and constants left out."""
    fields = []
    for line in (MSG_DIR / f"{name}.msg").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        kind, rest = line.split(None, 1)
        if "=" in rest:
            continue  # a constant
        fields.append((rest.split()[0], kind))
    return fields


def test_every_msg_file_parses_and_the_parser_sees_constants_apart():
    assert len(list(MSG_DIR.glob("*.msg"))) >= len(layouts.LAYOUTS)
    telemetry = msg_fields("CornerTelemetry")
    assert ("header", "std_msgs/Header") == telemetry[0]
    assert not any(name.startswith(("MODE_", "FAULT_")) for name, _ in telemetry)


@pytest.mark.parametrize("message", sorted(layouts.LAYOUTS))
def test_each_layout_is_its_msg_file_after_the_header(message):
    """Names, types and order: a field added, removed, renamed, retyped or moved in the .msg fails here."""
    fields = msg_fields(message)
    assert fields[0] == ("header", "std_msgs/Header")
    assert layouts.LAYOUTS[message].fields == tuple(fields[1:])


@pytest.mark.parametrize("message", sorted(layouts.LAYOUTS))
def test_each_layout_is_the_generated_message_class(message):
    """The same against what rosidl generated from the .msg files (the package the graph runs with)."""
    import vehicle_dcc_msgs.msg as msgs

    generated = getattr(msgs, message).get_fields_and_field_types()
    names = list(generated)
    assert names[0] == "header"
    assert layouts.LAYOUTS[message].names == tuple(names[1:])
    # rosidl's names of these types
    idl = {"float64": "double", "float32": "float", "bool": "boolean", "uint8[]": "sequence<uint8>"}
    for name, kind in layouts.LAYOUTS[message].fields:
        assert generated[name] == idl.get(kind, kind), name


def test_the_cdr_alignment_of_the_formats():
    """Worked out from the types: a float64 after a uint8 is 8-aligned, a uint16 after a bool 2-aligned."""
    assert layouts.TELEMETRY.struct.size == 76
    assert layouts.TELEMETRY.format == "QB7xddddddd?1xH"
    assert layouts.VALVE.format == "Qd??H"
    assert layouts.REFERENCE.format == "QdddQI"
    with pytest.raises(ValueError, match="no fixed layout"):
        layouts.Layout("Bad", (("name", "string"),))


def test_the_command_tables_name_every_field_after_step_by_a_command_attribute():
    commands = {f for f in CornerCommand.__dataclass_fields__}
    assert ("step", *(f for f, _ in layouts.VALVE_FROM_COMMAND)) == layouts.VALVE.names
    assert ("step", "mode", *(f for f, _ in layouts.TELEMETRY_FROM_COMMAND)) == layouts.TELEMETRY.names
    for _, attr in layouts.VALVE_FROM_COMMAND + layouts.TELEMETRY_FROM_COMMAND:
        assert attr in commands, attr
    from vehicle_dcc.control.safety import TELEMETRY_FIELDS

    assert tuple(a for _, a in layouts.TELEMETRY_FROM_LAW) == TELEMETRY_FIELDS


FRAMES = ["l1", "r12", "", "abcdefgh"]
VALUES = [0.0, -0.0, 6.123456789e6, -2.5e-3, math.inf, 1.7976931348623157e308]


def _sample(layout, i: int) -> dict:
    """Distinct values for every field of ``layout`` (types from the layout)."""
    out = {}
    for j, (name, kind) in enumerate(layout.fields):
        k = i + j
        if kind == "float64":
            out[name] = VALUES[k % len(VALUES)]
        elif kind == "bool":
            out[name] = bool(k % 2)
        elif kind == "uint8[]":
            out[name] = bytes(range(3 * (k % 5)))
        elif kind in ("uint8", "uint16"):
            out[name] = (k * 7919) % (256 if kind == "uint8" else 65536)
        else:
            out[name] = 2**40 + k
    return out


@pytest.mark.parametrize("frame_id", FRAMES)
@pytest.mark.parametrize("message", sorted(layouts.LAYOUTS))
def test_the_named_packer_and_reader_against_rclpy(message, frame_id):
    """wire.pack / wire.packer / wire.read_body by name give rclpy's bytes' fields bit for bit, and rclpy reads
    the packed bytes as the message built field by field."""
    import vehicle_dcc_msgs.msg as msgs
    from rclpy.serialization import deserialize_message, serialize_message

    from vehicle_dcc.recording.completeness import same_message

    layout = layouts.LAYOUTS[message]
    stamp = (123, 456_000_000)
    for i in range(4):
        fields = _sample(layout, i)
        msg = getattr(msgs, message)(**{k: (list(v) if isinstance(v, bytes) else v) for k, v in fields.items()})
        msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
        msg.header.frame_id = frame_id
        packed = wire.pack(layout, stamp, frame_id, **fields)
        assert packed == wire.packer(layout, frame_id)(*stamp, *fields.values())
        assert same_message(deserialize_message(packed, type(msg)), msg)
        assert len(packed) == len(serialize_message(msg))
        record = wire.read_body(layout, serialize_message(msg))
        assert record._asdict() == fields and wire.read_stamp(packed) == stamp
    with pytest.raises(TypeError, match="missing"):
        wire.pack(layout, stamp, frame_id, step=1)


@pytest.mark.parametrize("frame_id", FRAMES)
def test_the_command_packers_give_the_positional_packers_bytes(frame_id):
    """A command's attributes by name (layouts' tables) against the positional packers, field by field."""
    valve, telemetry = wire.valve_packer(frame_id), wire.telemetry_packer(frame_id)
    by_valve, by_telemetry = wire.command_valve_packer(frame_id), wire.command_telemetry_packer(frame_id, 1)
    for i, a in enumerate(VALUES):
        b = VALUES[-1 - i]
        c = CornerCommand(step=5, current_a=a, saturated=bool(i % 2), fallback=not i % 2, mode=1,
                          actuator_force_n=b, force_error_n=-a, stroke_reference_m=2 * b, stroke_reference_rate_m_s=3.0,
                          sliding_variable=4.0 + i, disturbance_estimate=-5.0, faults=i * 3)
        assert by_valve(7, 1, 2, c) == valve(7, 1, 2, c.current_a, c.saturated, c.fallback, c.faults)
        assert by_telemetry(7, 1, 2, c, c) == telemetry(
            7, 1, 2, 1, c.actuator_force_n, c.force_error_n, c.stroke_reference_m, c.stroke_reference_rate_m_s,
            c.sliding_variable, c.disturbance_estimate, c.current_a, c.saturated, c.faults)


def test_a_truncated_mac_is_refused_by_name():
    data = wire.pack(layouts.REFERENCE, (0, 0), "l1", step=1, stroke=0.0, stroke_rate=0.0, stroke_acceleration=0.0,
                     freshness=1, mac=bytes(8))
    with pytest.raises(ValueError, match="mac runs past the end"):
        wire.read_body(layouts.REFERENCE, data[:-3])
    assert re.search("StrokeReference", repr(layouts.REFERENCE))
