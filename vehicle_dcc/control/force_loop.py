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

import numpy as np
from numba import njit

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


# --- The compiled law's packed layouts (VelocityCompensatedForceLoop.params / .state) ----------------
# Parameters: set at construction from the configuration.
FLP_TARGET = 0          # m_s g [N]
FLP_STIFFNESS = 1       # k [N/m]
FLP_DAMPING = 2         # b [N s/m]
FLP_INTEGRAL_RATE = 3   # r_I [1/s]
FLP_GAIN = 4            # w_f / K_h [(m/s)/N]
FLP_ALPHA = 5           # rate feed-forward alpha [-]
FLP_PERIOD = 6          # T [s]
FLP_LEAD = 7            # 1.0: the lead is on
FLP_LEAD_A = 8
FLP_LEAD_B0 = 9
FLP_LEAD_B1 = 10
FLP_INTEGRAL_LIMIT = 11  # |I| bound [N s]
FLP_LIMIT = 12          # rated current [A]
FLP_RATE_DECAY = 13     # exp(-w_d T) of the rate estimator
FLP_FILTER_OMEGA = 14   # w_F [rad/s] (0: no force filter)
FLP_FILTER_GAIN = 15    # 1 - exp(-w_F T) (1 with w_F = 0)
FLP_SUPPLY_CAP = 16     # Ps A1 [N]   (FlowLinearizedServo.rate_gain's constants)
FLP_SUPPLY_ROD = 17     # Ps A2 [N]
FLP_FLOW_GAIN = 18      # k_q
FLP_INV_CUBES = 19      # 1 / (A1^3 + A2^3)
FLP_FLOOR = 20          # the flow law's load floor [N]
FLP_COUNT = 21
# State: the filters, the integral, and the telemetry of the last update.
FLS_RATE_PREVIOUS = 0   # the rate estimator's last stroke sample [m]
FLS_RATE = 1            # its estimate v_hat [m/s]
FLS_RATE_READY = 2      # 1.0: the estimator has a sample
FLS_FILTER_VALUE = 3    # F_l [N]
FLS_FILTER_READY = 4    # 1.0: the force filter has a sample
FLS_LEAD_IN = 5
FLS_LEAD_OUT = 6
FLS_LEAD_FRESH = 7      # 1.0: the lead starts in its steady state at the next error
FLS_INITIALIZED = 8
FLS_INTEGRAL = 9        # I [N s]
FLS_LAST_SIGN = 10      # +1 / -1: the valve was saturated at +/- rated in the last step, else 0
FLS_FORCE_ERROR = 11
FLS_FORCE_DEMAND = 12
FLS_FILTERED_FORCE = 13
FLS_RATE_ESTIMATE = 14
FLS_RATE_COMMAND = 15
FLS_IMPLIED_STROKE = 16
FLS_SATURATED = 17
FLS_COUNT = 18


@njit(cache=True, error_model="numpy")
def rate_gain(p, force_n, extending):
    """K_v [(m/s)/A] at load ``force_n``: control/servo.FlowLinearizedServo.rate_gain, compiled."""
    load = p[FLP_SUPPLY_CAP] - force_n if extending else force_n + p[FLP_SUPPLY_ROD]
    floor = p[FLP_FLOOR]
    return p[FLP_FLOW_GAIN] * math.sqrt((load if load > floor else floor) * p[FLP_INV_CUBES])


@njit(cache=True, error_model="numpy")
def force_loop_reset(p, s, force_n, stroke_m):
    """Restart the filters from this sample (bumpless); the force integral is kept."""
    s[FLS_RATE_PREVIOUS] = stroke_m
    s[FLS_RATE] = 0.0
    s[FLS_RATE_READY] = 1.0
    s[FLS_FILTER_VALUE] = force_n
    s[FLS_FILTER_READY] = 1.0
    s[FLS_LEAD_FRESH] = 1.0
    s[FLS_LAST_SIGN] = 0.0
    s[FLS_INITIALIZED] = 1.0


