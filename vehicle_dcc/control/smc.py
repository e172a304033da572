"""Nonsingular fast integral terminal sliding-mode position law of one corner (paper eqs. 15-17).

    e = x1 - x_d,   e' = x2 - x_d'
    s = e' + integral( s2 |e'|^a2 sign(e') + s1 |e|^a1 sign(e) ) dt,   a2 = 2 a1 / (1 + a1)   (15)
    u = ( -k1 s - k2 sat(s/phi) + x_d'' - z1 - s2 |e'|^a2 sign(e') - s1 |e|^a1 sign(e) ) / b0  (17)

Discretization choices (docs/interpretation.md "Controllers"):
- the integral starts at -e'(0) so that s(0) = 0: no reaching phase at start or after a fallback;
- sign(s) of the reaching law is replaced by sat(s/phi) (boundary layer phi in m/s), because an
  explicit sign chatters u by +-k2/b0 every 4 ms step;
- u saturates at the valve's rated current [A]; while it is saturated the integral is frozen
  (anti-windup), otherwise it is advanced by explicit Euler after u is computed;
- |x|^a sign(x) is copysign(|x|^a, x): NaN-free and 0 at 0. Optionally (``smc_linear_zone_m`` and
  ``smc_linear_zone_m_s`` > 0) it is replaced by its secant x * eps^(a-1) inside |x| < eps, which bounds
  the otherwise infinite gain at 0 that makes a 4 ms loop limit-cycle; 0 keeps the paper's law.
b0 is the nominal current-to-acceleration gain [(m/s^2)/A], not given by the paper.
"""
from __future__ import annotations

import math

from ..params import ProjectConfig


def _saturate_and_integrate(law, u: float, s: float, shaping: float) -> float:
    """Both sliding laws: u clipped at the rated current; the surface integral advances by explicit
    Euler only while u is not saturated (anti-windup)."""
    limit = law._limit
    if u > limit:
        u = limit
        law.saturated = True
    elif u < -limit:
        u = -limit
        law.saturated = True
    else:
        law.saturated = False
        law.integral += law._period * shaping
    law.sliding_variable = s
    return u


def _setup_common(law, config: ProjectConfig) -> None:
    """What both sliding laws read from the config and start from: the error exponent and gain, the
    reaching law, b0, the current limit, the step, the linear zone on |e|^a1, and a state not yet
    put on the surface."""
    dcc = config.dcc
    law._a1 = dcc.smc_alpha1
    law._s1 = dcc.smc_sigma1
    law._k1 = dcc.smc_k1
    law._k2 = dcc.smc_k2
    law._inv_phi = 1.0 / dcc.smc_boundary_layer
    law._b0 = dcc.smc_b0
    law._limit = config.actuator.rated_current_a
    law._period = config.simulation.control_period_s
    law._zone_e = dcc.smc_linear_zone_m
    law._lin_e = law._zone_e ** (law._a1 - 1.0) if law._zone_e > 0.0 else 0.0
    law.integral = 0.0
    law.initialized = False
    law.sliding_variable = 0.0
    law.saturated = False


class TerminalSlidingModeLaw:
    """Stroke tracking error + disturbance estimate -> valve current [A] (eq. 17)."""

    __slots__ = ("_a1", "_a2", "_s1", "_s2", "_k1", "_k2", "_inv_phi", "_b0", "_limit", "_period",
                 "_zone_e", "_zone_de", "_lin_e", "_lin_de", "integral", "initialized", "sliding_variable",
                 "saturated")

    def __init__(self, config: ProjectConfig) -> None:
        _setup_common(self, config)
        dcc = config.dcc
        self._a2 = dcc.smc_alpha2
        self._s2 = dcc.smc_sigma2
        self._zone_de = dcc.smc_linear_zone_m_s
        self._lin_de = self._zone_de ** (self._a2 - 1.0) if self._zone_de > 0.0 else 0.0

    def reset(self, error_rate: float) -> None:
        """Put the state on the surface: s = e' + integral = 0."""
        self.integral = -error_rate
        self.initialized = True

    def update(self, error: float, error_rate: float, reference_acceleration: float,
               disturbance_estimate: float) -> float:
        if not self.initialized:
            self.reset(error_rate)
        if abs(error_rate) < self._zone_de:
            rate_term = error_rate * self._lin_de
        else:
            rate_term = math.copysign(abs(error_rate) ** self._a2, error_rate)
        if abs(error) < self._zone_e:
            error_term = error * self._lin_e
        else:
            error_term = math.copysign(abs(error) ** self._a1, error)
        shaping = self._s2 * rate_term + self._s1 * error_term
        s = error_rate + self.integral
        reach = s * self._inv_phi
        reach = 1.0 if reach > 1.0 else (-1.0 if reach < -1.0 else reach)
        u = (-self._k1 * s - self._k2 * reach + reference_acceleration - disturbance_estimate - shaping) / self._b0
        return _saturate_and_integrate(self, u, s, shaping)


class VelocityTerminalSlidingModeLaw:
    """The NFITSMC reduced to the velocity-type stroke model x1' = f + b0 u (``nfitsmc_velocity``).

    On this plant the valve sets the stroke *rate* (u -> x1' through K_v ~ 60-70 (m/s)/A), so the
    relative degree from current to stroke is one, not two. Keeping the paper's ingredients (a
    nonsingular terminal integral surface, the FDO estimate of f cancelled, a reaching law with a
    boundary layer) one order lower:

        e = x1 - x_d,   s = e + integral( sigma1 |e|^a1 sign(e) ) dt
        u = ( x_d' - z1 - sigma1 |e|^a1 sign(e) - k1 s - k2 sat(s/phi) ) / b0

    with z1 the FDO's estimate of f from the stroke alone (control/observer.py run on x1 with input
    b0 u). Here b0 is in (m/s)/A, k1 in 1/s and k2 in m/s. The integral starts at -e(0) (s = 0), is
    frozen while u saturates, and the linear zone ``smc_linear_zone_m`` bounds |e|^a1's gain at 0 as in
    :class:`TerminalSlidingModeLaw`.
    """

    __slots__ = ("_a1", "_s1", "_k1", "_k2", "_inv_phi", "_b0", "_limit", "_period", "_zone_e", "_lin_e",
                 "integral", "initialized", "sliding_variable", "saturated")

    def __init__(self, config: ProjectConfig) -> None:
        _setup_common(self, config)

    def reset(self, error: float) -> None:
        self.integral = -error
        self.initialized = True

    def update(self, error: float, reference_rate: float, disturbance_estimate: float) -> float:
        if not self.initialized:
            self.reset(error)
        if abs(error) < self._zone_e:
            shaping = self._s1 * error * self._lin_e
        else:
            shaping = self._s1 * math.copysign(abs(error) ** self._a1, error)
        s = error + self.integral
        reach = s * self._inv_phi
        reach = 1.0 if reach > 1.0 else (-1.0 if reach < -1.0 else reach)
        u = (reference_rate - disturbance_estimate - shaping - self._k1 * s - self._k2 * reach) / self._b0
        return _saturate_and_integrate(self, u, s, shaping)
