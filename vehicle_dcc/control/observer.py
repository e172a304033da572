"""Finite-time disturbance observer of one corner's position model (paper eq. 10).

Position model (eqs. 5-6): x1' = x2, x2' = f + b0 u with x1 the stroke and x2 its rate. The FDO
is Levant's second-order differentiator in recursive form applied to x2 with the known input b0 u:

    v0 = -l0 L^(1/3) |z0 - x2|^(2/3) sign(z0 - x2) + z1,    z0' = b0 u + v0   (z0 -> x2)
    v1 = -l1 L^(1/2) |z1 - v0|^(1/2) sign(z1 - v0) + z2,    z1' = v1          (z1 -> f)
    v2 = -l2 L sign(z2 - v1),                               z2' = v2          (z2 -> f')

x2 is the measured stroke rate (the stroke sensor's rate output, as the plant publishes it).
Explicit Euler at the control period: z[k+1] = z[k] + Ts * rhs(z[k], x2[k], u[k]), so the
estimate used at step k depends only on data up to k-1 (the control law uses it before this
step's update). |x|^a sign(x) is evaluated as copysign(|x|^a, x), which is NaN-free.
"""
from __future__ import annotations

import math


class FiniteTimeDisturbanceObserver:
    """Estimates f (the lumped disturbance of eq. 6) and its rate from the stroke rate and u."""

    __slots__ = ("_g0", "_g1", "_g2", "_b0", "_period", "z0", "z1", "z2", "initialized")

    def __init__(self, gains: tuple[float, float, float], lipschitz: float, b0: float, period_s: float) -> None:
        l0, l1, l2 = gains
        self._g0 = l0 * lipschitz ** (1.0 / 3.0)
        self._g1 = l1 * math.sqrt(lipschitz)
        self._g2 = l2 * lipschitz
        self._b0 = b0
        self._period = period_s
        self.z0 = 0.0
        self.z1 = 0.0
        self.z2 = 0.0
        self.initialized = False

    def reset(self, stroke_rate_m_s: float) -> None:
        """Start from the measured rate with no disturbance estimate (f = 0 at static equilibrium)."""
        self.z0 = stroke_rate_m_s
        self.z1 = 0.0
        self.z2 = 0.0
        self.initialized = True

    def update(self, stroke_rate_m_s: float, current_a: float) -> None:
        """Advance one period with the measured x2[k] and the current u[k] actually applied."""
        z0, z1, z2 = self.z0, self.z1, self.z2
        d0 = z0 - stroke_rate_m_s
        v0 = (-self._g0 * math.copysign(abs(d0) ** (2.0 / 3.0), d0) if d0 != 0.0 else 0.0) + z1
        d1 = z1 - v0
        v1 = (-self._g1 * math.copysign(math.sqrt(abs(d1)), d1) if d1 != 0.0 else 0.0) + z2
        d2 = z2 - v1
        v2 = -self._g2 if d2 > 0.0 else (self._g2 if d2 < 0.0 else 0.0)
        t = self._period
        self.z0 = z0 + t * (self._b0 * current_a + v0)
        self.z1 = z1 + t * v1
        self.z2 = z2 + t * v2
