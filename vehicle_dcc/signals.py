"""Plain data crossing the controller interface: what a corner measures, what the IMU measures,
what a central controller sends a corner, and what a corner controller answers.

These are the core's equivalents of the ROS messages in msg_defs/. Every field is a float64 or an
int, so a ROS message carries it without loss and the ROS graph reproduces in-process numbers bit
for bit. The nodes convert messages to these and back; nothing else does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class CornerMeasurement:
    """One corner's sensors at control step ``step`` (its pressure sensors and stroke sensor)."""

    step: int
    cap_pressure_pa: float
    rod_pressure_pa: float
    stroke_m: float
    stroke_rate_m_s: float


@dataclass(frozen=True)
class ImuSample:
    """What the body IMU at the centre of mass reports (REP 103 body frame, REP 145 style).

    ``orientation_xyzw`` is the unit quaternion of the body in the road-aligned frame; the
    centralized controller reads pitch and roll from it exactly as it would from sensor_msgs/Imu.
    ``linear_acceleration`` excludes gravity (body acceleration, the paper's metric).
    """

    step: int
    orientation_xyzw: tuple[float, float, float, float]
    angular_velocity_rad_s: tuple[float, float, float]
    linear_acceleration_m_s2: tuple[float, float, float]


@dataclass(frozen=True)
class StrokeReferenceSample:
    """A stroke set-point for one corner from the centralized controller."""

    step: int
    stroke_m: float
    stroke_rate_m_s: float
    stroke_acceleration_m_s2: float


@dataclass(frozen=True)
class CornerCommand:
    """A corner controller's answer to one measurement: the valve current plus telemetry."""

    step: int
    current_a: float
    saturated: bool
    fallback: bool
    mode: int
    actuator_force_n: float
    force_error_n: float
    stroke_reference_m: float
    stroke_reference_rate_m_s: float
    sliding_variable: float
    disturbance_estimate: float
    faults: int


# Mirrors of the constants in msg_defs/msg/CornerTelemetry.msg (checked by a test).
MODE_DCC = 0
MODE_SERVO = 1
MODE_PASSIVE = 2
FAULT_NONE = 0
FAULT_NONFINITE_INPUT = 1
FAULT_STALE_INPUT = 2
FAULT_REFERENCE_LOST = 4
FAULT_REFERENCE_REJECTED = 8
FAULT_FOREIGN_PUBLISHER = 16


def quaternion_from_pitch_roll(pitch_rad: float, roll_rad: float) -> tuple[float, float, float, float]:
    """Body orientation (x, y, z, w) for yaw 0, pitch ``pitch_rad`` and roll ``roll_rad``.

    The vehicle model's pitch is positive nose-up, which is a negative rotation about REP 103's
    y axis (y points left); its roll is positive left side up, a positive rotation about x.
    """
    ry = -pitch_rad  # REP 103 pitch angle about +y (nose down positive)
    cr, sr = math.cos(roll_rad / 2.0), math.sin(roll_rad / 2.0)
    cp, sp = math.cos(ry / 2.0), math.sin(ry / 2.0)
    # q = q_y(ry) * q_x(roll): intrinsic y then x (zero yaw).
    return (cp * sr, sp * cr, -sp * sr, cp * cr)


def pitch_roll_from_quaternion(q_xyzw: tuple[float, float, float, float]) -> tuple[float, float]:
    """Inverse of :func:`quaternion_from_pitch_roll`: (pitch nose-up, roll left-up) in rad."""
    x, y, z, w = q_xyzw
    largest = max(abs(x), abs(y), abs(z), abs(w))
    if largest > 1e150:  # an absurd (far from unit) quaternion: scale it so the products below cannot overflow
        x, y, z, w = x / largest, y / largest, z / largest, w / largest
    ry = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    return -ry, roll

