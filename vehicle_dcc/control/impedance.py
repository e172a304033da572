"""Generalized impedance rule of one corner (paper eq. 4, experiment form eq. 20).

    B_d (x_d' - x_r') + K_d (x_d - x_r) = -K_f e_f - K_I * integral(e_f dt),
    e_f = P1 A1 - P2 A2 - m_s g                                             (eq. 20)

The minus signs before K_f and K_I are lost in the paper's flattened text; they must be minus so
that a rise of the corner's force retracts the actuator (with + the loop is positive feedback,
docs/interpretation.md "Controllers"). x_r = 0: the nominal stroke is the static equilibrium.

Units: the paper's gains are read with force in N and stroke in mm, i.e. K_d in N/mm and B_d in
N s/mm. The state x_d is kept in that "impedance stroke unit" and converted to metres once, with
``DccParams.impedance_stroke_unit_m`` (1e-3): the one place the unit reading lives.

Discretization: the first-order law is stepped exactly over Ts with this step's forcing held
(x_d[k] = E x_d[k-1] + (1 - E) F[k]/K_d, E = exp(-K_d Ts / B_d)); the force integral is a
rectangle sum. Anti-windup: the integral does not grow while x_d sits at a stroke limit and the
error pushes further into it, and K_I * integral is bounded to what the full stroke range can
balance (K_d times the range). x_d is clamped to the stroke limits minus a margin.
"""
from __future__ import annotations

import math

from ..params import ProjectConfig


class GeneralizedImpedanceRule:
    """Force error of one corner -> compliant stroke set-point x_d [m] and its rate (eq. 4/20).

    ``GeneralizedImpedanceRule(config)`` is the DCC's rule with the ``dcc`` gains;
    :meth:`from_gains` builds the same first-order law with other gains (the servo mode's base
    impedance: a plain spring-damper in SI, K_f = 1, K_I = 0).
    """

    __slots__ = ("_kd", "_bd", "_kf", "_ki", "_unit_m", "_period", "_decay", "_low", "_high",
                 "_integral_limit", "state", "rate", "integral")

    def __init__(self, config: ProjectConfig) -> None:
        dcc = config.dcc
        self._setup(dcc.stiffness, dcc.damping, dcc.force_gain, dcc.force_integral_gain,
                    dcc.impedance_stroke_unit_m, config.simulation.control_period_s, *stroke_limits_m(config))

    @classmethod
    def from_gains(cls, stiffness: float, damping: float, force_gain: float, integral_gain: float,
                   stroke_unit_m: float, period_s: float, low_m: float, high_m: float) -> "GeneralizedImpedanceRule":
        rule = cls.__new__(cls)
        rule._setup(stiffness, damping, force_gain, integral_gain, stroke_unit_m, period_s, low_m, high_m)
        return rule

    def _setup(self, stiffness, damping, force_gain, integral_gain, stroke_unit_m, period_s, low_m, high_m):
        self._kd = stiffness
        self._bd = damping
        self._kf = force_gain
        self._ki = integral_gain
        self._unit_m = stroke_unit_m
        self._period = period_s
        self._decay = math.exp(-self._kd * self._period / self._bd)
        self._low = low_m / self._unit_m
        self._high = high_m / self._unit_m
        # Largest |K_I * integral| the stroke range can balance in steady state (K_d * x_d = -K_I * I).
        span = max(abs(self._low), abs(self._high))
        self._integral_limit = (self._kd * span if self._kd > 0.0 else math.inf)
        self.state = 0.0      # x_d in the impedance stroke unit
        self.rate = 0.0       # x_d' [m/s] from the rule's own ODE at the new state
        self.integral = 0.0   # integral of e_f [N s]

    def set_gains(self, stiffness: float, damping: float, force_gain: float, integral_gain: float) -> None:
        """New K_d, B_d, K_f, K_I from the next update on, keeping the state (x_d, the force integral):
        a gain change at run time moves the set-point on from where it is instead of restarting it."""
        state, rate, integral = self.state, self.rate, self.integral
        self._setup(stiffness, damping, force_gain, integral_gain, self._unit_m, self._period,
                    self._low * self._unit_m, self._high * self._unit_m)
        self.state, self.rate, self.integral = state, rate, integral

    def update(self, force_error_n: float) -> float:
        """Advance by one control period with this step's force error; return x_d [m].

        ``self.rate`` is then x_d' = (forcing - K_d x_d) / B_d at the new state with this step's forcing
        (0 while x_d sits at a stroke limit): the rule's own rate, which the inner loop takes as its
        velocity feed-forward instead of a filtered derivative.
        """
        x = self.state
        ki = self._ki
        if ki > 0.0:
            candidate = self.integral + force_error_n * self._period
            # A positive error retracts (x_d falls): do not integrate deeper into a limit already reached.
            into_low = x <= self._low and force_error_n > 0.0
            into_high = x >= self._high and force_error_n < 0.0
            if not (into_low or into_high):
                limit = self._integral_limit / ki
                self.integral = -limit if candidate < -limit else (limit if candidate > limit else candidate)
        forcing = -self._kf * force_error_n - ki * self.integral
        if self._kd > 0.0:
            x = self._decay * x + (1.0 - self._decay) * forcing / self._kd
        else:
            x = x + self._period * forcing / self._bd
        if x <= self._low:
            x, rate = self._low, 0.0
        elif x >= self._high:
            x, rate = self._high, 0.0
        else:
            rate = (forcing - self._kd * x) / self._bd * self._unit_m
        self.state = x
        self.rate = rate
        return x * self._unit_m


def stroke_limits_m(config: ProjectConfig) -> tuple[float, float]:
    """Stroke set-points stay this far inside the actuator's end stops [m]."""
    margin = config.dcc.stroke_margin_m
    return config.actuator.stroke_min_m + margin, config.actuator.stroke_max_m - margin
