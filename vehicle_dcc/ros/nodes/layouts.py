"""Named layouts of the per-step control messages: each message's fields by name, in the order of its
``.msg`` file, with the struct format of their little-endian CDR bytes worked out from the types.

A :class:`Layout` is what follows a message's ``std_msgs/Header``: the field names and ``.msg`` types
(``msg_defs/msg/*.msg``; ``test/ros/test_layouts.py`` parses those files and requires the same names,
types and order), the :class:`struct.Struct` of those fields with CDR's alignment padding, and a
namedtuple of the fields (:attr:`Layout.record`). :mod:`vehicle_dcc.ros.nodes.wire` builds its packers
and readers from these, so the order of a message's fields is written here once, checked against the
message definition, and nowhere else.

What a corner answers is a command (:class:`vehicle_dcc.signals.CornerCommand`, or a corner law's
attributes of the same names). :data:`VALVE_FROM_COMMAND` and :data:`TELEMETRY_FROM_COMMAND` name, for
each field of ValveCommand and CornerTelemetry after ``step``, the command attribute it carries (the
telemetry's ``mode`` is the node's, fixed for the run). No module imports rclpy here.
"""
from __future__ import annotations

import struct
from collections import namedtuple

# .msg primitive type -> (struct code, size = CDR alignment)
PRIMITIVES = {"bool": ("?", 1), "uint8": ("B", 1), "int8": ("b", 1), "uint16": ("H", 2), "int16": ("h", 2),
              "uint32": ("I", 4), "int32": ("i", 4), "uint64": ("Q", 8), "int64": ("q", 8),
              "float32": ("f", 4), "float64": ("d", 8)}
BYTES = "uint8[]"  # a byte sequence: allowed as the last field (its uint32 count is in the struct, the bytes follow)


class Layout:
    """The fields of one message after its Header, by name and ``.msg`` type.

    ``struct``: the fixed part as little-endian CDR from the 8-aligned offset after the Header (for a
    trailing ``uint8[]``, up to and including its uint32 count); ``names``: the field names in order;
    ``record``: a namedtuple class of those names (what a named reader returns)."""

    __slots__ = ("message", "fields", "names", "format", "struct", "record", "sequence")

    def __init__(self, message: str, fields: tuple[tuple[str, str], ...], record_name: str | None = None) -> None:
        self.message = message
        self.fields = tuple(fields)
        self.names = tuple(name for name, _ in self.fields)
        self.sequence = bool(self.fields) and self.fields[-1][1] == BYTES
        codes, offset = [], 0
        for i, (name, kind) in enumerate(self.fields):
            if kind == BYTES and i == len(self.fields) - 1:
                code, size = "I", 4  # the sequence's element count
            elif kind in PRIMITIVES:
                code, size = PRIMITIVES[kind]
            else:
                raise ValueError(f"{message}.{name}: type {kind!r} has no fixed layout here")
            pad = -offset % size
            if pad:
                codes.append(f"{pad}x")
            codes.append(code)
            offset += pad + size
        self.format = "".join(codes)
        self.struct = struct.Struct("<" + self.format)
        self.record = namedtuple(record_name or message, self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def __repr__(self) -> str:
        return f"Layout({self.message}: {', '.join(self.names)})"


PRESSURES = Layout("ChamberPressures", (("step", "uint64"), ("cap_pressure", "float64"), ("rod_pressure", "float64")))
STROKE = Layout("StrokeState", (("step", "uint64"), ("stroke", "float64"), ("stroke_rate", "float64")))
VALVE = Layout("ValveCommand", (("step", "uint64"), ("current", "float64"), ("saturated", "bool"),
                                ("fallback", "bool"), ("faults", "uint16")), record_name="ValveAnswer")
TELEMETRY = Layout("CornerTelemetry", (
    ("step", "uint64"), ("mode", "uint8"), ("actuator_force", "float64"), ("force_error", "float64"),
    ("stroke_reference", "float64"), ("stroke_reference_rate", "float64"), ("sliding_variable", "float64"),
    ("disturbance_estimate", "float64"), ("current", "float64"), ("saturated", "bool"), ("faults", "uint16")))
REFERENCE = Layout("StrokeReference", (
    ("step", "uint64"), ("stroke", "float64"), ("stroke_rate", "float64"), ("stroke_acceleration", "float64"),
    ("freshness", "uint64"), ("mac", BYTES)))

# Every message with a layout here, by its .msg name (all of them start with std_msgs/Header).
LAYOUTS = {layout.message: layout for layout in (PRESSURES, STROKE, VALVE, TELEMETRY, REFERENCE)}

# ValveCommand field after ``step`` -> the command attribute it carries (CornerCommand / a corner law).
VALVE_FROM_COMMAND = (("current", "current_a"), ("saturated", "saturated"), ("fallback", "fallback"),
                      ("faults", "faults"))
# CornerTelemetry field after ``step`` and ``mode`` -> the command attribute it carries. The law's own
# telemetry first, then what the output guard decided (a guarded law's current_a / saturated / faults).
TELEMETRY_FROM_LAW = (("actuator_force", "actuator_force_n"), ("force_error", "force_error_n"),
                      ("stroke_reference", "stroke_reference_m"),
                      ("stroke_reference_rate", "stroke_reference_rate_m_s"),
                      ("sliding_variable", "sliding_variable"), ("disturbance_estimate", "disturbance_estimate"))
TELEMETRY_FROM_GUARD = (("current", "current_a"), ("saturated", "saturated"), ("faults", "faults"))
TELEMETRY_FROM_COMMAND = TELEMETRY_FROM_LAW + TELEMETRY_FROM_GUARD
