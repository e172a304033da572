"""The velocity-compensated corner: a force loop on the corner's own P1, P2, x that keeps its margins
with spool lag, a sample of command delay, sensor noise and friction (issue 22 item 5).

Why not the impedance rule + stroke servo (control/cascade.py) on such a plant: there the force loop
closes through the stroke servo and the oil column, so its crossover sits near K_h / b_eff (~400 rad/s,
K_h = beta_e (A1^2/V01 + A2^2/V02) = 8.17e6 N/m the oil-column stiffness), far above what a 4 ms sample
plus a 3-5 ms spool can carry: it limit-cycles at 24-42 Hz. Here the force loop's crossover is a
parameter of its own. Per control sample, with the corner's own measurements only::

    F     = P1 A1 - P2 A2                              actuator force (the pressure sensors')
    v_hat = LPF_wd( (x[k] - x[k-1]) / T )              stroke rate from the stroke samples (StrokeRateEstimator)
    F_l   = LPF_wF(F)                                  keeps the ~22 Hz wheel/oil-column mode out of the loop
    I    += (F - m_s g) T                              force integral (anti-windup below)
    F_d   = m_s g - k (x - x_r) - b (v_hat - x_r') - r_I I        the impedance to realise
    e     = F_d - F_l                                  force-loop error (``force_error_n``)
    v     = alpha v_hat + (w_f / K_h) LEAD(e)          commanded stroke rate [m/s]
    u     = v / K_v(F, sign v)                         clipped to +/- rated current

Since F' ~ K_h (v_valve - x'), the rate feed-forward ``alpha v_hat`` cancels the fraction alpha of the
oil column's reaction to the stroke rate, and what is left is a first-order force loop F' ~ w_f (F_d - F)
- K_h (1 - alpha) x': the crossover w_f is chosen independently of b, and the residual
K_h (1 - alpha) / w_f acts as an extra damper (1.6e4 N s/m with the study's numbers) that the design
counts in. K_v(F, sign v) is the flow law's steady rate gain at the measured load
(FlowLinearizedServo.rate_gain), so u inverts the valve's square-root characteristic. LEAD =
(1 + s tau_L) / (1 + s tau_L / N) adds phase against the spool lag near w_f (tau_L = 0: off, the
default: on the shipped plant, 5 ms spool and one sample of command delay, the study's lead limit-cycled
at ~30 Hz and a milder one only lowered the gain margin; docs/data/ablation.json).
In DCC mode x_r = 0 (the static equilibrium) and the set is ``force_loop.*``; in servo (M-PID) mode
x_r, x_r' are the central stroke reference, k, b the HPS spring-damper of ``servo.compliance_*``, r_I = 0,
and w_f, alpha the ``force_loop.servo_*`` overrides.

Discretisation (for any control period T; 1, 2, 4 ms are tested): every filter is the step-invariant
(zero-order-hold) equivalent of its continuous form, its pole at exactly exp(-p T):
- v_hat: the backward difference is the exact mean rate over the last period; held over that period it
  drives the low-pass stepped exactly, so for a piecewise-linear stroke v_hat equals the continuous
  filter's output at the samples (a ramp r t gives r (1 - exp(-w_d k T)) exactly, tested);
- F_l: the same exact first-order step (control/prefilter.FirstOrderLowPass, output after this sample);
- LEAD: matched pole-zero, zero at exp(-T / tau_L), pole at exp(-N T / tau_L), DC gain 1. Its gain at
  Nyquist is 2.7 for the study's tau_L 8.2 ms, N 3.18 at T = 4 ms (Tustin: N = 3.18; the lead's ZOH
  equivalent, e + (N - 1)(e - lp_before): 4.6, which on the shipped plant limit-cycled hardest).
Why not Tustin: it warps the poles (the lead's 388 rad/s pole at T = 4 ms lands at z = 0.126 instead of
exp(-pT) = 0.212, its time constant 35 % short), so a design would change with T; the exact / matched
forms keep every time constant exact at any T, and stay stable for any w T. The integral is a rectangle
sum, the law's algebra is evaluated on this sample's values and u is held over the period by the plant.

Anti-windup: |r_I I| is bounded by what the stroke range can balance (k times the larger stroke limit),
and I does not integrate further while the valve is saturated in the direction the integral pushes.

Restart: :meth:`reset` re-initialises every filter from the sample it is given (rate estimate 0, the
lead in its steady state at the first error, the integral kept), so a resume after a fallback is bumpless.
"""
from __future__ import annotations

import math

from ..errors import ConfigError
from ..params import FORCE_LOOPS, ProjectConfig
from .prefilter import FirstOrderLowPass
from .servo import FlowLinearizedServo

LOOPS = FORCE_LOOPS  # force_loop.dcc_corner_loop / servo_corner_loop