@njit(cache=True, error_model="numpy")
def force_loop_update(p, s, force_n, stroke_m, reference_m, reference_rate_m_s):
    """One control step of the law (module docstring) on the packed parameters ``p`` and state ``s``:
    this sample's force and stroke (and servo-mode reference) -> current [A]."""
    if s[FLS_INITIALIZED] == 0.0:
        force_loop_reset(p, s, force_n, stroke_m)
    # v_hat: backward difference, low-passed exactly with the difference held (StrokeRateEstimator)
    if s[FLS_RATE_READY] == 0.0:
        s[FLS_RATE_PREVIOUS] = stroke_m
        s[FLS_RATE] = 0.0
        s[FLS_RATE_READY] = 1.0
    else:
        difference = (stroke_m - s[FLS_RATE_PREVIOUS]) / p[FLP_PERIOD]
        s[FLS_RATE_PREVIOUS] = stroke_m
        s[FLS_RATE] = difference + p[FLP_RATE_DECAY] * (s[FLS_RATE] - difference)
    v_hat = s[FLS_RATE]
    # F_l: the exact first-order step, output after this sample (prefilter.FirstOrderLowPass)
    if s[FLS_FILTER_READY] == 0.0:
        s[FLS_FILTER_VALUE] = force_n
        s[FLS_FILTER_READY] = 1.0
    if p[FLP_FILTER_OMEGA] == 0.0:
        s[FLS_FILTER_VALUE] = force_n
        filtered = force_n
    else:
        value = s[FLS_FILTER_VALUE]
        value += p[FLP_FILTER_GAIN] * (force_n - value)
        s[FLS_FILTER_VALUE] = value
        filtered = value
    target = p[FLP_TARGET]
    r_i = p[FLP_INTEGRAL_RATE]
    last_sign = s[FLS_LAST_SIGN]
    if r_i > 0.0:
        deviation = force_n - target
        # A positive deviation raises I, which lowers F_d and v: not while the valve is already at -rated.
        if not ((deviation > 0.0 and last_sign < 0.0) or (deviation < 0.0 and last_sign > 0.0)):
            limit = p[FLP_INTEGRAL_LIMIT]
            candidate = s[FLS_INTEGRAL] + deviation * p[FLP_PERIOD]
            s[FLS_INTEGRAL] = -limit if candidate < -limit else (limit if candidate > limit else candidate)
    stiffness = p[FLP_STIFFNESS]
    stroke_offset = stroke_m - reference_m
    demand = (target - stiffness * stroke_offset - p[FLP_DAMPING] * (v_hat - reference_rate_m_s)
              - r_i * s[FLS_INTEGRAL])
    error = demand - filtered
    if p[FLP_LEAD] > 0.5:
        if s[FLS_LEAD_FRESH] > 0.5:
            s[FLS_LEAD_IN] = error
            s[FLS_LEAD_OUT] = error
            s[FLS_LEAD_FRESH] = 0.0
        shaped = p[FLP_LEAD_A] * s[FLS_LEAD_OUT] + p[FLP_LEAD_B0] * error + p[FLP_LEAD_B1] * s[FLS_LEAD_IN]
        s[FLS_LEAD_IN] = error
        s[FLS_LEAD_OUT] = shaped
    else:
        shaped = error
    v = p[FLP_ALPHA] * v_hat + p[FLP_GAIN] * shaped
    u = v / rate_gain(p, force_n, v >= 0.0)
    limit = p[FLP_LIMIT]
    if u > limit:
        u = limit
        s[FLS_LAST_SIGN] = 1.0
    elif u < -limit:
        u = -limit
        s[FLS_LAST_SIGN] = -1.0
    else:
        s[FLS_LAST_SIGN] = 0.0
    s[FLS_SATURATED] = 1.0 if s[FLS_LAST_SIGN] != 0.0 else 0.0
    s[FLS_FORCE_ERROR] = error
    s[FLS_FORCE_DEMAND] = demand
    s[FLS_FILTERED_FORCE] = filtered
    s[FLS_RATE_ESTIMATE] = v_hat
    s[FLS_RATE_COMMAND] = v
    s[FLS_IMPLIED_STROKE] = (stroke_m + error / stiffness) if stiffness > 0.0 else stroke_m
    return u


def _state_property(index: int, kind=float, doc: str = ""):
    return property(lambda self: kind(self.state[index]), doc=doc)


