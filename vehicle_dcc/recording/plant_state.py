"""The ``/plant/state`` message: which run-record signal is which ``vehicle_dcc_msgs/PlantState`` field,
the message packed as CDR bytes, and the record row read back from a decoded message.

No rclpy here (the bag reader and the tests use it as well as ``plant_sim``). The message
(msg_defs/msg/PlantState.msg, with BodyState and CornerState) carries one step of the run record:
the plant's ``log_row()`` and the commands it applied, every real value as float64 (so a report
rebuilds the record bit for bit), under names a Foxglove or PlotJuggler user can read
(``/plant/state.body.heave_acceleration``, ``/plant/state.corners[0].stroke``).

Why packed bytes: the plant publishes this message every step when recording. Filling a PlantState
object with its six CornerState children and letting rclpy serialize it cost 73-94 µs a step here,
packing the same layout with :mod:`struct` about 14 µs, the old Float64MultiArray 75-79 µs
(bench/bench_plant_state.py; docs/recording.md). The layout is exactly rclpy's (little-endian
CDR, padding bytes zero); ``test_plant_state.py`` checks it against rclpy's own serialization.

Bags of the previous version carry ``/plant/state`` as ``std_msgs/Float64MultiArray`` (one layout
dimension per record key); :func:`legacy_row` reads those, so old bags still load. Bags of either
kind from before the hydraulic and friction arrays were logged (ADDED_CORNER_FIELDS: valve opening,
supply flow, valve power, friction force) read those four as NaN per corner, so the rebuilt record
has every key and the metrics that need them come out NaN (vehicle_dcc.sim.metrics).
"""
from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from typing import Any

from ..errors import BagError

TYPE = "vehicle_dcc_msgs/msg/PlantState"
LEGACY_TYPE = "std_msgs/msg/Float64MultiArray"
FRAME_ID = "base_link"   # REP 105: the body the state describes

# run-record key -> message field. Keys are plant.LOG_SCALARS / LOG_ARRAYS and engine.COMMAND_FIELDS;
# test_plant_state.py checks that these tables cover them exactly.
TIME_FIELD = ("time_s", "time")
BODY_FIELDS = (("heave_m", "heave"), ("pitch_rad", "pitch"), ("roll_rad", "roll"),
               ("body_accel_m_s2", "heave_acceleration"), ("pitch_accel_rad_s2", "pitch_acceleration"),
               ("roll_accel_rad_s2", "roll_acceleration"))
CORNER_FIELDS = (("actuator_force_n", "actuator_force"), ("end_stop_force_n", "end_stop_force"),
                 ("tire_force_n", "tire_force"), ("stroke_m", "stroke"), ("cap_pressure_pa", "cap_pressure"),
                 ("rod_pressure_pa", "rod_pressure"), ("road_m", "road_height"), ("wheel_m", "wheel_displacement"),
                 ("valve_opening_a", "valve_opening"), ("supply_flow_m3_s", "supply_flow"),
                 ("valve_power_w", "valve_power"), ("friction_force_n", "friction_force"))
# Fields this version added (issue 22): a bag of an earlier version lacks them, and its rows read
# them as NaN (so the metrics that need them are NaN, never a made-up 0). Other fields are required.
ADDED_CORNER_FIELDS = frozenset(("valve_opening_a", "supply_flow_m3_s", "valve_power_w", "friction_force_n"))
# (record key, CornerCommand attribute, message field), in the message's field order.
COMMAND_FIELDS = (("current_a", "current_a", "valve_current"), ("force_error_n", "force_error_n", "force_error"),
                  ("stroke_reference_m", "stroke_reference_m", "stroke_reference"),
                  ("sliding_variable", "sliding_variable", "sliding_variable"),
                  ("disturbance_estimate", "disturbance_estimate", "disturbance_estimate"),
                  ("saturated", "saturated", "saturated"), ("fallback", "fallback", "fallback"),
                  ("faults", "faults", "faults"))
ROW_KEYS = frozenset([TIME_FIELD[0], *(k for k, _ in BODY_FIELDS), *(k for k, _ in CORNER_FIELDS)])

_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian
_HEAD = struct.Struct("<iII")         # header.stamp sec, nanosec, frame_id length
_U32 = struct.Struct("<I")
_F64 = struct.Struct("<d")
# step, time, commanded, 7 pad bytes (BodyState starts with a float64), the six body values
_STEP_BODY = struct.Struct("<Qd?7x6d")
# per corner after its id (8-aligned): 12 plant values, 5 command float64, saturated, fallback, faults
_CORNER = struct.Struct(f"<{len(CORNER_FIELDS) + 5}d??H")


def _pad(offset: int, size: int) -> bytes:
    return b"\x00" * (-offset % size)


