"""The prototype-style CAN mapping of both architectures: DBC frames, frame lengths and bus load.

What it owns:
- the CAN database (``config/can/vehicle_dcc.dbc``, built here with ``cantools`` for any axle
  count): one servo-module status frame and one telemetry frame per corner as an STM32 servo
  module would send them (16-bit raw values with factor/offset), the IMU frames, and the
  central controller's per-corner stroke-reference frames with a SecOC-style truncated freshness
  value and truncated authenticator;
- the frame length of a CAN 2.0A (11-bit id) frame, nominal and with worst-case bit stuffing
  (Davis, Burns, Bril, Lukkien 2007; docs/paper.md §8);
- the per-cycle frame schedule of each architecture, the resulting bus load at 500 kbit/s, and
  the largest axle count the centralized scheme fits under a load limit.

Schedules (one control period = one bus cycle; see docs/bus.md):
- DCC: control needs no bus frame (each corner closes its loops from its own wired sensors).
  Monitoring (optional): the IMU frames and one telemetry frame per corner.
- Centralized: control needs the IMU attitude frame, every corner's status frame up to the
  central controller and every corner's stroke reference down. Monitoring: the IMU
  acceleration frame and one telemetry frame per corner.

Pure: no rclpy, no I/O except :func:`write_dbc`.
"""
from __future__ import annotations

import hashlib
import hmac
import math
from dataclasses import dataclass
from pathlib import Path

import cantools
from cantools.database.can import Database, Message, Node, Signal
from cantools.database.can.formats.dbc import DbcSpecifics
from cantools.database.conversion import BaseConversion

from ..architectures import BUS_SCHEMES
from ..corners import MAX_AXLES, MIN_AXLES, corner_ids
from ..errors import ConfigError

BITRATE_BIT_S = 500_000
"""The prototype's vehicle bus: CAN 2.0A at 500 kbit/s (2 us per bit)."""

DEFAULT_LOAD_LIMIT_PCT = 50.0
"""Design limit for a safety-critical bus. Common practice keeps such buses at 30-50 % worst-case
load and never above 70-80 % (performance.md); 50 % is the upper end of the comfortable band and
leaves room for event frames, diagnostics and error frames."""

ARCHITECTURES = BUS_SCHEMES

# Frame ids (11-bit). Lower id wins arbitration: control-critical frames get the low ids.
IMU_ATTITUDE_ID = 0x080
STROKE_REFERENCE_BASE_ID = 0x100
CORNER_STATUS_BASE_ID = 0x180
IMU_ACCEL_ID = 0x300
CORNER_TELEMETRY_BASE_ID = 0x380

SECOC_FRESHNESS_BITS = 8   # truncated freshness value carried in the frame (AUTOSAR SecOC profile 1 style)
SECOC_MAC_BITS = 24        # truncated authenticator carried in the frame
SECOC_MAC_BYTES = SECOC_MAC_BITS // 8

CENTRAL_NODE = "CENTRAL"
IMU_NODE = "IMU"
MONITOR_NODE = "MONITOR"

# Raw scalings: what a 16-bit STM32 servo module would put on the bus.
PRESSURE_SCALE_PA = 500.0          # uint16: 0 .. 32.77 MPa absolute (supply is 25 MPa)
STROKE_SCALE_M = 5.0e-6            # uint16 with offset: -0.2 .. +0.1277 m covers both end stops
STROKE_OFFSET_M = -0.2
CURRENT_SCALE_A = 1.0e-6           # int16: +/- 32.8 mA (rated +/- 10 mA)
STROKE_RATE_SCALE_M_S = 1.0e-4     # int16: +/- 3.28 m/s
ANGLE_SCALE_RAD = 1.0e-4           # int16: +/- 3.28 rad
ANGULAR_RATE_SCALE_RAD_S = 1.0e-4  # int16: +/- 3.28 rad/s
ACCEL_SCALE_M_S2 = 1.0e-3          # int16: +/- 32.8 m/s^2
FORCE_SCALE_N = 5.0                # int16: +/- 163.8 kN (P1*A1 at supply pressure is 142 kN)


