"""The recommended stroke servo of one corner: flow-linearised velocity loop with dynamic pressure feedback.

Why not the paper's NFITSMC as the default (docs/stroke-servo.md has the measurements): the valve-controlled
cylinder is a *velocity*-type plant (stroke rate ~ K_v u, K_v ~ 60-70 (m/s)/A, tau63 ~ 8 ms), and a lightly
damped 17-20 Hz wheel/oil mode sits on top (unsprung mass between tire and oil-column stiffness). A law
built for an acceleration-type model x2' = f + b0 u has no velocity feed-forward and can only use small
rate-feedback gains, so it tracks 10 mm at 1 Hz with 2.5 mm RMS error (1.2 Hz bandwidth). This loop is the
textbook structure for that plant (Merritt, *Hydraulic Control Systems*, ch. 7/8: velocity servo, flow
linearisation, dynamic pressure feedback):

    e   = x_d - x
    v   = x_d' + K_p e + K_r (x_d' - x')                        commanded stroke rate [m/s]
    K_v = k_q sqrt((P_s A1 - F) / (A1^3 + A2^3))    if v >= 0    extension: steady valve flow law
    K_v = k_q sqrt((F + P_s A2) / (A1^3 + A2^3))    if v <  0    retraction (P_r = 0 form)
    u   = v / K_v - K_dpf HPF(F)                                  valve current [A], saturated at rated

* ``v / K_v`` inverts the steady flow law of eq. (3) at the corner's own measured load F = P1 A1 - P2 A2:
  a rate command becomes the current that gives that rate under this load. The square-root argument is
  floored at ``servo.flow_linearization_floor`` x P_s A1 so the gain stays bounded near a stall load.
* ``K_p`` closes the position loop (type 1 through the plant's own integration); ``K_r`` adds a little rate
  feedback from the measured stroke rate.
* ``HPF(F)`` is the load force through a first-order high-pass at ``servo.pressure_feedback_corner_rad_s``:
  dynamic pressure feedback. At the wheel/oil frequency it acts like a leakage across the piston and damps
  the mode (and the 2.5 Hz heave-on-tire-and-oil mode), which lets ``K_p`` rise about fourfold; the
  high-pass keeps it out of the static stiffness.

Discretisation: evaluated once per control period on this sample's values (the plant holds u over the
period). The high-pass is F - LPF(F) with the low-pass stepped exactly for a held input and its state
taken *before* this sample's update, initialised to the first sample's F on (re)start, so a restart is
bumpless.
"""
from __future__ import annotations

import math

from ..params import ProjectConfig


class FlowLinearizedServo:
    """(x_d, x_d', x, x', F) of one corner -> valve current [A]."""

    __slots__ = ("_kp", "_kr", "_kdpf", "_lpf_decay", "_kq", "_supply_cap", "_supply_rod", "_inv_cubes",
                 "_floor", "_limit", "force_lowpass", "initialized", "saturated", "rate_command")

    def __init__(self, config: ProjectConfig) -> None:
        servo, actuator = config.servo, config.actuator
        self._kp = servo.position_gain_1_s
        self._kr = servo.rate_feedback_gain
        self._kdpf = servo.pressure_feedback_gain_a_n
        self._lpf_decay = math.exp(-servo.pressure_feedback_corner_rad_s * config.simulation.control_period_s)
        a1, a2 = actuator.cap_area_m2, actuator.rod_area_m2
        ps = actuator.supply_pressure_pa
        self._kq = actuator.flow_gain_m3_s_a_sqrt_pa
        self._supply_cap = ps * a1
        self._supply_rod = ps * a2
        self._inv_cubes = 1.0 / (a1 ** 3 + a2 ** 3)
        self._floor = servo.flow_linearization_floor * ps * a1
        self._limit = actuator.rated_current_a
        self.force_lowpass = 0.0
        self.initialized = False
        self.saturated = False
        self.rate_command = 0.0

    def rate_gain(self, force_n: float, extending: bool) -> float:
        """K_v [(m/s)/A]: the steady stroke rate per ampere at load ``force_n`` (eq. 3 at steady flow)."""
        load = self._supply_cap - force_n if extending else force_n + self._supply_rod
        return self._kq * math.sqrt((load if load > self._floor else self._floor) * self._inv_cubes)

    def reset(self, force_n: float) -> None:
        self.force_lowpass = force_n
        self.initialized = True

    def update(self, xd: float, xd_rate: float, stroke: float, stroke_rate: float, force_n: float) -> float:
        if not self.initialized:
            self.reset(force_n)
        v = xd_rate + self._kp * (xd - stroke) + self._kr * (xd_rate - stroke_rate)
        self.rate_command = v
        high_pass = force_n - self.force_lowpass
        self.force_lowpass = force_n + self._lpf_decay * (self.force_lowpass - force_n)
        u = v / self.rate_gain(force_n, v >= 0.0) - self._kdpf * high_pass
        limit = self._limit
        if u > limit:
            self.saturated = True
            return limit
        if u < -limit:
            self.saturated = True
            return -limit
        self.saturated = False
        return u