def pack(step: int, stamp: tuple[int, int], row: Mapping[str, Any], commands: Sequence[Any] | None,
         corner_ids: Sequence[str]) -> bytes:
    """The serialized PlantState of one step: ``row`` = ``plant.log_row()``, ``commands`` the applied
    CornerCommand-like objects (None: no controller, every command field 0), ``stamp`` = (sec, nanosec)."""
    unknown = set(row) - ROW_KEYS
    if unknown:  # a new log signal needs a field in PlantState.msg, or it would silently leave the bag
        raise BagError(f"/plant/state has no field for the log signal(s) {sorted(unknown)}: add them to "
                       "msg_defs/msg/PlantState.msg and vehicle_dcc/recording/plant_state.py")
    frame = FRAME_ID.encode() + b"\x00"
    out = [_ENCAPSULATION, _HEAD.pack(stamp[0], stamp[1], len(frame)), frame]
    offset = 12 + len(frame)            # CDR aligns relative to the payload, after the encapsulation
    out.append(_pad(offset, 8))
    offset += -offset % 8
    body = [float(row[key]) for key, _ in BODY_FIELDS]
    out.append(_STEP_BODY.pack(int(step), float(row[TIME_FIELD[0]]), commands is not None, *body))
    offset += _STEP_BODY.size
    n = len(corner_ids)
    out.append(_U32.pack(n))
    offset += 4
    columns = [row[key].tolist() if hasattr(row[key], "tolist") else list(row[key]) for key, _ in CORNER_FIELDS]
    for i, corner in enumerate(corner_ids):
        name = corner.encode() + b"\x00"
        out.append(_pad(offset, 4))
        offset += -offset % 4
        out.append(_U32.pack(len(name)))
        out.append(name)
        offset += 4 + len(name)
        out.append(_pad(offset, 8))
        offset += -offset % 8
        c = commands[i] if commands is not None else None
        if c is None:
            command = (0.0, 0.0, 0.0, 0.0, 0.0, False, False, 0)
        else:
            command = (float(c.current_a), float(c.force_error_n), float(c.stroke_reference_m),
                       float(c.sliding_variable), float(c.disturbance_estimate), bool(c.saturated),
                       bool(c.fallback), int(c.faults))
        out.append(_CORNER.pack(*(col[i] for col in columns), *command))
        offset += _CORNER.size
    return b"".join(out)


def row_from_message(msg) -> tuple[int, dict[str, Any], dict[str, list[float]] | None]:
    """(step, log row, command values by record key or None) of a decoded PlantState (any decoder's
    object with the message's attribute names: rclpy's class, mcap_ros2's dynamic one)."""
    import numpy as np  # noqa: PLC0415

    row: dict[str, Any] = {TIME_FIELD[0]: float(msg.time)}
    for key, name in BODY_FIELDS:
        row[key] = float(getattr(msg.body, name))
    corners = list(msg.corners)
    for key, name in CORNER_FIELDS:
        if key in ADDED_CORNER_FIELDS and corners and not hasattr(corners[0], name):
            row[key] = np.full(len(corners), np.nan)  # a bag of an earlier PlantState: not recorded
            continue
        row[key] = np.array([float(getattr(c, name)) for c in corners], dtype=np.float64)
    commands = None
    if msg.commanded:
        commands = {key: [float(getattr(c, name)) for c in corners] for key, _, name in COMMAND_FIELDS}
    return int(msg.step), row, commands


def legacy_row(msg) -> tuple[int, dict[str, Any], dict[str, list[float]] | None]:
    """The same from a previous version's ``std_msgs/Float64MultiArray`` ``/plant/state``: one layout
    dimension per record key (``step``, the log row's keys, ``command.<key>``), stride 0 for a scalar."""
    import numpy as np  # noqa: PLC0415

    labels = [(d.label, int(d.size), int(d.stride) != 0) for d in msg.layout.dim]
    data = msg.data
    if sum(size for _, size, _ in labels) != len(data):
        raise BagError(f"/plant/state (Float64MultiArray): layout sizes add up to "
                       f"{sum(size for _, size, _ in labels)}, the message holds {len(data)} values")
    row: dict[str, Any] = {}
    commands: dict[str, list[float]] = {}
    offset = 0
    step = None
    for label, size, is_array in labels:
        block = [float(v) for v in data[offset:offset + size]]
        offset += size
        if label == "step":
            step = int(block[0])
        elif label.startswith("command."):
            commands[label[len("command."):]] = block
        else:
            row[label] = np.array(block, dtype=np.float64) if is_array else block[0]
    if step is None:
        raise BagError("/plant/state (Float64MultiArray): message has no 'step' block")
    width = next((len(row[key]) for key, _ in CORNER_FIELDS if key in row), 0)
    for key in ADDED_CORNER_FIELDS - set(row):  # never recorded by that version: NaN, not 0
        row[key] = np.full(width, np.nan)
    return step, row, commands or None


def reader_for(type_name: str, project_version: str | None = None):
    """The row reader for a recorded ``/plant/state`` type, or a BagError naming the type and the bag's version."""
    if type_name == TYPE:
        return row_from_message
    if type_name == LEGACY_TYPE:
        return legacy_row
    raise BagError(f"/plant/state is recorded as {type_name!r} (bag written by vehicle_dcc "
                   f"{project_version or 'of an unknown version'}); this version reads {TYPE} and the "
                   f"previous {LEGACY_TYPE}")


__all__ = ["ADDED_CORNER_FIELDS", "BODY_FIELDS", "COMMAND_FIELDS", "CORNER_FIELDS", "FRAME_ID", "LEGACY_TYPE", "ROW_KEYS", "TIME_FIELD",
           "TYPE", "legacy_row", "pack", "reader_for", "row_from_message"]
