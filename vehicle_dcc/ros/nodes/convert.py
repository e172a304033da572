"""Messages to core signals and back: the only place that knows both.

Every number crosses as float64 and every step as an integer, so a message carries a core value
without loss and the graph computes exactly what the in-process engine computes.
"""
from __future__ import annotations

from builtin_interfaces.msg import Time
from sensor_msgs.msg import Imu
from vehicle_dcc_msgs.msg import ChamberPressures, CornerTelemetry, StrokeReference, StrokeState, ValveCommand

from ...signals import CornerCommand, CornerMeasurement, ImuSample, StrokeReferenceSample

# sensor_msgs/Imu: the body IMU reports like a real accelerometer (REP 145), gravity included on +z.
IMU_FRAME = "imu_link"
UNKNOWN_COVARIANCE = [-1.0] + [0.0] * 8  # REP 145 / sensor_msgs: first element -1 = "not provided"
ZERO_COVARIANCE = [0.0] * 9


def stamp(sec_nsec: tuple[int, int]) -> Time:
    return Time(sec=int(sec_nsec[0]), nanosec=int(sec_nsec[1]))


def measurement_messages(m: CornerMeasurement, corner: str, t: Time) -> tuple[ChamberPressures, StrokeState]:
    pressures = ChamberPressures(step=m.step, cap_pressure=m.cap_pressure_pa, rod_pressure=m.rod_pressure_pa)
    pressures.header.stamp = t
    pressures.header.frame_id = corner
    stroke = StrokeState(step=m.step, stroke=m.stroke_m, stroke_rate=m.stroke_rate_m_s)
    stroke.header.stamp = t
    stroke.header.frame_id = corner
    return pressures, stroke


def measurement_from_messages(pressures: ChamberPressures, stroke: StrokeState) -> CornerMeasurement:
    return CornerMeasurement(step=int(pressures.step), cap_pressure_pa=pressures.cap_pressure,
                             rod_pressure_pa=pressures.rod_pressure, stroke_m=stroke.stroke,
                             stroke_rate_m_s=stroke.stroke_rate)


def imu_message(sample: ImuSample, gravity_m_s2: float, t: Time) -> Imu:
    msg = Imu()
    msg.header.stamp = t
    msg.header.frame_id = IMU_FRAME
    qx, qy, qz, qw = sample.orientation_xyzw
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = qx, qy, qz, qw
    wx, wy, wz = sample.angular_velocity_rad_s
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = wx, wy, wz
    ax, ay, az = sample.linear_acceleration_m_s2
    msg.linear_acceleration.x, msg.linear_acceleration.y = ax, ay
    msg.linear_acceleration.z = az + gravity_m_s2
    msg.orientation_covariance = ZERO_COVARIANCE
    msg.angular_velocity_covariance = ZERO_COVARIANCE
    msg.linear_acceleration_covariance = ZERO_COVARIANCE
    return msg


def imu_bytes(sample: ImuSample, gravity_m_s2: float, stamp_: tuple[int, int]) -> bytes:
    """What :func:`imu_message` builds, pre-serialized (nodes.wire): the same CDR, without the message object."""
    from .wire import pack_imu  # noqa: PLC0415

    ax, ay, az = sample.linear_acceleration_m_s2
    return pack_imu(stamp_, IMU_FRAME, sample.orientation_xyzw, sample.angular_velocity_rad_s,
                    (ax, ay, az + gravity_m_s2))


def imu_from_message(msg: Imu, step: int, gravity_m_s2: float) -> ImuSample:
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    return ImuSample(step=step, orientation_xyzw=(o.x, o.y, o.z, o.w), angular_velocity_rad_s=(w.x, w.y, w.z),
                     linear_acceleration_m_s2=(a.x, a.y, a.z - gravity_m_s2))


def reference_message(r: StrokeReferenceSample, corner: str, t: Time, freshness: int) -> StrokeReference:
    msg = StrokeReference(step=r.step, stroke=r.stroke_m, stroke_rate=r.stroke_rate_m_s,
                          stroke_acceleration=r.stroke_acceleration_m_s2, freshness=freshness)
    msg.header.stamp = t
    msg.header.frame_id = corner
    return msg


def reference_from_message(msg: StrokeReference) -> StrokeReferenceSample:
    return StrokeReferenceSample(step=int(msg.step), stroke_m=msg.stroke, stroke_rate_m_s=msg.stroke_rate,
                                 stroke_acceleration_m_s2=msg.stroke_acceleration)


def valve_message(c: CornerCommand, corner: str, t: Time) -> ValveCommand:
    msg = ValveCommand(step=c.step, current=c.current_a, saturated=bool(c.saturated), fallback=bool(c.fallback),
                       faults=int(c.faults))
    msg.header.stamp = t
    msg.header.frame_id = corner
    return msg


def telemetry_message(c: CornerCommand, corner: str, t: Time) -> CornerTelemetry:
    msg = CornerTelemetry(step=c.step, mode=int(c.mode), actuator_force=c.actuator_force_n,
                          force_error=c.force_error_n, stroke_reference=c.stroke_reference_m,
                          stroke_reference_rate=c.stroke_reference_rate_m_s, sliding_variable=c.sliding_variable,
                          disturbance_estimate=c.disturbance_estimate, current=c.current_a,
                          saturated=bool(c.saturated), faults=int(c.faults))
    msg.header.stamp = t
    msg.header.frame_id = corner
    return msg
