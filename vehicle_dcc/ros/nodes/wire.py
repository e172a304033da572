"""The per-step control messages as CDR bytes, packed and read with :mod:`struct`.

Building a message object and letting rclpy serialize it costs about 10 µs, deserializing one
about 12 µs; packing the same fixed layout costs well under 1 µs. The plant publishes its sensor
samples and the corners their answers as these bytes (rclpy's ``publish`` takes serialized data),
and each side takes the other's with a raw subscription. The layout is exactly what rclpy
serializes for ``vehicle_dcc_msgs`` (little-endian CDR, header first), except that padding bytes
are zero here where rclpy leaves whatever was in its buffer; ``test_wire.py`` checks both ways.
Every number crosses as float64 or an integer, so the values are the in-process engine's bit for bit.

Each message's fields after its Header are a named :class:`~vehicle_dcc.ros.nodes.layouts.Layout`
(nodes/layouts.py, checked against msg_defs/msg/*.msg): the packers and readers here are built from
those, so no caller depends on an order written anywhere else. The named interface:

- :func:`packer` ``(layout, frame_id)`` -> ``pack(sec, nanosec, *fields)`` in the layout's order, and
  :func:`pack` ``(layout, stamp, frame_id, **fields)`` by name;
- :func:`read_body` ``(layout, data)`` -> the layout's namedtuple (:attr:`Layout.record`), and
  :func:`read_stamp`;
- :func:`command_valve_packer` / :func:`command_telemetry_packer`: a corner's answer packed from a
  command's attributes by name (a guarded corner law or a :class:`~vehicle_dcc.signals.CornerCommand`;
  layouts.VALVE_FROM_COMMAND / TELEMETRY_FROM_COMMAND).

The older positional functions (:func:`pack_valve`, :func:`step_2f_packer`, :func:`read_sensor_values`
...) keep their signatures and bytes; they are built from the same layouts.

The plant also publishes ``/clock`` and the IMU as bytes packed here (:func:`pack_clock`,
:func:`pack_imu`; ``/plant/state`` is packed by :mod:`vehicle_dcc.recording.plant_state`): built as message
objects they cost about 30-70 µs each per step. Their readers (the logger, the M-PID node, outside tools)
take them as usual; only the sending side changes.

A corner's per-step path reads plain tuples (:func:`read_sensor_values`, :func:`read_reference_values`):
no object per sample and no ``frame_id`` decoded, which it never reads.
"""
from __future__ import annotations

import struct
from operator import attrgetter
from types import SimpleNamespace

from .layouts import (PRESSURES, REFERENCE, STROKE, TELEMETRY, TELEMETRY_FROM_GUARD, TELEMETRY_FROM_LAW, VALVE,
                      VALVE_FROM_COMMAND, Layout)

_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian
_STAMP = struct.Struct("<iI")
_STAMP_FRAME_LEN = struct.Struct("<iII")           # stamp sec, nanosec, length of frame_id (with its NUL)
_U32 = struct.Struct("<I")
_STEP_2F = PRESSURES.struct                        # step, then two float64 (pressures, stroke: the same layout)
_VALVE = VALVE.struct
_TELEMETRY = TELEMETRY.struct
_REFERENCE = REFERENCE.struct                      # the fixed part, up to the mac's length
assert STROKE.format == PRESSURES.format


def _header(sec: int, nanosec: int, frame_id: str) -> bytes:
    """Encapsulation, std_msgs/Header and the zero padding that 8-aligns the field after it."""
    name = frame_id.encode() + b"\x00"
    head = _STAMP.pack(sec, nanosec) + _U32.pack(len(name)) + name
    return _ENCAPSULATION + head + b"\x00" * (-len(head) % 8)


def _body_at(data: bytes) -> int:
    """Offset in ``data`` of the 8-aligned field after the Header (little-endian CDR only)."""
    if data[1] != 1:
        raise ValueError("not little-endian CDR")
    (length,) = _U32.unpack_from(data, 12)
    body = 12 + length  # relative to the payload start (after the 4-byte encapsulation)
    return 4 + body + (-body % 8)


def _read_header(data: bytes) -> tuple[SimpleNamespace, int]:
    """(header as attributes, offset of the 8-aligned field after it) of little-endian CDR ``data``."""
    at = _body_at(data)
    sec, nanosec = _STAMP.unpack_from(data, 4)
    (length,) = _U32.unpack_from(data, 12)
    frame_id = bytes(data[16:16 + length - 1]).decode()
    return SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec), frame_id=frame_id), at


# --- the named interface