def frame_bits_nominal(data_bytes: int) -> int:
    """Bits of a standard-id data frame without stuffing, including the 3-bit intermission: 47 + 8n."""
    _check_dlc(data_bytes)
    return 47 + 8 * data_bytes


def frame_bits_worst(data_bytes: int) -> int:
    """Bits with worst-case stuffing: 8n + 47 + floor((34 + 8n - 1) / 4) (Davis et al. 2007).

    The 34 + 8n stuffable bits (arbitration, control, data, CRC) can gain one stuff bit per four
    after the first; the CRC delimiter, ACK, EOF and intermission are never stuffed.
    """
    _check_dlc(data_bytes)
    return 8 * data_bytes + 47 + (34 + 8 * data_bytes - 1) // 4


def _check_dlc(data_bytes: int) -> None:
    if not isinstance(data_bytes, int) or isinstance(data_bytes, bool) or not 0 <= data_bytes <= 8:
        raise ConfigError(f"CAN data length = {data_bytes!r}: a classic CAN frame carries 0 to 8 bytes")


def cycle_bits(cycle_s: float, bitrate_bit_s: int = BITRATE_BIT_S) -> float:
    """Bit times in one bus cycle (2000 for 4 ms at 500 kbit/s)."""
    if not (cycle_s > 0.0 and math.isfinite(cycle_s)):
        raise ConfigError(f"CAN cycle = {cycle_s!r} s: must be a positive finite time")
    if not (bitrate_bit_s > 0 and math.isfinite(bitrate_bit_s)):
        raise ConfigError(f"CAN bitrate = {bitrate_bit_s!r} bit/s: must be positive")
    return cycle_s * bitrate_bit_s


# ----------------------------------------------------------------------------------------------
# The database


def _signal(name: str, start: int, length: int, *, scale: float = 1.0, offset: float = 0.0,
            signed: bool = False, unit: str | None = None, comment: str | None = None,
            receivers: list[str] | None = None) -> Signal:
    """A little-endian (STM32 byte order) signal whose physical range is its raw range."""
    raw_lo, raw_hi = ((-(1 << (length - 1)), (1 << (length - 1)) - 1) if signed else (0, (1 << length) - 1))
    return Signal(name=name, start=start, length=length, byte_order="little_endian", is_signed=signed,
                  conversion=BaseConversion.factory(scale=scale, offset=offset),
                  minimum=_tidy(raw_lo * scale + offset), maximum=_tidy(raw_hi * scale + offset), unit=unit,
                  comment=comment, receivers=receivers or [])


def _tidy(value: float) -> float:
    """Physical range limits without binary noise (0.127675, not 0.12767500000000004)."""
    return float(f"{value:.9g}")


def servo_node(corner: str) -> str:
    return f"SERVO_{corner.upper()}"


def corner_status_name(corner: str) -> str:
    return f"CornerStatus_{corner.upper()}"


def corner_telemetry_name(corner: str) -> str:
    return f"CornerTelemetry_{corner.upper()}"


def stroke_reference_name(corner: str) -> str:
    return f"StrokeReference_{corner.upper()}"


IMU_ATTITUDE = "ImuAttitude"
IMU_ACCEL = "ImuAccel"


