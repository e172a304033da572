"""The ideal impedance: what the DCC's generalized impedance rule emulates when x_d is tracked perfectly.

The rule (paper eq. 4, experiment form eq. 20; vehicle_dcc.control.impedance), with x_r = 0 and the
gains written in N and the impedance stroke unit u (``dcc.impedance_stroke_unit_m``, 1e-3 m: N/mm)::

    B_d x_d' + K_d x_d = -K_f e_f - K_I * integral(e_f dt),     e_f = F - m_s g,  x_d in units of u

Write x = u x_d [m] (the stroke, when the servo tracks perfectly) and divide by K_f::

    e_f = -k_eff x - b_eff x' - (K_I/K_f) * integral(e_f dt)
    k_eff = K_d / (K_f u)   [N/m]      b_eff = B_d / (K_f u)   [N s/m]

so each corner is a passive spring k_eff and damper b_eff in parallel, plus a force offset
-(K_I/K_f) * integral(e_f dt) that slowly (corner frequency K_I/K_f, 0.2 rad/s with the paper's
K_f = 5, K_I = 1) drives the corner's force back to its static load m_s g. With the paper's
simulation set (K_d 3000, B_d 80, K_f 5) that is k_eff = 6e5 N/m and b_eff = 1.6e4 N s/m.

The "ideal" run (vehicle_dcc.sim.engine.run_ideal) is that law built into the plant, with no servo,
valve or hydraulics in between: the plant's passive corner with k_eff, b_eff in place of the HPS's,
and the integral as a per-corner force offset. The integral is sampled like the DCC's: at control
step k the corner's force deviation e_f[k] = F[k] - m_s g is read (F[k] includes the offset held
over the last period), then::

    I[k]      = I[k-1] + e_f[k] * Ts           (rectangle sum, as in the impedance rule)
    offset[k] = -(K_I/K_f) * I[k]              held over [t_k, t_k+1] (zero-order hold)

The reason for the ideal: it is the target the DCC is designed to reach, so it separates the two
questions "is this impedance a good suspension?" (ideal vs HPS) and "does the DCC realise it?"
(DCC vs ideal). It has no anti-windup and no stroke clamp (the DCC's rule has both): the ideal is
unsaturated by design, and the plant's end stops still act on the stroke.
"""
from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from ..params import ProjectConfig


def emulated_impedance(config: ProjectConfig) -> tuple[float, float, float]:
    """(k_eff [N/m], b_eff [N s/m], integral rate [1/s]) the DCC corner of ``config`` emulates.

    The stroke-servo cascade: the impedance rule of ``config.dcc`` (K_d / (K_f unit), B_d / (K_f unit),
    K_I / K_f). The velocity-compensated corner (``force_loop.dcc_corner_loop``): its spring k and force
    integral rate r_I, and its damper b plus what the loop itself adds below its crossover,
    K_h (1 - alpha) / w_f (from F' = K_h (alpha - 1) x' + w_f (F_d - F): control/force_loop.py).
    """
    fl = config.force_loop
    if fl.dcc_corner_loop == "velocity_compensated":
        from .force_loop import oil_column_stiffness_n_m  # noqa: PLC0415

        residual = oil_column_stiffness_n_m(config) * (1.0 - fl.rate_feedforward) / fl.crossover_rad_s
        return fl.stiffness_n_m, fl.damping_n_s_m + residual, fl.integral_rate_1_s
    dcc = config.dcc
    if not dcc.force_gain > 0.0:
        raise ConfigError(f"dcc.force_gain = {dcc.force_gain!r}: the ideal impedance needs K_f > 0 "
                          "(k_eff = K_d/(K_f unit))")
    scale = dcc.force_gain * dcc.impedance_stroke_unit_m
    return dcc.stiffness / scale, dcc.damping / scale, dcc.force_integral_gain / dcc.force_gain


def impedance_gains(config: ProjectConfig, stiffness_n_m: float, damping_n_s_m: float) -> tuple[float, float]:
    """(K_d, B_d) in the impedance stroke unit that emulate ``stiffness_n_m``, ``damping_n_s_m`` with the
    configured K_f: K_d = k_eff K_f u, B_d = b_eff K_f u (the inverse of :func:`emulated_impedance`)."""
    scale = config.dcc.force_gain * config.dcc.impedance_stroke_unit_m
    return stiffness_n_m * scale, damping_n_s_m * scale


class IdealImpedance:
    """The force integral of the ideal impedance for every corner: force deviations in, offsets out.

    ``ratio`` is K_I/K_f [1/s], ``period_s`` the control period Ts. Pure: no plant, no clock.
    """

    __slots__ = ("ratio", "period_s", "integral", "offsets")

    def __init__(self, corners: int, ratio: float, period_s: float) -> None:
        if not (ratio >= 0.0 and np.isfinite(ratio)):
            raise ConfigError(f"K_I/K_f = {ratio!r}: must be finite and >= 0")
        if not period_s > 0.0:
            raise ConfigError(f"control period = {period_s!r} s: must be > 0")
        self.ratio = float(ratio)
        self.period_s = float(period_s)
        self.integral = np.zeros(corners)   # integral of e_f [N s], per corner
        self.offsets = np.zeros(corners)    # -(K_I/K_f) * integral [N], per corner

    @classmethod
    def from_config(cls, config: ProjectConfig) -> "IdealImpedance":
        _, _, ratio = emulated_impedance(config)
        return cls(config.vehicle.geometry.count, ratio, config.simulation.control_period_s)

    def update(self, force_deviation_n: np.ndarray) -> np.ndarray:
        """One control step: e_f[k] (with the offset held so far) -> offset[k] to hold next [N] (a view)."""
        self.integral += force_deviation_n * self.period_s
        np.multiply(self.integral, -self.ratio, out=self.offsets)
        return self.offsets


__all__ = ["IdealImpedance", "emulated_impedance", "impedance_gains"]
