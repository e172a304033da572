"""The velocity-compensated corner: a force loop on the corner's own P1, P2, x that keeps its margins
with spool lag, a sample of command delay, sensor noise and friction (issue 22 item 5).

Why not the impedance rule + stroke servo (control/cascade.py) on such a plant: there the force loop
closes through the stroke servo and the oil column, so its crossover sits near K_h / b_eff (~400 rad/s,
K_h = beta_e (A1^2/V01 + A2^2/V02) = 8.17e6 N/m the oil-column stiffness), far above what a 4 ms sample
plus a 3-5 ms spool can carry: it limit-cycles at 24-42 Hz. Here the force loop's crossover is a
parameter of its own. Per control sample, with the corner's own measurements only::

    F     = P1 A1 - P2 A2                              actuator force (the pressure sensors')
    v_hat = LPF_wd( (x[k] - x[k-1]) / T )              stroke rate from the stroke samples (StrokeRateEstimator)
    F_l   = LPF_wF(NOTCH(F))                           keeps the ~22 Hz wheel/oil-column mode out of the loop
                                                       (the notch is optional, off by default)
    I    += (F - m_s g) T                              force integral (anti-windup below)
    F_d   = m_s g - k (x - x_r) - b (v_hat - x_r') - r_I I        the impedance to realise
    e     = F_d - F_l                                  force-loop error (``force_error_n``)
    v     = alpha v_hat + (w_f / K_h) LEAD(e)          commanded stroke rate [m/s]
    u     = v / (K_v(F, sign v) g_hat)                 clipped to +/- rated current; g_hat the valve's
                                                       flow gain over the datasheet's (ValveGainEstimator)

Since F' ~ K_h (v_valve - x'), the rate feed-forward ``alpha v_hat`` cancels the fraction alpha of the
oil column's reaction to the stroke rate, and what is left is a first-order force loop F' ~ w_f (F_d - F)
- K_h (1 - alpha) x': the crossover w_f is chosen independently of b, and the residual
K_h (1 - alpha) / w_f acts as an extra damper (1.6e4 N s/m with the study's numbers) that the design
counts in. K_v(F, sign v) is the flow law's steady rate gain at the measured load
(FlowLinearizedServo.rate_gain), so u inverts the valve's square-root characteristic. LEAD =
(1 + s tau_L) / (1 + s tau_L / N) adds phase against the spool lag near w_f (tau_L = 0: off, the
default: on the shipped plant, 5 ms spool and one sample of command delay, the study's lead limit-cycled
at ~30 Hz with the study's 128 rad/s crossover, and at the shipped 112 rad/s buys no comfort;
docs/data/ablation.json).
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

Valve flow gain: alpha v_hat and w_f / K_h reach the oil column through the true valve's flow gain g
times the datasheet's, leaving K_h (1 - g alpha) of the column; beyond g alpha = 1 the feed-forward is
positive feedback. With ``force_loop.valve_gain_adaptation_s`` > 0 each corner estimates g on line from
its own pressures, stroke and commands (:class:`ValveGainEstimator`) and divides u by the estimate;
the optional :class:`Notch` on the fed-back force (``notch_frequency_rad_s``, off by default) sits
before F_l. docs/controllers.md section 0.

Why one module: the law, its filters' constants (Notch, ValveGainEstimator) and the compiled kernels share
one packed layout (FLP_* / FLS_*); split over files, an index change in one would have to be followed in the
others by hand, and each kernel's disk cache is keyed on its own file.

Restart: :meth:`reset` re-initialises every filter from the sample it is given (rate estimate 0, the
lead in its steady state at the first error, the notch in its steady state, the integral kept; the
valve-gain estimate restarts its filters from the next sample and keeps its estimate and sums), so a
resume after a fallback is bumpless.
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


class Notch:
    """Second-order notch, matched pole-zero: zeros at exp(+/- j w T) (on the unit circle), poles at
    exp(-zeta w T) exp(+/- j w T sqrt(1 - zeta^2)) for zeta < 1 (a real pair otherwise), DC gain 1.

    y[k] = g (x[k] + b1 x[k-1] + b2 x[k-2]) - a1 y[k-1] - a2 y[k-2]. The compiled law runs these
    coefficients (FLP_NOTCH_*); :meth:`update` is the same filter in Python."""

    __slots__ = ("b1", "b2", "a1", "a2", "g", "_x1", "_x2", "_y1", "_y2")

    def __init__(self, omega_rad_s: float, zeta: float, period_s: float) -> None:
        wt = omega_rad_s * period_s
        if not (0.0 < wt < math.pi):
            raise ConfigError(f"notch at {omega_rad_s!r} rad/s: must lie between 0 and the Nyquist frequency")
        if not (zeta > 0.0 and math.isfinite(zeta)):
            raise ConfigError(f"notch damping = {zeta!r}: must be finite and > 0")
        self.b1, self.b2 = -2.0 * math.cos(wt), 1.0
        if zeta < 1.0:
            r = math.exp(-zeta * wt)
            self.a1, self.a2 = -2.0 * r * math.cos(wt * math.sqrt(1.0 - zeta * zeta)), r * r
        else:
            s = math.sqrt(zeta * zeta - 1.0)
            p1, p2 = math.exp(-(zeta - s) * wt), math.exp(-(zeta + s) * wt)
            self.a1, self.a2 = -(p1 + p2), p1 * p2
        self.g = (1.0 + self.a1 + self.a2) / (1.0 + self.b1 + self.b2)
        self._x1 = self._x2 = self._y1 = self._y2 = 0.0

    def reset(self, value: float) -> None:
        """Steady state at ``value`` (the notch's DC gain is 1)."""
        self._x1 = self._x2 = self._y1 = self._y2 = float(value)

    def update(self, x: float) -> float:
        y = self.g * (x + self.b1 * self._x1 + self.b2 * self._x2) - self.a1 * self._y1 - self.a2 * self._y2
        self._x2, self._x1, self._y2, self._y1 = self._x1, x, self._y1, y
        return y


# The longest command delay the estimate's valve model can hold (force_loop.adaptation_model_delay_samples).
ESTIMATOR_MAX_DELAY = 10


class ValveGainEstimator:
    """The constants of the corner's on-line estimate g_hat of its valve's true flow gain over the
    datasheet's (validated here; the compiled law runs the estimate, FLP_EST_* / FLS_EST_*).

    The valve's two metering edges pass q1 into the cap chamber and q2 out of the rod chamber; continuity
    gives q1 + q2 = (A1 + A2) x' + (V1 p1' - V2 p2') / beta, and the flow law (eq. 3) gives
    q1 + q2 = g kq u_v (sqrt(Ps - p1) + sqrt(p2 - Pr)) extending (sqrt(p1 - Pr) + sqrt(Ps - p2) retracting),
    with u_v the spool opening the command sets (through the board's own command delay and the datasheet
    spool lag) and g the valve's true flow gain over the datasheet's. Divided by A1 + A2 both sides are a
    stroke rate; both go through the same band-pass H(s) = (s / (s + w_lo)) (w_hi / (s + w_hi)):

        z   = H y,  y[k] = y[k-1] + dx + (V1 dp1 - V2 dp2) / (beta (A1 + A2))    measured (V at the stroke)
        phi = H / s q,  q = kq u_v (...) / (A1 + A2)                               commanded, datasheet gain

    discretely z = y_hi - LPF_lo(y_hi), y_hi = LPF_hi(y), and phi[k] = a_lo (phi[k-1] + T LPF_hi(q)), so that
    z = g phi exactly for the ideal chambers (1 - LPF_lo = a_lo (1 - z^-1) / (1 - a_lo z^-1)). The band
    removes the drift of the integrated flows (leakage, offsets) below w_lo and the spool / delay /
    sensor-noise content above w_hi. g_hat = <z phi> / <phi phi> over an exponential memory of
    ``adaptation_forgetting_s``, followed with time constant ``valve_gain_adaptation_s``, clipped to
    ``adaptation_gain_bounds``, and frozen while <phi phi>^(1/2) is under ``adaptation_excitation_m``
    (there the fit reads sensor noise). The corner divides its command by g_hat. With the estimate frozen
    (the standing truck, the linearisation's 0.1 um perturbations) the law is the fixed-gain law.

    The modelled opening u_v follows the commands the law sent (after its clip): delayed by
    ``adaptation_model_delay_samples`` (the board's own timing, not the plant's) and through the datasheet
    spool as a first-order lag (a second-order spool by its equivalent time constant 2 zeta / w_n).
    """

    __slots__ = ("period", "kq", "supply", "ret", "cap_area", "rod_area", "area", "beta", "cap_volume",
                 "rod_volume", "high_decay", "low_decay", "memory", "track", "low", "high", "threshold", "spool",
                 "delay")

    def __init__(self, config: ProjectConfig) -> None:
        fl, a = config.force_loop, config.actuator
        period = config.simulation.control_period_s
        band, bounds = tuple(fl.adaptation_band_rad_s), tuple(fl.adaptation_gain_bounds)
        if len(band) != 2:
            raise ConfigError(f"force_loop.adaptation_band_rad_s = {list(band)}: needs [low, high]")
        if len(bounds) != 2:
            raise ConfigError(f"force_loop.adaptation_gain_bounds = {list(bounds)}: needs [low, high]")
        lo, hi = (float(v) for v in band)
        low, high = (float(v) for v in bounds)
        if not (0.0 < lo < hi and math.isfinite(hi)):
            raise ConfigError(f"force_loop.adaptation_band_rad_s = {[lo, hi]}: needs 0 < low < high")
        if not (0.0 < low <= 1.0 <= high and math.isfinite(high)):
            raise ConfigError(f"force_loop.adaptation_gain_bounds = {[low, high]}: needs 0 < low <= 1 <= high")
        if not (fl.valve_gain_adaptation_s > 0.0):
            raise ConfigError(f"force_loop.valve_gain_adaptation_s = {fl.valve_gain_adaptation_s!r}: the estimate "
                              "needs a time constant > 0")
        delay = int(fl.adaptation_model_delay_samples)
        if not 0 <= delay <= ESTIMATOR_MAX_DELAY:
            raise ConfigError(f"force_loop.adaptation_model_delay_samples = {delay}: must be 0 to "
                              f"{ESTIMATOR_MAX_DELAY}")
        self.period = period
        self.kq = a.flow_gain_m3_s_a_sqrt_pa
        self.supply, self.ret = a.supply_pressure_pa, a.return_pressure_pa
        self.cap_area, self.rod_area = a.cap_area_m2, a.rod_area_m2
        self.area = a.cap_area_m2 + a.rod_area_m2
        self.beta = a.bulk_modulus_pa
        self.cap_volume, self.rod_volume = a.cap_volume_m3, a.rod_volume_m3
        self.high_decay = math.exp(-hi * period)
        self.low_decay = math.exp(-lo * period)
        self.memory = math.exp(-period / fl.adaptation_forgetting_s)
        self.track = 1.0 - math.exp(-period / fl.valve_gain_adaptation_s)
        self.low, self.high = low, high
        self.threshold = fl.adaptation_excitation_m ** 2
        first = a.spool_time_constant_s
        second = 2.0 * a.spool_damping_ratio / (2.0 * math.pi * a.spool_natural_frequency_hz)
        tau = {"first_order": first, "second_order": second}.get(a.spool_model, 0.0)
        self.spool = math.exp(-period / tau) if tau > 0.0 else 0.0
        self.delay = delay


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
FLP_NOTCH = 21          # 1.0: the notch on the fed-back force is on (Notch's coefficients next)
FLP_NOTCH_B1 = 22
FLP_NOTCH_B2 = 23
FLP_NOTCH_A1 = 24
FLP_NOTCH_A2 = 25
FLP_NOTCH_G = 26
FLP_EST = 27            # 1.0: the valve-gain estimate is on (ValveGainEstimator's constants next)
FLP_EST_KQ = 28
FLP_EST_SUPPLY = 29     # Ps [Pa]
FLP_EST_RETURN = 30     # Pr [Pa]
FLP_EST_CAP_AREA = 31
FLP_EST_ROD_AREA = 32
FLP_EST_AREA = 33       # A1 + A2
FLP_EST_BETA = 34
FLP_EST_CAP_VOLUME = 35
FLP_EST_ROD_VOLUME = 36
FLP_EST_HIGH_DECAY = 37  # exp(-w_hi T)
FLP_EST_LOW_DECAY = 38   # exp(-w_lo T)
FLP_EST_MEMORY = 39      # exp(-T / forgetting)
FLP_EST_TRACK = 40       # 1 - exp(-T / valve_gain_adaptation_s)
FLP_EST_LOW = 41         # the estimate's bounds
FLP_EST_HIGH = 42
FLP_EST_THRESHOLD = 43   # excitation threshold squared [m^2]
FLP_EST_SPOOL = 44       # exp(-T / tau_spool) of the modelled spool (0: none)
FLP_EST_DELAY = 45       # the modelled command delay [samples]
FLP_COUNT = 46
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
FLS_NOTCH_X1 = 18       # the notch's last two inputs and outputs
FLS_NOTCH_X2 = 19
FLS_NOTCH_Y1 = 20
FLS_NOTCH_Y2 = 21
FLS_EST_RESTART = 22    # 1.0: the estimate restarts its filters from the next sample's pressures and stroke
FLS_EST_GAIN = 23       # g_hat (1.0 with the estimate off)
FLS_EST_OPENING = 24    # the modelled spool opening [A]
FLS_EST_W = 25          # LPF_hi(q)
FLS_EST_PHI = 26        # phi
FLS_EST_Y = 27          # y, y_hi, LPF_lo(y_hi)
FLS_EST_Y_HIGH = 28
FLS_EST_Y_LOW = 29
FLS_EST_R = 30          # <z phi>, <phi phi>
FLS_EST_P = 31
FLS_EST_X = 32          # the last sample's stroke and pressures
FLS_EST_P1 = 33
FLS_EST_P2 = 34
FLS_EST_HEAD = 35       # the delay ring's oldest slot
FLS_EST_RING = 36       # ESTIMATOR_MAX_DELAY slots: the commands sent, oldest at FLS_EST_HEAD
FLS_COUNT = FLS_EST_RING + ESTIMATOR_MAX_DELAY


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
    s[FLS_NOTCH_X1] = force_n
    s[FLS_NOTCH_X2] = force_n
    s[FLS_NOTCH_Y1] = force_n
    s[FLS_NOTCH_Y2] = force_n
    s[FLS_EST_RESTART] = 1.0   # the valve-gain estimate restarts its filters on the next pressures
    s[FLS_INITIALIZED] = 1.0


@njit(cache=True, error_model="numpy")
def valve_gain_restart(p, s, cap_pressure_pa, rod_pressure_pa, stroke_m):
    """Restart the estimate's filters from this sample (the estimate, its sums and the modelled valve
    are kept)."""
    s[FLS_EST_X] = stroke_m
    s[FLS_EST_P1] = cap_pressure_pa
    s[FLS_EST_P2] = rod_pressure_pa
    s[FLS_EST_Y] = 0.0
    s[FLS_EST_Y_HIGH] = 0.0
    s[FLS_EST_Y_LOW] = 0.0
    s[FLS_EST_W] = 0.0
    s[FLS_EST_PHI] = 0.0
    s[FLS_EST_RESTART] = 0.0


@njit(cache=True, error_model="numpy")
def valve_gain_update(p, s, cap_pressure_pa, rod_pressure_pa, stroke_m):
    """This sample's estimate g_hat (ValveGainEstimator), from its pressures and stroke and the modelled
    opening of the commands already sent (:func:`valve_gain_command`)."""
    if s[FLS_EST_RESTART] > 0.5:
        valve_gain_restart(p, s, cap_pressure_pa, rod_pressure_pa, stroke_m)
    p1, p2, x = cap_pressure_pa, rod_pressure_pa, stroke_m
    v1 = p[FLP_EST_CAP_VOLUME] + p[FLP_EST_CAP_AREA] * x
    v2 = p[FLP_EST_ROD_VOLUME] - p[FLP_EST_ROD_AREA] * x
    s[FLS_EST_Y] = s[FLS_EST_Y] + ((x - s[FLS_EST_X]) + (v1 * (p1 - s[FLS_EST_P1]) - v2 * (p2 - s[FLS_EST_P2]))
                                   / (p[FLP_EST_BETA] * p[FLP_EST_AREA]))
    s[FLS_EST_X] = x
    s[FLS_EST_P1] = p1
    s[FLS_EST_P2] = p2
    high, low = p[FLP_EST_HIGH_DECAY], p[FLP_EST_LOW_DECAY]
    y = s[FLS_EST_Y]
    y_high = y + high * (s[FLS_EST_Y_HIGH] - y)
    s[FLS_EST_Y_HIGH] = y_high
    y_low = y_high + low * (s[FLS_EST_Y_LOW] - y_high)
    s[FLS_EST_Y_LOW] = y_low
    z = y_high - y_low
    u = s[FLS_EST_OPENING]
    supply, ret = p[FLP_EST_SUPPLY], p[FLP_EST_RETURN]
    if u >= 0.0:
        edges = math.sqrt(max(supply - p1, 0.0)) + math.sqrt(max(p2 - ret, 0.0))
    else:
        edges = math.sqrt(max(p1 - ret, 0.0)) + math.sqrt(max(supply - p2, 0.0))
    q = p[FLP_EST_KQ] * u * edges / p[FLP_EST_AREA]
    w = q + high * (s[FLS_EST_W] - q)
    s[FLS_EST_W] = w
    phi = low * (s[FLS_EST_PHI] + p[FLP_PERIOD] * w)
    s[FLS_EST_PHI] = phi
    memory = p[FLP_EST_MEMORY]
    r = memory * s[FLS_EST_R] + (1.0 - memory) * z * phi
    pp = memory * s[FLS_EST_P] + (1.0 - memory) * phi * phi
    s[FLS_EST_R] = r
    s[FLS_EST_P] = pp
    if pp > p[FLP_EST_THRESHOLD]:
        target = r / pp
        if target < p[FLP_EST_LOW]:
            target = p[FLP_EST_LOW]
        elif target > p[FLP_EST_HIGH]:
            target = p[FLP_EST_HIGH]
        gain = s[FLS_EST_GAIN]
        s[FLS_EST_GAIN] = gain + p[FLP_EST_TRACK] * (target - gain)
    return s[FLS_EST_GAIN]


@njit(cache=True, error_model="numpy")
def valve_gain_command(p, s, current_a):
    """The current sent this sample: it reaches the modelled spool after the modelled delay."""
    delay = int(p[FLP_EST_DELAY])
    if delay > 0:
        head = int(s[FLS_EST_HEAD])
        applied = s[FLS_EST_RING + head]
        s[FLS_EST_RING + head] = current_a
        s[FLS_EST_HEAD] = (head + 1) % delay
    else:
        applied = current_a
    s[FLS_EST_OPENING] = applied + p[FLP_EST_SPOOL] * (s[FLS_EST_OPENING] - applied)


@njit(cache=True, error_model="numpy")
def force_loop_update(p, s, force_n, stroke_m, reference_m, reference_rate_m_s, cap_pressure_pa,
                      rod_pressure_pa):
    """One control step of the law (module docstring) on the packed parameters ``p`` and state ``s``:
    this sample's force and stroke (and servo-mode reference; the two chamber pressures the force was
    measured from, for the valve-gain estimate) -> current [A]."""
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
    # the optional notch on the fed-back force (Notch), before the low-pass
    fed = force_n
    if p[FLP_NOTCH] > 0.5:
        fed = (p[FLP_NOTCH_G] * (force_n + p[FLP_NOTCH_B1] * s[FLS_NOTCH_X1] + p[FLP_NOTCH_B2] * s[FLS_NOTCH_X2])
               - p[FLP_NOTCH_A1] * s[FLS_NOTCH_Y1] - p[FLP_NOTCH_A2] * s[FLS_NOTCH_Y2])
        s[FLS_NOTCH_X2] = s[FLS_NOTCH_X1]
        s[FLS_NOTCH_X1] = force_n
        s[FLS_NOTCH_Y2] = s[FLS_NOTCH_Y1]
        s[FLS_NOTCH_Y1] = fed
    if s[FLS_FILTER_READY] == 0.0:
        s[FLS_FILTER_VALUE] = fed
        s[FLS_FILTER_READY] = 1.0
    if p[FLP_FILTER_OMEGA] == 0.0:
        s[FLS_FILTER_VALUE] = fed
        filtered = fed
    else:
        value = s[FLS_FILTER_VALUE]
        value += p[FLP_FILTER_GAIN] * (fed - value)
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
    estimate = p[FLP_EST] > 0.5
    if estimate:
        u /= valve_gain_update(p, s, cap_pressure_pa, rod_pressure_pa, stroke_m)
    limit = p[FLP_LIMIT]
    if u > limit:
        u = limit
        s[FLS_LAST_SIGN] = 1.0
    elif u < -limit:
        u = -limit
        s[FLS_LAST_SIGN] = -1.0
    else:
        s[FLS_LAST_SIGN] = 0.0
    if estimate and math.isfinite(u):   # a non-finite u is not sent (the corner holds the valve at null)
        valve_gain_command(p, s, u)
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

    With ``force_loop.notch_frequency_rad_s`` > 0 the fed-back force passes a :class:`Notch` before the
    low-pass; with ``force_loop.valve_gain_adaptation_s`` > 0 the command is divided by the on-line valve
    flow-gain estimate (:class:`ValveGainEstimator`, its state in the same ``state`` vector, FLS_EST_*).

    Telemetry after :meth:`update`: ``force_error_n`` (F_d - F_l), ``force_demand_n`` (F_d),
    ``filtered_force_n`` (F_l), ``rate_estimate_m_s`` (v_hat), ``rate_command_m_s`` (v),
    ``implied_stroke_m`` (the stroke at which the realised spring balances F_l: x + e / k, or x if k = 0),
    ``integral_n_s`` (I), ``saturated`` and ``valve_gain_estimate`` (g_hat).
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
        notch_frequency, notch_damping = fl.notch_frequency_rad_s, fl.notch_damping   # the node declares both
        if notch_frequency > 0.0:
            notch = Notch(notch_frequency, notch_damping, period)
            p[FLP_NOTCH] = 1.0
            p[FLP_NOTCH_B1], p[FLP_NOTCH_B2] = notch.b1, notch.b2
            p[FLP_NOTCH_A1], p[FLP_NOTCH_A2], p[FLP_NOTCH_G] = notch.a1, notch.a2, notch.g
        if fl.valve_gain_adaptation_s > 0.0:
            e = ValveGainEstimator(config)
            p[FLP_EST] = 1.0
            p[FLP_EST_KQ] = e.kq
            p[FLP_EST_SUPPLY], p[FLP_EST_RETURN] = e.supply, e.ret
            p[FLP_EST_CAP_AREA], p[FLP_EST_ROD_AREA], p[FLP_EST_AREA] = e.cap_area, e.rod_area, e.area
            p[FLP_EST_BETA] = e.beta
            p[FLP_EST_CAP_VOLUME], p[FLP_EST_ROD_VOLUME] = e.cap_volume, e.rod_volume
            p[FLP_EST_HIGH_DECAY], p[FLP_EST_LOW_DECAY] = e.high_decay, e.low_decay
            p[FLP_EST_MEMORY], p[FLP_EST_TRACK] = e.memory, e.track
            p[FLP_EST_LOW], p[FLP_EST_HIGH] = e.low, e.high
            p[FLP_EST_THRESHOLD] = e.threshold
            p[FLP_EST_SPOOL] = e.spool
            p[FLP_EST_DELAY] = float(e.delay)
        self.params = p
        s = np.zeros(FLS_COUNT)
        s[FLS_EST_GAIN] = 1.0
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
    valve_gain_estimate = _state_property(FLS_EST_GAIN, doc="g_hat: the valve's flow gain over the datasheet's "
                                          "(1.0 with force_loop.valve_gain_adaptation_s 0)")

    @property
    def estimates_valve_gain(self) -> bool:
        return bool(self.params[FLP_EST] > 0.5)

    def reset(self, force_n: float, stroke_m: float) -> None:
        """Restart the filters from this sample (bumpless); the force integral is kept."""
        force_loop_reset(self.params, self.state, float(force_n), float(stroke_m))

    def update(self, force_n: float, stroke_m: float, reference_m: float = 0.0,
               reference_rate_m_s: float = 0.0, cap_pressure_pa: float | None = None,
               rod_pressure_pa: float | None = None) -> float:
        """One control step: this sample's force and stroke (and servo-mode reference) -> current [A].
        The valve-gain estimate (``force_loop.valve_gain_adaptation_s`` > 0) needs the two pressures."""
        if cap_pressure_pa is None or rod_pressure_pa is None:
            if self.estimates_valve_gain:
                raise ConfigError("the valve-gain estimate needs the chamber pressures")
            cap_pressure_pa = rod_pressure_pa = 0.0
        return force_loop_update(self.params, self.state, float(force_n), float(stroke_m), float(reference_m),
                                 float(reference_rate_m_s), float(cap_pressure_pa), float(rod_pressure_pa))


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