def build_database(axles: int = MAX_AXLES, *, cycle_s: float = 0.004) -> Database:
    """The CAN database of a vehicle with ``axles`` axles (frames of both architectures)."""
    corners = corner_ids(axles)
    cycle_ms = int(round(cycle_s * 1000.0))
    servos = [servo_node(c) for c in corners]
    messages = [
        Message(frame_id=IMU_ATTITUDE_ID, name=IMU_ATTITUDE, length=8, senders=[IMU_NODE], cycle_time=cycle_ms,
                comment="Body attitude at the centre of gravity; the centralized controller's only input",
                signals=[
                    _signal("Pitch", 0, 16, scale=ANGLE_SCALE_RAD, signed=True, unit="rad",
                            comment="pitch, positive nose-up", receivers=[CENTRAL_NODE, MONITOR_NODE]),
                    _signal("Roll", 16, 16, scale=ANGLE_SCALE_RAD, signed=True, unit="rad",
                            comment="roll, positive left side up", receivers=[CENTRAL_NODE, MONITOR_NODE]),
                    _signal("PitchRate", 32, 16, scale=ANGULAR_RATE_SCALE_RAD_S, signed=True, unit="rad/s",
                            receivers=[CENTRAL_NODE, MONITOR_NODE]),
                    _signal("RollRate", 48, 16, scale=ANGULAR_RATE_SCALE_RAD_S, signed=True, unit="rad/s",
                            receivers=[CENTRAL_NODE, MONITOR_NODE]),
                ]),
        Message(frame_id=IMU_ACCEL_ID, name=IMU_ACCEL, length=8, senders=[IMU_NODE], cycle_time=cycle_ms,
                comment="Body acceleration without gravity and yaw rate, for ride monitoring",
                signals=[
                    _signal("AccelX", 0, 16, scale=ACCEL_SCALE_M_S2, signed=True, unit="m/s^2",
                            receivers=[MONITOR_NODE]),
                    _signal("AccelY", 16, 16, scale=ACCEL_SCALE_M_S2, signed=True, unit="m/s^2",
                            receivers=[MONITOR_NODE]),
                    _signal("AccelZ", 32, 16, scale=ACCEL_SCALE_M_S2, signed=True, unit="m/s^2",
                            receivers=[MONITOR_NODE]),
                    _signal("YawRate", 48, 16, scale=ANGULAR_RATE_SCALE_RAD_S, signed=True, unit="rad/s",
                            receivers=[MONITOR_NODE]),
                ]),
    ]
    for i, corner in enumerate(corners):
        servo = servo_node(corner)
        messages.append(Message(
            frame_id=STROKE_REFERENCE_BASE_ID + i, name=stroke_reference_name(corner), length=8,
            senders=[CENTRAL_NODE], cycle_time=cycle_ms,
            comment=f"Stroke set-point for corner {corner} (centralized scheme), SecOC-style secured",
            signals=[
                _signal("Stroke", 0, 16, scale=STROKE_SCALE_M, offset=STROKE_OFFSET_M, unit="m",
                        comment="reference stroke x_d, extension positive", receivers=[servo]),
                _signal("StrokeRate", 16, 16, scale=STROKE_RATE_SCALE_M_S, signed=True, unit="m/s",
                        receivers=[servo]),
                _signal("Freshness", 32, SECOC_FRESHNESS_BITS,
                        comment="least significant bits of the sender's freshness counter", receivers=[servo]),
                _signal("Mac", 40, SECOC_MAC_BITS,
                        comment="truncated HMAC-SHA256 over id, payload and full freshness value",
                        receivers=[servo]),
            ]))
        messages.append(Message(
            frame_id=CORNER_STATUS_BASE_ID + i, name=corner_status_name(corner), length=8, senders=[servo],
            cycle_time=cycle_ms, comment=f"Servo-module sensor status of corner {corner}",
            signals=[
                _signal("CapPressure", 0, 16, scale=PRESSURE_SCALE_PA, unit="Pa",
                        comment="absolute cap-chamber pressure P1", receivers=[CENTRAL_NODE, MONITOR_NODE]),
                _signal("RodPressure", 16, 16, scale=PRESSURE_SCALE_PA, unit="Pa",
                        comment="absolute rod-chamber pressure P2", receivers=[CENTRAL_NODE, MONITOR_NODE]),
                _signal("Stroke", 32, 16, scale=STROKE_SCALE_M, offset=STROKE_OFFSET_M, unit="m",
                        comment="actuator stroke, extension positive, 0 at static equilibrium",
                        receivers=[CENTRAL_NODE, MONITOR_NODE]),
                _signal("ValveCurrent", 48, 16, scale=CURRENT_SCALE_A, signed=True, unit="A",
                        comment="servo-valve coil current, positive extends", receivers=[CENTRAL_NODE,
                                                                                         MONITOR_NODE]),
            ]))
        messages.append(Message(
            frame_id=CORNER_TELEMETRY_BASE_ID + i, name=corner_telemetry_name(corner), length=8, senders=[servo],
            cycle_time=cycle_ms, comment=f"Controller telemetry of corner {corner}, for the monitor only",
            signals=[
                _signal("ActuatorForce", 0, 16, scale=FORCE_SCALE_N, signed=True, unit="N",
                        comment="P1*A1 - P2*A2", receivers=[MONITOR_NODE]),
                _signal("ForceError", 16, 16, scale=FORCE_SCALE_N, signed=True, unit="N",
                        comment="actuator force minus static target (eq. 20)", receivers=[MONITOR_NODE]),
                _signal("StrokeReference", 32, 16, scale=STROKE_SCALE_M, offset=STROKE_OFFSET_M, unit="m",
                        receivers=[MONITOR_NODE]),
                _signal("Mode", 48, 2, comment="0 DCC, 1 servo, 2 passive", receivers=[MONITOR_NODE]),
                _signal("Saturated", 50, 1, receivers=[MONITOR_NODE]),
                _signal("Faults", 51, 5, comment="FAULT_* bit set", receivers=[MONITOR_NODE]),
                _signal("AliveCounter", 56, 4, receivers=[MONITOR_NODE]),
            ]))
    nodes = [Node(name) for name in (IMU_NODE, CENTRAL_NODE, MONITOR_NODE, *servos)]
    # DbcSpecifics lets the writer emit GenMsgCycleTime for every frame.
    db = Database(messages=messages, nodes=nodes, version=f"vehicle_dcc {axles} axles",
                  dbc_specifics=DbcSpecifics())
    db.refresh()
    return db


