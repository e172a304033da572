"""Which control steps a recorded message belongs to, and whether a bag holds every step that was published.

A lockstep run publishes one message per step on each per-step topic. The logger (imu_logger) reads
the step of every message it writes from the serialized bytes, without deserializing, to tell the
plant how far it has written (the plant's flow control, docs/recording.md), and the orchestrator
compares, per topic, the steps the plant knows were published with the steps the bag holds.

The step of a message:

- our per-step messages (``vehicle_dcc_msgs``: pressures, stroke, valve command, telemetry, stroke
  reference, and the plant's ``PlantState`` on ``/plant/state``): the ``step`` field after the header;
- ``sensor_msgs/Imu`` and ``rosgraph_msgs/Clock``: their stamp divided by the control period;
- ``/plant/state`` of a previous version's bag (``std_msgs/Float64MultiArray``): its first value,
  labelled ``step``.

No rclpy here: CDR is read with :mod:`struct` (about 1 µs a message).
"""
from __future__ import annotations

import struct
from collections.abc import Iterable, Mapping

from ..errors import BagError

# Per-step topics carry a std_msgs/Header first, then (our own types) `uint64 step`.
STEP_FIELD_TYPES = frozenset({
    "vehicle_dcc_msgs/msg/ChamberPressures", "vehicle_dcc_msgs/msg/StrokeState", "vehicle_dcc_msgs/msg/ValveCommand",
    "vehicle_dcc_msgs/msg/CornerTelemetry", "vehicle_dcc_msgs/msg/StrokeReference", "vehicle_dcc_msgs/msg/PlantState"})
STAMP_TYPES = frozenset({"sensor_msgs/msg/Imu", "rosgraph_msgs/msg/Clock"})
ARRAY_TYPES = frozenset({"std_msgs/msg/Float64MultiArray"})  # /plant/state of bags before PlantState
STEP_TYPES = STEP_FIELD_TYPES | STAMP_TYPES | ARRAY_TYPES

_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_STAMP = struct.Struct("<iI")
_F64 = struct.Struct("<d")


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) & ~(size - 1)


def message_step(type_name: str, data: bytes, period_ns: int) -> int:
    """The control step of one serialized (CDR, little endian) message of a per-step type."""
    if len(data) < 12 or data[1] != 1:
        raise BagError(f"a {type_name} message of {len(data)} bytes is not little-endian CDR")
    body = memoryview(data)[4:]  # after the 4-byte encapsulation header; CDR aligns from here
    try:
        if type_name in STAMP_TYPES:
            sec, nanosec = _STAMP.unpack_from(body, 0)
            return (sec * 1_000_000_000 + nanosec) // period_ns
        if type_name in STEP_FIELD_TYPES:
            (length,) = _U32.unpack_from(body, 8)  # header.frame_id: uint32 length (with the NUL), bytes
            return _U64.unpack_from(body, _align(12 + length, 8))[0]
        if type_name in ARRAY_TYPES:
            (dims,) = _U32.unpack_from(body, 0)
            offset = 4
            for _ in range(dims):  # MultiArrayDimension: string label, uint32 size, uint32 stride
                (length,) = _U32.unpack_from(body, offset)
                offset = _align(offset + 4 + length, 4) + 8
            offset += 4  # data_offset
            (count,) = _U32.unpack_from(body, offset)
            if count == 0:
                raise BagError(f"a {type_name} message holds no values, so no step")
            return int(_F64.unpack_from(body, _align(offset + 4, 8))[0])
    except struct.error as err:
        raise BagError(f"a {type_name} message of {len(data)} bytes is cut short ({err})") from err
    raise BagError(f"message type {type_name!r} carries no control step")


def ranges(steps: Iterable[int]) -> list[list[int]]:
    """Sorted steps as ``[[first, last], ...]`` runs: a whole run's steps fit in a line of JSON."""
    out: list[list[int]] = []
    for k in sorted(set(steps)):
        if out and k == out[-1][1] + 1:
            out[-1][1] = k
        else:
            out.append([k, k])
    return out


def expand(runs: Iterable[Iterable[int]]) -> set[int]:
    return {k for first, last in runs for k in range(int(first), int(last) + 1)}