def oil_column_stiffness_n_m(config: ProjectConfig) -> float:
    """K_h = beta_e (A1^2 / V01 + A2^2 / V02) [N/m]: the nominal oil-column stiffness at zero stroke."""
    a = config.actuator
    return a.bulk_modulus_pa * (a.cap_area_m2 ** 2 / a.cap_volume_m3 + a.rod_area_m2 ** 2 / a.rod_volume_m3)


class StrokeRateEstimator:
    """Stroke rate [m/s] from stroke samples: backward difference, then a first-order low-pass at
    ``omega_rad_s`` stepped exactly with the difference held over the period (0 = no low-pass)."""

    __slots__ = ("_period", "_decay", "_previous", "rate", "initialized")

    def __init__(self, omega_rad_s: float, period_s: float) -> None:
        if not (omega_rad_s >= 0.0 and math.isfinite(omega_rad_s)):
            raise ConfigError(f"rate filter = {omega_rad_s!r} rad/s: must be finite and >= 0")
        if not (period_s > 0.0 and math.isfinite(period_s)):
            raise ConfigError(f"control period = {period_s!r} s: must be finite and > 0")
        self._period = float(period_s)
        self._decay = math.exp(-omega_rad_s * self._period)
        self._previous = 0.0
        self.rate = 0.0
        self.initialized = False

    def reset(self, stroke_m: float, rate_m_s: float = 0.0) -> None:
        """Restart from this stroke sample (the next difference is taken from it) with this estimate."""
        self._previous = float(stroke_m)
        self.rate = float(rate_m_s)
        self.initialized = True

    def update(self, stroke_m: float) -> float:
        """This sample's rate estimate; the first sample after construction only initialises (rate 0)."""
        if not self.initialized:
            self.reset(stroke_m)
            return self.rate
        difference = (stroke_m - self._previous) / self._period
        self._previous = stroke_m
        self.rate = difference + self._decay * (self.rate - difference)
        return self.rate