def dbc_text(axles: int = MAX_AXLES, *, cycle_s: float = 0.004) -> str:
    """The DBC text of :func:`build_database` (what config/can/vehicle_dcc.dbc holds for 6 axles)."""
    # cantools writes CRLF; LF keeps the committed file diff-friendly and cantools reads both.
    return build_database(axles, cycle_s=cycle_s).as_dbc_string().replace("\r\n", "\n")


def write_dbc(path: Path | str, axles: int = MAX_AXLES, *, cycle_s: float = 0.004) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(dbc_text(axles, cycle_s=cycle_s))
    return out


def default_dbc_path() -> Path:
    from ..params import default_config_dir  # noqa: PLC0415

    return default_config_dir() / "can" / "vehicle_dcc.dbc"


def load_dbc(path: Path | str | None = None) -> Database:
    """Read a DBC with cantools (the committed 6-axle file by default)."""
    db = cantools.database.load_file(str(path or default_dbc_path()))
    if not isinstance(db, Database):
        raise ConfigError(f"{path}: not a CAN database")
    return db


# ----------------------------------------------------------------------------------------------
# SecOC-style authentication of the stroke references


def secoc_mac(key: bytes, frame_id: int, authentic_payload: bytes, freshness: int) -> bytes:
    """Truncated authenticator of a secured frame.

    Like AUTOSAR SecOC, the MAC covers the data id (here the CAN id), the authentic payload and the
    COMPLETE freshness value, while the frame carries only its low bits; the receiver rebuilds the
    full value from its own counter. HMAC-SHA256 stands in for the usual AES-CMAC (no AES in the
    standard library); truncated to 24 bits.
    """
    if freshness < 0:
        raise ConfigError(f"freshness = {freshness}: must be non-negative")
    data = frame_id.to_bytes(2, "big") + bytes(authentic_payload) + int(freshness).to_bytes(8, "big")
    return hmac.new(key, data, hashlib.sha256).digest()[:SECOC_MAC_BYTES]


def encode_stroke_reference(db: Database, corner: str, stroke_m: float, stroke_rate_m_s: float,
                            freshness: int, key: bytes) -> bytes:
    """The 8 data bytes of one corner's secured stroke-reference frame."""
    msg = db.get_message_by_name(stroke_reference_name(corner))
    truncated = freshness & ((1 << SECOC_FRESHNESS_BITS) - 1)
    unsigned = msg.encode({"Stroke": stroke_m, "StrokeRate": stroke_rate_m_s, "Freshness": truncated, "Mac": 0},
                          scaling=True, strict=True)
    mac = secoc_mac(key, msg.frame_id, unsigned[:5], freshness)
    return unsigned[:5] + mac


