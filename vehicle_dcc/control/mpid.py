"""Centralized M-PID attitude baseline (paper §5.2, after the group's ref. [35]).

PI on the IMU's pitch and roll, read from its orientation quaternion exactly as from
sensor_msgs/Imu, with the integral gains per control sample (reading.md §6: a per-second
K_I = 0.01 would need 100 s to act):

    e_theta = -theta,  u_theta[k] = Kp_theta e_theta[k] + KI_theta sum_{j<=k} e_theta[j]
    e_phi   = -phi,    u_phi[k]   = Kp_phi   e_phi[k]   + KI_phi   sum_{j<=k} e_phi[j]
    x_d,i = x_r + x_i u_theta + y_i u_phi        (inverse kinematics z_si = Z + x_i theta + y_i phi)

u_theta and u_phi are body-angle corrections in rad, so the gains are dimensionless. Heave is held
at x_r = 0. Each corner's set-point is clamped to the stroke limits, then passed through the same
critically damped prefilter as the DCC's so the servo loops get its rate and acceleration.
Anti-windup: the sums stop growing while any corner's set-point is clamped. A non-finite or
stale IMU sample holds the sums and the last set-points (the references carry the new step).

Timing (the prototype's CAN bus, docs/controllers.md "Timing of the centralized path"): the
references computed from step k's IMU carry step k and are applied by the corners at step
k + L, L = ``mpid.reference_latency_steps`` (1 by default: one 4 ms cycle on the bus). Before any
reference can have arrived (steps k < L) a corner applies :func:`initial_reference`, the nominal
stroke at rest, which is exactly the state this controller starts from (zero set-points, prefilters
at rest). :class:`ReferenceLatency` is that delay line, used by the in-process engine; the ROS
graph gets the same timing from the servo corners, which answer step k with the reference tagged
k - L (ros/nodes/corner_controller.py).
"""
from __future__ import annotations

import math
from collections import deque

from ..params import ProjectConfig
from ..signals import (FAULT_NONFINITE_INPUT, FAULT_STALE_INPUT, ImuSample, StrokeReferenceSample,
                       pitch_roll_from_quaternion)
from .impedance import stroke_limits_m
from .prefilter import CriticallyDampedPrefilter


def initial_reference(step: int) -> StrokeReferenceSample:
    """What a servo corner applies at a step k < L, before the first reference reaches it.

    The nominal stroke x_r = 0 with zero rate and acceleration: the truck starts at rest on its
    static stroke, and it is what :class:`MpidController` itself starts from (its set-points are 0
    and its prefilters rest at 0), so a corner that starts with it sees no step when the first real
    reference arrives. (The prototype's corner boards likewise power up on the nominal stroke
    before the first CAN frame.)
    """
    return StrokeReferenceSample(step, 0.0, 0.0, 0.0)


class ReferenceLatency:
    """The bus between the central node and the corners, as a delay line of ``latency_steps`` cycles.

    ``push(step, references)`` takes the references computed from step ``step``'s IMU and returns the
    ones the corners apply at that same step: those of step ``step - L``, or the initial references
    while ``step < L``. L = 0 applies them in the step they were computed (no bus).
    """

    def __init__(self, latency_steps: int, corners: int) -> None:
        self.latency_steps = int(latency_steps)
        self._corners = int(corners)
        self._queue: deque[list[StrokeReferenceSample]] = deque()

    def push(self, step: int, references: list[StrokeReferenceSample]) -> list[StrokeReferenceSample]:
        self._queue.append(references)
        if len(self._queue) > self.latency_steps:
            return self._queue.popleft()
        return [initial_reference(step)] * self._corners


class MpidController:
    """IMU sample -> per-corner stroke references, canonical corner order."""

    def __init__(self, config: ProjectConfig) -> None:
        mpid = config.mpid
        self._kp_pitch, self._ki_pitch = mpid.kp_pitch, mpid.ki_pitch
        self._kp_roll, self._ki_roll = mpid.kp_roll, mpid.ki_roll
        geometry = config.vehicle.geometry
        self.corners = geometry.ids
        self._x = [float(v) for v in geometry.x_m]
        self._y = [float(v) for v in geometry.y_m]
        self._low, self._high = stroke_limits_m(config)
        period = config.simulation.control_period_s
        self._filters = [CriticallyDampedPrefilter(config.dcc.reference_filter_rad_s, period) for _ in self.corners]
        self.pitch_sum = 0.0
        self.roll_sum = 0.0
        self._last_step: int | None = None
        self._targets = [0.0] * len(self.corners)
        self.faults = 0  # FAULT_* bits of the last update (signals.FAULT_NONFINITE_INPUT / FAULT_STALE_INPUT)

    def update(self, imu: ImuSample) -> list[StrokeReferenceSample]:
        faults = 0
        if self._last_step is not None and imu.step <= self._last_step:
            faults |= FAULT_STALE_INPUT
        else:
            self._last_step = imu.step
        if not all(math.isfinite(c) for c in imu.orientation_xyzw):
            faults |= FAULT_NONFINITE_INPUT
        self.faults = faults
        targets = self._targets
        if not faults:
            pitch, roll = pitch_roll_from_quaternion(imu.orientation_xyzw)
            e_pitch, e_roll = -pitch, -roll
            pitch_sum = self.pitch_sum + e_pitch
            roll_sum = self.roll_sum + e_roll
            u_pitch = self._kp_pitch * e_pitch + self._ki_pitch * pitch_sum
            u_roll = self._kp_roll * e_roll + self._ki_roll * roll_sum
            clamped = False
            low, high = self._low, self._high
            for i, (x, y) in enumerate(zip(self._x, self._y)):
                target = x * u_pitch + y * u_roll
                if target < low:
                    target, clamped = low, True
                elif target > high:
                    target, clamped = high, True
                targets[i] = target
            if not clamped:
                self.pitch_sum, self.roll_sum = pitch_sum, roll_sum
        step = imu.step
        out = []
        for target, prefilter in zip(targets, self._filters):
            x, v, a = prefilter.update(target)
            out.append(StrokeReferenceSample(step, x, v, a))
        return out