def _frame_layout(frame_id: str, body: str):
    """(pack, frame id length, frame id bytes) of one precompiled :class:`struct.Struct` for the
    encapsulation, a Header with this ``frame_id`` and its 8-alignment padding, then ``body`` (struct
    codes, little endian): the per-sender packers work the frame id out once, not per message."""
    name = frame_id.encode() + b"\x00"
    pad = -(_STAMP.size + _U32.size + len(name)) % 8
    return struct.Struct(f"<4s{_STAMP.format[1:]}I{len(name)}s{pad}x{body}").pack, len(name), name


def packer(layout: Layout, frame_id: str):
    """``pack(sec, nanosec, *fields)`` of one sender's ``layout`` message: the fields in ``layout.names``
    order (a trailing ``uint8[]`` as bytes), Header and frame id worked out once."""
    pack, length, name = _frame_layout(frame_id, layout.format)
    if layout.sequence:
        def packed_with_bytes(sec: int, nanosec: int, *fields) -> bytes:
            tail = bytes(fields[-1])
            return pack(_ENCAPSULATION, sec, nanosec, length, name, *fields[:-1], len(tail)) + tail
        return packed_with_bytes

    def packed(sec: int, nanosec: int, *fields) -> bytes:
        return pack(_ENCAPSULATION, sec, nanosec, length, name, *fields)
    return packed


def pack(layout: Layout, stamp: tuple[int, int], frame_id: str, **fields) -> bytes:
    """One ``layout`` message from its fields by name (every field of the layout, no other)."""
    if set(fields) != set(layout.names):
        missing, unknown = set(layout.names) - set(fields), set(fields) - set(layout.names)
        raise TypeError(f"{layout.message}: missing {sorted(missing)}, unknown {sorted(unknown)}")
    return packer(layout, frame_id)(*stamp, *(fields[n] for n in layout.names))


def read_stamp(data: bytes) -> tuple[int, int]:
    """(stamp sec, nanosec) of any message with a Header, in little-endian CDR."""
    if data[1] != 1:
        raise ValueError("not little-endian CDR")
    return _STAMP.unpack_from(data, 4)


def read_body(layout: Layout, data: bytes):
    """The fields after the Header of a ``layout`` message as ``layout.record`` (a namedtuple by the
    .msg names; a trailing ``uint8[]`` as bytes)."""
    at = _body_at(data)
    values = layout.struct.unpack_from(data, at)
    if layout.sequence:
        at += layout.struct.size
        count = values[-1]
        tail = bytes(data[at:at + count])
        if len(tail) != count:
            raise ValueError(f"{layout.message}: the {layout.names[-1]} runs past the end of the sample")
        values = (*values[:-1], tail)
    return layout.record._make(values)


def command_valve_packer(frame_id: str):
    """``pack(step, sec, nanosec, command) -> bytes``: the ValveCommand of ``command``, anything with the
    attributes layouts.VALVE_FROM_COMMAND names (a guarded corner law after its update, a CornerCommand)."""
    pack_, length, name = _frame_layout(frame_id, VALVE.format)
    get = attrgetter(*(attr for _, attr in VALVE_FROM_COMMAND))
    assert VALVE.names == ("step", *(field for field, _ in VALVE_FROM_COMMAND))

    def packed(step: int, sec: int, nanosec: int, command) -> bytes:
        return pack_(_ENCAPSULATION, sec, nanosec, length, name, step, *get(command))
    return packed


def command_telemetry_packer(frame_id: str, mode: int):
    """``pack(step, sec, nanosec, law, guard) -> bytes``: the CornerTelemetry of a corner in telemetry
    ``mode`` (fixed for the node), the law's own telemetry read from ``law`` and the guarded command from
    ``guard`` by the names of layouts.TELEMETRY_FROM_LAW / TELEMETRY_FROM_GUARD (a guarded law: its
    ``.law`` and itself; a CornerCommand: itself twice)."""
    pack_, length, name = _frame_layout(frame_id, TELEMETRY.format)
    of_law = attrgetter(*(attr for _, attr in TELEMETRY_FROM_LAW))
    of_guard = attrgetter(*(attr for _, attr in TELEMETRY_FROM_GUARD))
    assert TELEMETRY.names == ("step", "mode", *(f for f, _ in TELEMETRY_FROM_LAW + TELEMETRY_FROM_GUARD))
    mode = int(mode)

    def packed(step: int, sec: int, nanosec: int, law, guard) -> bytes:
        return pack_(_ENCAPSULATION, sec, nanosec, length, name, step, mode, *of_law(law), *of_guard(guard))
    return packed


# --- the positional functions (their signatures as before; the bytes of the layouts above)


def pack_pressures(step: int, stamp: tuple[int, int], frame_id: str, cap: float, rod: float) -> bytes:
    """vehicle_dcc_msgs/ChamberPressures."""
    return _header(*stamp, frame_id) + _STEP_2F.pack(step, cap, rod)