class VelocityCompensatedForceLoop:
    """(F, x[, x_r, x_r']) of one corner -> valve current [A] (module docstring).

    The law runs compiled (:func:`force_loop_update`, numba, no fastmath) on two float64 vectors:
    ``params`` (FLP_*, set here from the configuration) and ``state`` (FLS_*). The ROS corner node and the
    in-process engine run this very kernel, so both give the same floats.

    Telemetry after :meth:`update`: ``force_error_n`` (F_d - F_l), ``force_demand_n`` (F_d),
    ``filtered_force_n`` (F_l), ``rate_estimate_m_s`` (v_hat), ``rate_command_m_s`` (v),
    ``implied_stroke_m`` (the stroke at which the realised spring balances F_l: x + e / k, or x if k = 0),
    ``integral_n_s`` (I) and ``saturated``.
    """

    __slots__ = ("params", "state")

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
        p = np.zeros(FLP_COUNT)
        p[FLP_TARGET] = config.dcc.force_target_n
        p[FLP_STIFFNESS] = stiffness
        p[FLP_DAMPING] = damping
        p[FLP_INTEGRAL_RATE] = integral_rate
        p[FLP_GAIN] = crossover / oil_column_stiffness_n_m(config)   # (m/s) per newton of force error
        p[FLP_ALPHA] = alpha
        p[FLP_PERIOD] = period
        tau, ratio = fl.lead_time_s, fl.lead_ratio
        p[FLP_LEAD] = 1.0 if tau > 0.0 else 0.0
        p[FLP_LEAD_A], p[FLP_LEAD_B0], p[FLP_LEAD_B1] = (_lead_coefficients(tau, ratio, period) if tau > 0.0
                                                         else (0.0, 1.0, 0.0))
        span = max(abs(config.actuator.stroke_min_m), abs(config.actuator.stroke_max_m))
        p[FLP_INTEGRAL_LIMIT] = (stiffness * span / integral_rate) if integral_rate > 0.0 else 0.0
        p[FLP_LIMIT] = config.actuator.rated_current_a
        rate_filter = StrokeRateEstimator(fl.rate_filter_rad_s, period)   # validates w_d and T
        p[FLP_RATE_DECAY] = rate_filter._decay
        force_filter = FirstOrderLowPass(fl.force_filter_rad_s, period)
        p[FLP_FILTER_OMEGA] = force_filter._omega
        p[FLP_FILTER_GAIN] = force_filter._gain
        flow = FlowLinearizedServo(config)  # only its rate_gain: K_v(F, sign v)
        p[FLP_SUPPLY_CAP] = flow._supply_cap
        p[FLP_SUPPLY_ROD] = flow._supply_rod
        p[FLP_FLOW_GAIN] = flow._kq
        p[FLP_INV_CUBES] = flow._inv_cubes
        p[FLP_FLOOR] = flow._floor
        self.params = p
        s = np.zeros(FLS_COUNT)
        s[FLS_LEAD_FRESH] = 1.0
        s[FLS_FORCE_DEMAND] = p[FLP_TARGET]
        s[FLS_FILTERED_FORCE] = p[FLP_TARGET]
        self.state = s

    force_error_n = _state_property(FLS_FORCE_ERROR)
    force_demand_n = _state_property(FLS_FORCE_DEMAND)
    filtered_force_n = _state_property(FLS_FILTERED_FORCE)
    rate_estimate_m_s = _state_property(FLS_RATE_ESTIMATE)
    rate_command_m_s = _state_property(FLS_RATE_COMMAND)
    implied_stroke_m = _state_property(FLS_IMPLIED_STROKE)
    integral_n_s = _state_property(FLS_INTEGRAL)
    saturated = _state_property(FLS_SATURATED, bool)
    initialized = _state_property(FLS_INITIALIZED, bool)

    def reset(self, force_n: float, stroke_m: float) -> None:
        """Restart the filters from this sample (bumpless); the force integral is kept."""
        force_loop_reset(self.params, self.state, float(force_n), float(stroke_m))

    def update(self, force_n: float, stroke_m: float, reference_m: float = 0.0,
               reference_rate_m_s: float = 0.0) -> float:
        """One control step: this sample's force and stroke (and servo-mode reference) -> current [A]."""
        return force_loop_update(self.params, self.state, float(force_n), float(stroke_m), float(reference_m),
                                 float(reference_rate_m_s))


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
