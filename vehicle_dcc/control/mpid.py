"""Centralized M-PID attitude baseline (paper §5.2, after the group's ref. [35]).

PI on the IMU's pitch and roll, read from its orientation quaternion exactly as from
sensor_msgs/Imu, with the integral gains per control sample (docs/paper.md §5: a per-second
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

import numpy as np
from numba import njit

from ..params import ProjectConfig
from ..signals import FAULT_NONFINITE_INPUT, ImuSample, StrokeReferenceSample
from ._math import take_step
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


# --- The compiled law's packed layouts (MpidController.params / .state) for n corners --------------
MPP_KP_PITCH = 0
MPP_KI_PITCH = 1
MPP_KP_ROLL = 2
MPP_KI_ROLL = 3
MPP_LOW = 4
MPP_HIGH = 5
MPP_OMEGA = 6      # the prefilters' w [rad/s]
MPP_PERIOD = 7
MPP_DECAY = 8      # exp(-w T)
MPP_X0 = 9         # x_i of the n corners, then their y_i
MPP_FIXED = 9
MPS_PITCH_SUM = 0
MPS_ROLL_SUM = 1
MPS_HAS_LAST = 2
MPS_LAST_STEP = 3
MPS_FAULTS = 4
MPS_TARGET0 = 5    # n set-points, then n prefilter positions, then n prefilter rates
MPS_FIXED = 5


@njit(cache=True, error_model="numpy")
def pitch_roll_from_quaternion(x, y, z, w):
    """vehicle_dcc.signals.pitch_roll_from_quaternion, compiled (the same operations)."""
    largest = max(abs(x), abs(y), abs(z), abs(w))
    if largest > 1e150:
        x, y, z, w = x / largest, y / largest, z / largest, w / largest
    ry = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    return -ry, roll


@njit(cache=True, error_model="numpy")
def mpid_update(p, s, step, qx, qy, qz, qw, out):
    """One step of the central law (module docstring) on the packed ``p`` / ``s``: the IMU's orientation
    -> every corner's (x, x', x'') into ``out`` (n, 3). Both engines call this kernel."""
    n = out.shape[0]
    faults = take_step(s, MPS_HAS_LAST, MPS_LAST_STEP, step)
    if not (math.isfinite(qx) and math.isfinite(qy) and math.isfinite(qz) and math.isfinite(qw)):
        faults |= FAULT_NONFINITE_INPUT
    s[MPS_FAULTS] = faults
    targets = MPS_TARGET0
    if not faults:
        pitch, roll = pitch_roll_from_quaternion(qx, qy, qz, qw)
        e_pitch, e_roll = -pitch, -roll
        pitch_sum = s[MPS_PITCH_SUM] + e_pitch
        roll_sum = s[MPS_ROLL_SUM] + e_roll
        u_pitch = p[MPP_KP_PITCH] * e_pitch + p[MPP_KI_PITCH] * pitch_sum
        u_roll = p[MPP_KP_ROLL] * e_roll + p[MPP_KI_ROLL] * roll_sum
        clamped = False
        low, high = p[MPP_LOW], p[MPP_HIGH]
        for i in range(n):
            target = p[MPP_X0 + i] * u_pitch + p[MPP_X0 + n + i] * u_roll
            if target < low:
                target, clamped = low, True
            elif target > high:
                target, clamped = high, True
            s[targets + i] = target
        if not clamped:
            s[MPS_PITCH_SUM] = pitch_sum
            s[MPS_ROLL_SUM] = roll_sum
    w = p[MPP_OMEGA]
    t = p[MPP_PERIOD]
    e = p[MPP_DECAY]
    for i in range(n):
        # CriticallyDampedPrefilter.update, corner i
        target = s[targets + i]
        x = s[targets + n + i]
        v = s[targets + 2 * n + i]
        delta = x - target
        acceleration = -w * w * delta - 2.0 * w * v
        b = v + w * delta
        s[targets + n + i] = target + (delta + b * t) * e
        s[targets + 2 * n + i] = (v - w * b * t) * e
        out[i, 0] = x
        out[i, 1] = v
        out[i, 2] = acceleration


class MpidController:
    """IMU sample -> per-corner stroke references, canonical corner order.

    The law runs compiled (:func:`mpid_update`) on ``params`` / ``state`` (MPP_* / MPS_*), the kernel the
    ROS node and the in-process engine share.
    """

    def __init__(self, config: ProjectConfig) -> None:
        mpid = config.mpid
        geometry = config.vehicle.geometry
        self.corners = geometry.ids
        n = len(self.corners)
        low, high = stroke_limits_m(config)
        period = config.simulation.control_period_s
        prefilter = CriticallyDampedPrefilter(config.dcc.reference_filter_rad_s, period)   # its w, T, exp(-w T)
        p = np.zeros(MPP_FIXED + 2 * n)
        p[MPP_KP_PITCH], p[MPP_KI_PITCH] = mpid.kp_pitch, mpid.ki_pitch
        p[MPP_KP_ROLL], p[MPP_KI_ROLL] = mpid.kp_roll, mpid.ki_roll
        p[MPP_LOW], p[MPP_HIGH] = low, high
        p[MPP_OMEGA], p[MPP_PERIOD], p[MPP_DECAY] = prefilter._omega, prefilter._period, prefilter._decay
        p[MPP_X0:MPP_X0 + n] = [float(v) for v in geometry.x_m]
        p[MPP_X0 + n:MPP_X0 + 2 * n] = [float(v) for v in geometry.y_m]
        self.params = p
        self.state = np.zeros(MPS_FIXED + 3 * n)
        self._out = np.zeros((n, 3))

    @property
    def pitch_sum(self) -> float:
        return float(self.state[MPS_PITCH_SUM])

    @property
    def roll_sum(self) -> float:
        return float(self.state[MPS_ROLL_SUM])

    @property
    def _targets(self) -> list[float]:
        """The corners' set-points before their prefilters (x_d,i, canonical order)."""
        n = len(self.corners)
        return self.state[MPS_TARGET0:MPS_TARGET0 + n].tolist()

    @property
    def faults(self) -> int:
        """FAULT_* bits of the last update (signals.FAULT_NONFINITE_INPUT / FAULT_STALE_INPUT)."""
        return int(self.state[MPS_FAULTS])

    def warm_up(self) -> None:
        """Load (or compile) the compiled law now, on a scratch copy of its state (CornerController.warm_up)."""
        mpid_update(self.params, self.state.copy(), 0, 0.0, 0.0, 0.0, 1.0, np.zeros_like(self._out))

    def update(self, imu: ImuSample) -> list[StrokeReferenceSample]:
        qx, qy, qz, qw = imu.orientation_xyzw
        step = imu.step
        mpid_update(self.params, self.state, step, qx, qy, qz, qw, self._out)
        return [StrokeReferenceSample(step, x, v, a) for x, v, a in self._out.tolist()]