def pack_stroke(step: int, stamp: tuple[int, int], frame_id: str, stroke: float, stroke_rate: float) -> bytes:
    """vehicle_dcc_msgs/StrokeState."""
    return _header(*stamp, frame_id) + _STEP_2F.pack(step, stroke, stroke_rate)


def pack_valve(step: int, stamp: tuple[int, int], frame_id: str, current: float, saturated: bool, fallback: bool,
               faults: int) -> bytes:
    """vehicle_dcc_msgs/ValveCommand."""
    return _header(*stamp, frame_id) + _VALVE.pack(step, current, bool(saturated), bool(fallback), int(faults))


def pack_telemetry(step: int, stamp: tuple[int, int], frame_id: str, *, mode: int, actuator_force: float,
                   force_error: float, stroke_reference: float, stroke_reference_rate: float,
                   sliding_variable: float, disturbance_estimate: float, current: float, saturated: bool,
                   faults: int) -> bytes:
    """vehicle_dcc_msgs/CornerTelemetry."""
    return _header(*stamp, frame_id) + _TELEMETRY.pack(
        step, int(mode), actuator_force, force_error, stroke_reference, stroke_reference_rate, sliding_variable,
        disturbance_estimate, current, bool(saturated), int(faults))


def valve_packer(frame_id: str):
    """:func:`pack_valve` for one ``frame_id`` as one precompiled :class:`struct.Struct`: a function
    ``(step, sec, nanosec, current, saturated, fallback, faults) -> bytes`` giving the same bytes, without
    encoding the frame id and joining four pieces per call."""
    pack_, length, name = _frame_layout(frame_id, VALVE.format)

    def packed(step: int, sec: int, nanosec: int, current: float, saturated: bool, fallback: bool,
               faults: int) -> bytes:
        return pack_(_ENCAPSULATION, sec, nanosec, length, name, step, current, saturated, fallback, faults)
    return packed


def telemetry_packer(frame_id: str):
    """:func:`pack_telemetry` for one ``frame_id``, as :func:`valve_packer`: a function ``(step, sec, nanosec,
    mode, actuator_force, force_error, stroke_reference, stroke_reference_rate, sliding_variable,
    disturbance_estimate, current, saturated, faults) -> bytes`` (CornerTelemetry's order)."""
    pack_, length, name = _frame_layout(frame_id, TELEMETRY.format)

    def packed(step: int, sec: int, nanosec: int, mode: int, actuator_force: float, force_error: float,
               stroke_reference: float, stroke_reference_rate: float, sliding_variable: float,
               disturbance_estimate: float, current: float, saturated: bool, faults: int) -> bytes:
        return pack_(_ENCAPSULATION, sec, nanosec, length, name, step, mode, actuator_force, force_error,
                     stroke_reference, stroke_reference_rate, sliding_variable, disturbance_estimate, current,
                     saturated, faults)
    return packed


def step_2f_packer(frame_id: str):
    """``pack(step, sec, nanosec, a, b)`` of one sender's ChamberPressures or StrokeState (the same layout):
    the bytes of :func:`pack_pressures` / :func:`pack_stroke` with this ``frame_id``, from one precompiled
    :class:`struct.Struct` (the plant's per-step path: 12 messages a step at 3 axles)."""
    pack_, length, name = _frame_layout(frame_id, PRESSURES.format)

    def packed(step: int, sec: int, nanosec: int, a: float, b: float) -> bytes:
        return pack_(_ENCAPSULATION, sec, nanosec, length, name, step, a, b)
    return packed


# What the plant keeps of a valve answer: the fields of vehicle_dcc_msgs/ValveCommand (layouts.VALVE).
ValveAnswer = VALVE.record


def read_valve_answer(data: bytes) -> ValveAnswer:
    """The payload of a ValveCommand as a :class:`ValveAnswer` (the plant's per-answer path): what
    :func:`read_valve` reads, without decoding the header into objects the plant never looks at."""
    if data[1] != 1:
        raise ValueError("not little-endian CDR")
    (length,) = _U32.unpack_from(data, 12)
    body = 12 + length
    return ValveAnswer._make(_VALVE.unpack_from(data, 4 + body + (-body % 8)))


def read_pressures(data: bytes) -> SimpleNamespace:
    header, at = _read_header(data)
    step, cap, rod = _STEP_2F.unpack_from(data, at)
    return SimpleNamespace(header=header, step=step, cap_pressure=cap, rod_pressure=rod)


def read_stroke(data: bytes) -> SimpleNamespace:
    header, at = _read_header(data)
    step, stroke, rate = _STEP_2F.unpack_from(data, at)
    return SimpleNamespace(header=header, step=step, stroke=stroke, stroke_rate=rate)