class VelocityCompensatedForceLoop:
    """(F, x[, x_r, x_r']) of one corner -> valve current [A] (module docstring).

    Telemetry after :meth:`update`: ``force_error_n`` (F_d - F_l), ``force_demand_n`` (F_d),
    ``filtered_force_n`` (F_l), ``rate_estimate_m_s`` (v_hat), ``rate_command_m_s`` (v),
    ``implied_stroke_m`` (the stroke at which the realised spring balances F_l: x + e / k, or x if k = 0),
    ``integral_n_s`` (I) and ``saturated``.
    """

    __slots__ = ("_target", "_stiffness", "_damping", "_integral_rate", "_gain", "_alpha", "_period",
                 "_lead", "_lead_a", "_lead_b0", "_lead_b1", "_integral_limit", "_limit", "_flow", "rate_estimator",
                 "force_filter", "_lead_in", "_lead_out", "initialized", "force_error_n", "force_demand_n",
                 "filtered_force_n", "rate_estimate_m_s", "rate_command_m_s", "implied_stroke_m",
                 "integral_n_s", "saturated", "_last_sign", "_lead_fresh")

    def __init__(self, config: ProjectConfig, mode: str = "dcc") -> None:
        fl = config.force_loop
        period = config.simulation.control_period_s
        if mode == "dcc":
            stiffness, damping = fl.stiffness_n_m, fl.damping_n_s_m
            crossover, alpha, integral_rate = fl.crossover_rad_s, fl.rate_feedforward, fl.integral_rate_1_s
        elif mode == "servo":
            stiffness, damping = config.servo.compliance_stiffness_n_m, config.servo.compliance_damping_n_s_m
            crossover, alpha, integral_rate = fl.servo_crossover_rad_s, fl.servo_rate_feedforward, 0.0
        else:
            raise ConfigError(f"mode = {mode!r}: the velocity-compensated loop runs in dcc or servo mode")
        self._target = config.dcc.force_target_n
        self._stiffness = stiffness
        self._damping = damping
        self._integral_rate = integral_rate
        self._gain = crossover / oil_column_stiffness_n_m(config)   # (m/s) per newton of force error
        self._alpha = alpha
        self._period = period
        tau, ratio = fl.lead_time_s, fl.lead_ratio
        self._lead = tau > 0.0
        self._lead_a, self._lead_b0, self._lead_b1 = (_lead_coefficients(tau, ratio, period) if self._lead
                                                      else (0.0, 1.0, 0.0))
        span = max(abs(config.actuator.stroke_min_m), abs(config.actuator.stroke_max_m))
        self._integral_limit = (stiffness * span / integral_rate) if integral_rate > 0.0 else 0.0
        self._limit = config.actuator.rated_current_a
        self._flow = FlowLinearizedServo(config)  # only its rate_gain: K_v(F, sign v)
        self.rate_estimator = StrokeRateEstimator(fl.rate_filter_rad_s, period)
        self.force_filter = FirstOrderLowPass(fl.force_filter_rad_s, period)
        self._lead_in = self._lead_out = 0.0
        self._lead_fresh = True
        self.initialized = False
        self.integral_n_s = 0.0
        self._last_sign = 0   # +1 / -1: the valve was saturated at +/- rated in the last step
        self.force_error_n = 0.0
        self.force_demand_n = self._target
        self.filtered_force_n = self._target
        self.rate_estimate_m_s = 0.0
        self.rate_command_m_s = 0.0
        self.implied_stroke_m = 0.0
        self.saturated = False

    def reset(self, force_n: float, stroke_m: float) -> None:
        """Restart the filters from this sample (bumpless); the force integral is kept."""
        self.rate_estimator.reset(stroke_m)
        self.force_filter.reset(force_n)
        self._lead_fresh = True   # the lead starts in its steady state at the first error
        self._last_sign = 0
        self.initialized = True

    def update(self, force_n: float, stroke_m: float, reference_m: float = 0.0,
               reference_rate_m_s: float = 0.0) -> float:
        """One control step: this sample's force and stroke (and servo-mode reference) -> current [A]."""
        if not self.initialized:
            self.reset(force_n, stroke_m)
        v_hat = self.rate_estimator.update(stroke_m)
        filtered = self.force_filter.update(force_n)
        r_i = self._integral_rate
        if r_i > 0.0:
            deviation = force_n - self._target
            # A positive deviation raises I, which lowers F_d and v: not while the valve is already at -rated.
            if not ((deviation > 0.0 and self._last_sign < 0) or (deviation < 0.0 and self._last_sign > 0)):
                limit = self._integral_limit
                candidate = self.integral_n_s + deviation * self._period
                self.integral_n_s = -limit if candidate < -limit else (limit if candidate > limit else candidate)
        stroke_offset = stroke_m - reference_m
        demand = (self._target - self._stiffness * stroke_offset - self._damping * (v_hat - reference_rate_m_s)
                  - r_i * self.integral_n_s)
        error = demand - filtered
        if self._lead:
            if self._lead_fresh:
                self._lead_in = self._lead_out = error
                self._lead_fresh = False
            shaped = self._lead_a * self._lead_out + self._lead_b0 * error + self._lead_b1 * self._lead_in
            self._lead_in, self._lead_out = error, shaped
        else:
            shaped = error
        v = self._alpha * v_hat + self._gain * shaped
        u = v / self._flow.rate_gain(force_n, v >= 0.0)
        limit = self._limit
        if u > limit:
            u, self._last_sign = limit, 1
        elif u < -limit:
            u, self._last_sign = -limit, -1
        else:
            self._last_sign = 0
        self.saturated = self._last_sign != 0
        self.force_error_n = error
        self.force_demand_n = demand
        self.filtered_force_n = filtered
        self.rate_estimate_m_s = v_hat
        self.rate_command_m_s = v
        self.implied_stroke_m = (stroke_m + error / self._stiffness) if self._stiffness > 0.0 else stroke_m
        return u


def _lead_coefficients(tau_s: float, ratio: float, period_s: float) -> tuple[float, float, float]:
    """(a, b0, b1) of y[k] = a y[k-1] + b0 e[k] + b1 e[k-1] for (1 + s tau) / (1 + s tau / N): the
    matched pole-zero map (zero at exp(-T / tau), pole at exp(-N T / tau)), DC gain 1."""
    zero, pole = math.exp(-period_s / tau_s), math.exp(-ratio * period_s / tau_s)
    k = (1.0 - pole) / (1.0 - zero)
    return pole, k, -k * zero


def scale_force_loop_gain(config: ProjectConfig, factor: float) -> ProjectConfig:
    """``config`` with the force-loop gain of the DCC corner loop it selects scaled by ``factor``:
    ``force_loop.crossover_rad_s`` for the velocity-compensated loop; ``dcc.force_gain`` and
    ``dcc.force_integral_gain`` together (the impedance rule's force gain, its K_I / K_f kept) for the
    stroke servo. The margins command sweeps it for the gain margin."""
    if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not (math.isfinite(factor) and factor > 0):
        raise ConfigError(f"force-loop gain factor = {factor!r}: must be a finite number > 0")
    if config.force_loop.dcc_corner_loop == "velocity_compensated":
        return config.replace(force_loop={"crossover_rad_s": config.force_loop.crossover_rad_s * factor})
    return config.replace(dcc={"force_gain": config.dcc.force_gain * factor,
                               "force_integral_gain": config.dcc.force_integral_gain * factor})