def verify_stroke_reference(db: Database, corner: str, data: bytes, freshness: int, key: bytes) -> dict | None:
    """Decoded signals if ``data`` authenticates for the receiver's expected ``freshness``, else None."""
    msg = db.get_message_by_name(stroke_reference_name(corner))
    if len(data) != msg.length:
        return None
    signals = msg.decode(data, decode_choices=False)
    if signals["Freshness"] != freshness & ((1 << SECOC_FRESHNESS_BITS) - 1):
        return None
    if not hmac.compare_digest(secoc_mac(key, msg.frame_id, data[:5], freshness), data[5:8]):
        return None
    return signals


def encode_corner_status(db: Database, corner: str, *, cap_pressure_pa: float, rod_pressure_pa: float,
                         stroke_m: float, current_a: float) -> bytes:
    """The 8 data bytes a corner's servo module sends (values outside a signal's range are errors)."""
    msg = db.get_message_by_name(corner_status_name(corner))
    return msg.encode({"CapPressure": cap_pressure_pa, "RodPressure": rod_pressure_pa, "Stroke": stroke_m,
                       "ValveCurrent": current_a}, scaling=True, strict=True)


def decode_corner_status(db: Database, corner: str, data: bytes) -> dict[str, float]:
    return dict(db.get_message_by_name(corner_status_name(corner)).decode(data, decode_choices=False))


# ----------------------------------------------------------------------------------------------
# Schedules and load


@dataclass(frozen=True)
class ScheduledFrame:
    """One frame sent once per bus cycle."""

    name: str
    frame_id: int
    data_bytes: int
    role: str  # "control" (a control loop depends on it) or "monitoring"


def schedule(architecture: str, axles: int, db: Database | None = None, *,
             corner_status_up: bool = True) -> list[ScheduledFrame]:
    """Every frame one bus cycle carries for ``architecture`` on an ``axles``-axle vehicle.

    ``corner_status_up=False`` is the lighter centralized variant in which the servo modules close
    their position loops locally and the central node sends references from the IMU alone (what
    this project's M-PID node needs); the status frames then drop out of the schedule.

    Works for any axle count >= 1 (the bus arithmetic does not need a vehicle model), so the
    fit limit can be searched beyond the 2..6 axles the vehicle models cover.
    """
    if architecture not in ARCHITECTURES:
        raise ConfigError(f"architecture = {architecture!r}: one of {', '.join(ARCHITECTURES)}")
    if not isinstance(axles, int) or isinstance(axles, bool) or axles < 1:
        raise ConfigError(f"axles = {axles!r}: must be a whole number >= 1")
    if db is None:
        db = build_database(MIN_AXLES)
    # Every corner's frame of one kind has the same layout, so lengths come from corner l1's; this
    # lets the schedule extend past the 6 axles a database is built for.
    lengths = {
        IMU_ATTITUDE: db.get_message_by_name(IMU_ATTITUDE).length,
        IMU_ACCEL: db.get_message_by_name(IMU_ACCEL).length,
        "status": db.get_message_by_name(corner_status_name("l1")).length,
        "reference": db.get_message_by_name(stroke_reference_name("l1")).length,
        "telemetry": db.get_message_by_name(corner_telemetry_name("l1")).length,
    }

    def frame(name: str, kind: str, frame_id: int, role: str) -> ScheduledFrame:
        return ScheduledFrame(name, frame_id, lengths[kind], role)

    corners = [f"{side}{axle}" for axle in range(1, axles + 1) for side in ("l", "r")]
    frames: list[ScheduledFrame] = []
    imu_role = "control" if architecture == "centralized" else "monitoring"
    frames.append(frame(IMU_ATTITUDE, IMU_ATTITUDE, IMU_ATTITUDE_ID, imu_role))
    frames.append(frame(IMU_ACCEL, IMU_ACCEL, IMU_ACCEL_ID, "monitoring"))
    for i, corner in enumerate(corners):
        if architecture == "centralized" and corner_status_up:
            frames.append(frame(corner_status_name(corner), "status", CORNER_STATUS_BASE_ID + i, "control"))
        if architecture == "centralized":
            frames.append(frame(stroke_reference_name(corner), "reference", STROKE_REFERENCE_BASE_ID + i, "control"))
        frames.append(frame(corner_telemetry_name(corner), "telemetry", CORNER_TELEMETRY_BASE_ID + i, "monitoring"))
    return frames