def bag_steps(path, period_ns: int, topics: Iterable[str]) -> dict[str, dict[int, int]]:
    """Per topic (of ``topics``): how many messages the bag holds for each step.

    A file a killed logger left unfinished is read as far as it is readable, without changing it
    (``vehicle-dcc bag recover`` rewrites it), so the gaps are named even then."""
    from mcap.records import Channel, Message, Schema  # noqa: PLC0415

    from .files import bag_files  # noqa: PLC0415
    from .reader import BagReader, is_finished, scan_records  # noqa: PLC0415

    wanted = set(topics)
    counts: dict[str, dict[int, int]] = {t: {} for t in wanted}

    def count(topic: str, type_name: str, data: bytes) -> None:
        step = message_step(type_name, data, period_ns)
        counts[topic][step] = counts[topic].get(step, 0) + 1

    for f in bag_files(path):
        if is_finished(f):
            reader = BagReader(f)
            present = sorted(wanted & set(reader.topics))
            if present:
                for msg in BagReader(f, topics=present).messages():
                    count(msg.topic, reader.topics[msg.topic].type_name, msg.data)
            continue
        schemas: dict[int, str] = {}
        channels: dict[int, tuple[str, int]] = {}
        for record in scan_records(f)[0]:
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                channels[record.id] = (record.topic, record.schema_id)
            elif isinstance(record, Message) and record.channel_id in channels:
                topic, schema_id = channels[record.channel_id]
                if topic in wanted:
                    count(topic, schemas.get(schema_id, ""), record.data)
    return counts


def compare(published: Mapping[str, Iterable[Iterable[int]]], recorded: Mapping[str, Mapping[int, int]],
            *, shown: int = 10) -> dict:
    """What the bag lacks and what it holds twice, per topic: ``{"complete", "missing", "repeated", "summary"}``.

    ``published``: per topic, the step ranges known to have been published; ``recorded``: per topic, the
    message count per step in the bag. ``missing[topic]`` / ``repeated[topic]``: ``{"count", "steps"}``
    (the first ``shown`` steps).
    """
    missing: dict[str, dict] = {}
    repeated: dict[str, dict] = {}
    for topic in sorted(published):
        want = expand(published[topic])
        have = recorded.get(topic, {})
        lacks = sorted(want - set(have))
        twice = sorted(k for k, n in have.items() if n > 1)
        if lacks:
            missing[topic] = {"count": len(lacks), "steps": lacks[:shown]}
        if twice:
            repeated[topic] = {"count": len(twice), "steps": twice[:shown]}
    parts = [f"{t} lacks {v['count']} step(s) {v['steps']}" for t, v in missing.items()]
    parts += [f"{t} holds {v['count']} step(s) more than once {v['steps']}" for t, v in repeated.items()]
    return {"complete": not missing and not repeated, "missing": missing, "repeated": repeated,
            "summary": "; ".join(parts) if parts else "every published step recorded exactly once"}


class StepLog:
    """The steps published on one topic, kept as runs (``[[first, last], ...]``), added in step order.

    A step at or below the newest one is taken as already logged (a re-send), so adding is O(1)."""

    def __init__(self) -> None:
        self.runs: list[list[int]] = []

    @property
    def newest(self) -> int:
        return self.runs[-1][1] if self.runs else -1

    def add(self, step: int) -> None:
        if self.runs and step <= self.runs[-1][1]:
            return
        if self.runs and step == self.runs[-1][1] + 1:
            self.runs[-1][1] = step
        else:
            self.runs.append([step, step])


def same_message(a, b) -> bool:
    """Two ROS messages with the same fields, floats compared bit for bit (a NaN equals the same NaN).

    The serialized bytes of one message are not always the same: CDR padding is not cleared, so a
    re-sent sample can differ from the first in its padding bytes while every field is equal."""
    if hasattr(a, "get_fields_and_field_types"):
        return type(a) is type(b) and all(same_message(getattr(a, f), getattr(b, f))
                                          for f in a.get_fields_and_field_types())
    if isinstance(a, float):
        return isinstance(b, float) and _F64.pack(a) == _F64.pack(b)
    if hasattr(a, "tobytes"):  # array.array, numpy arrays (fixed-size ROS arrays)
        return hasattr(b, "tobytes") and len(a) == len(b) and a.tobytes() == b.tobytes()
    if isinstance(a, (list, tuple)):
        return isinstance(b, (list, tuple)) and len(a) == len(b) and all(same_message(x, y) for x, y in zip(a, b))
    return a == b