def read_sensor_values(data: bytes) -> tuple[int, int, int, float, float]:
    """(step, stamp sec, stamp nanosec, first, second) of a ChamberPressures (cap, rod pressure) or a
    StrokeState (stroke, stroke rate): the two share their layout after the header."""
    if data[1] != 1:
        raise ValueError("not little-endian CDR")
    sec, nanosec, length = _STAMP_FRAME_LEN.unpack_from(data, 4)
    body = 12 + length
    step, first, second = _STEP_2F.unpack_from(data, 4 + body + (-body % 8))
    return step, sec, nanosec, first, second


def read_reference_values(data: bytes) -> tuple[int, int, int, float, float, float, int, bytes]:
    """(step, stamp sec, stamp nanosec, stroke, stroke rate, stroke acceleration, freshness, mac) of a
    vehicle_dcc_msgs/StrokeReference."""
    if data[1] != 1:
        raise ValueError("not little-endian CDR")
    sec, nanosec, length = _STAMP_FRAME_LEN.unpack_from(data, 4)
    body = 12 + length
    at = 4 + body + (-body % 8)
    step, stroke, rate, acceleration, freshness, mac_length = _REFERENCE.unpack_from(data, at)
    at += _REFERENCE.size
    mac = bytes(data[at:at + mac_length])
    if len(mac) != mac_length:
        raise ValueError("StrokeReference: the mac runs past the end of the sample")
    return step, sec, nanosec, stroke, rate, acceleration, freshness, mac


def read_valve(data: bytes) -> SimpleNamespace:
    header, at = _read_header(data)
    step, current, saturated, fallback, faults = _VALVE.unpack_from(data, at)
    return SimpleNamespace(header=header, step=step, current=current, saturated=saturated, fallback=fallback,
                           faults=faults)


def reference_packer(frame_id: str):
    """``pack(step, sec, nanosec, stroke, stroke_rate, stroke_acceleration, freshness, mac)`` of one corner's
    vehicle_dcc_msgs/StrokeReference (``mac``: bytes, the ``uint8[]`` field; empty when authentication is
    off). Header and frame id are worked out once, as in :func:`step_2f_packer`; the MAC follows the
    fixed part."""
    pack_, length, name = _frame_layout(frame_id, REFERENCE.format)

    def packed(step: int, sec: int, nanosec: int, stroke: float, rate: float, acceleration: float,
               freshness: int, mac: bytes) -> bytes:
        return pack_(_ENCAPSULATION, sec, nanosec, length, name, step, stroke, rate, acceleration, freshness,
                     len(mac)) + mac
    return packed


# --- /clock and the IMU (messages of other packages, packed by the plant, read by the M-PID node)

_CLOCK = struct.Struct("<iI")
_IMU_BODY = struct.Struct("<4d9d3d9d3d9d")  # orientation, its covariance, angular velocity, cov., accel., cov.
_ZERO9 = (0.0,) * 9
_IMU_READ = struct.Struct("<4d72x3d72x3d")   # orientation, (covariance), angular velocity, (cov.), acceleration


def pack_clock(stamp: tuple[int, int]) -> bytes:
    """rosgraph_msgs/Clock."""
    return _ENCAPSULATION + _CLOCK.pack(*stamp)


def pack_imu(stamp: tuple[int, int], frame_id: str, orientation_xyzw, angular_velocity, linear_acceleration) -> bytes:
    """sensor_msgs/Imu with zero covariances (what nodes.convert.imu_message builds)."""
    return _header(*stamp, frame_id) + _IMU_BODY.pack(*orientation_xyzw, *_ZERO9, *angular_velocity, *_ZERO9,
                                                      *linear_acceleration, *_ZERO9)


def read_imu_stamp(data: bytes) -> tuple[int, int]:
    """(stamp sec, nanosec) of a sensor_msgs/Imu in little-endian CDR: its step, without reading the rest."""
    if data[1] != 1:
        raise ValueError("not little-endian CDR")
    return _STAMP.unpack_from(data, 4)


def read_imu(data: bytes) -> tuple[int, int, tuple, tuple, tuple]:
    """(stamp sec, nanosec, orientation xyzw, angular velocity, linear acceleration) of a sensor_msgs/Imu in
    little-endian CDR: what the M-PID node reads of it (covariances are skipped), every value bit for bit."""
    if data[1] != 1:
        raise ValueError("not little-endian CDR")
    sec, nanosec = _STAMP.unpack_from(data, 4)
    (length,) = _U32.unpack_from(data, 12)
    body = 12 + length
    v = _IMU_READ.unpack_from(data, 4 + body + (-body % 8))
    return sec, nanosec, v[0:4], v[4:7], v[7:10]