@dataclass(frozen=True)
class BusLoad:
    """Frames and load of one bus cycle, split into control-critical and monitoring traffic."""

    architecture: str
    axles: int
    cycle_s: float
    bitrate_bit_s: int
    control_frames: int
    monitoring_frames: int
    control_bits_nominal: int
    control_bits_worst: int
    monitoring_bits_nominal: int
    monitoring_bits_worst: int

    @property
    def capacity_bits(self) -> float:
        return cycle_bits(self.cycle_s, self.bitrate_bit_s)

    @property
    def control_load_pct(self) -> float:
        """Worst-case (stuffed) load of the control-critical frames [%]."""
        return 100.0 * self.control_bits_worst / self.capacity_bits

    @property
    def control_load_nominal_pct(self) -> float:
        return 100.0 * self.control_bits_nominal / self.capacity_bits

    @property
    def monitoring_load_pct(self) -> float:
        return 100.0 * self.monitoring_bits_worst / self.capacity_bits

    @property
    def total_load_pct(self) -> float:
        return 100.0 * (self.control_bits_worst + self.monitoring_bits_worst) / self.capacity_bits

    def as_dict(self) -> dict[str, float | int | str]:
        return {
            "can_frames_per_cycle": self.control_frames,
            "can_load_pct": self.control_load_pct,
            "can_load_nominal_pct": self.control_load_nominal_pct,
            "can_monitoring_frames_per_cycle": self.monitoring_frames,
            "can_monitoring_load_pct": self.monitoring_load_pct,
            "can_total_load_pct": self.total_load_pct,
            "can_bitrate_bit_s": self.bitrate_bit_s,
            "can_cycle_s": self.cycle_s,
        }


def bus_load(architecture: str, axles: int, *, cycle_s: float = 0.004,
             bitrate_bit_s: int = BITRATE_BIT_S, corner_status_up: bool = True) -> BusLoad:
    """Frames per cycle and load of ``architecture`` (worst case and nominal bits)."""
    frames = schedule(architecture, axles, corner_status_up=corner_status_up)
    control = [f for f in frames if f.role == "control"]
    monitoring = [f for f in frames if f.role == "monitoring"]
    cycle_bits(cycle_s, bitrate_bit_s)  # validates
    return BusLoad(
        architecture=architecture, axles=axles, cycle_s=cycle_s, bitrate_bit_s=bitrate_bit_s,
        control_frames=len(control), monitoring_frames=len(monitoring),
        control_bits_nominal=sum(frame_bits_nominal(f.data_bytes) for f in control),
        control_bits_worst=sum(frame_bits_worst(f.data_bytes) for f in control),
        monitoring_bits_nominal=sum(frame_bits_nominal(f.data_bytes) for f in monitoring),
        monitoring_bits_worst=sum(frame_bits_worst(f.data_bytes) for f in monitoring),
    )


def max_axles_within(limit_pct: float = DEFAULT_LOAD_LIMIT_PCT, *, architecture: str = "centralized",
                     cycle_s: float = 0.004, bitrate_bit_s: int = BITRATE_BIT_S,
                     include_monitoring: bool = False, corner_status_up: bool = True,
                     search_up_to: int = 64) -> int:
    """Largest axle count whose worst-case load stays at or under ``limit_pct``; 0 if not even one axle.

    Load grows strictly with axles for the centralized scheme, so the first axle count over the
    limit ends the search. DCC control never loads the bus: without monitoring it fits any
    count, reported as ``search_up_to``.
    """
    if not (0.0 < limit_pct <= 100.0):
        raise ConfigError(f"CAN load limit = {limit_pct!r} %: must be in (0, 100]")
    best = 0
    for axles in range(1, search_up_to + 1):
        load = bus_load(architecture, axles, cycle_s=cycle_s, bitrate_bit_s=bitrate_bit_s,
                        corner_status_up=corner_status_up)
        pct = load.total_load_pct if include_monitoring else load.control_load_pct
        if pct > limit_pct + 1e-12:
            break
        best = axles
    return best


def main(argv: list[str] | None = None) -> int:
    """``python -m vehicle_dcc.bus.can [PATH]``: regenerate the committed DBC (6 axles)."""
    import sys

    args = sys.argv[1:] if argv is None else argv
    path = write_dbc(args[0] if args else default_dbc_path())
    print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
