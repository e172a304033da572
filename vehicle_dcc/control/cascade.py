"""One corner's cascade controller: the unit that runs in each corner's servo module.

Mode "dcc" (paper Fig. 4): the corner's own pressures give its actuator force F = P1 A1 - P2 A2, a
first-order low-pass (``dcc.force_filter_rad_s``) smooths it, the generalized impedance rule (eq. 20)
turns the force error into a compliant stroke set-point x_d *and its rate* x_d' (the rule's own ODE),
and the stroke servo tracks them with the valve current. Mode "servo": the same servo tracks a stroke
reference sent by the central M-PID, offset onto a base impedance (``servo.compliance_*``, the HPS's
spring-damper on the corner's own force; damping 0 = a rigid position servo), so the baselines differ
only in architecture and in what the corner is asked to be.

The stroke servo is ``servo.inner_loop``:
- ``flow_linearized`` (recommended; control/servo.py): velocity feed-forward through the flow law,
  P feedback, dynamic pressure feedback;
- ``nfitsmc``: the paper's FDO-based NFITSMC (eqs. 10, 15-17) on the acceleration-type model. x_d
  then passes through the critically damped prefilter (``dcc.reference_filter_rad_s``) for the x_d''
  the law needs, as the first implementation did; with ``dcc.force_filter_rad_s: 0`` and
  ``servo.compliance_damping_n_s_m: 0`` this is that implementation, number for number;
- ``nfitsmc_velocity``: the law reduced to the velocity-type model x1' = f + b0 u, the FDO run on the
  stroke alone (control/smc.py).
Why the 2nd-order prefilter is gone from the DCC path (docs/stroke-servo.md): it sits inside the
force -> x_d -> stroke -> force loop and multiplies the realised impedance by (s + w)^2 / w^2, which makes
the actuator stiff above ~5 Hz whatever the servo does.

The velocity-compensated corner (``force_loop.dcc_corner_loop`` / ``force_loop.servo_corner_loop``
``velocity_compensated``; control/force_loop.py) replaces the impedance rule and the stroke servo with
one force loop realising the impedance on the corner's own P1, P2, x (in servo mode the HPS
spring-damper offset by the central reference, clamped to the stroke limits as above). Its telemetry:
``force_error_n`` = F_d - F_l (the force loop's error), ``stroke_reference_m`` = the stroke at which
the realised spring balances the filtered force, ``disturbance_estimate`` = F_d, ``sliding_variable`` 0.

Inputs are one corner's :class:`CornerMeasurement` (and, in servo mode, its
:class:`StrokeReferenceSample`); nothing from other corners. The stroke rate x2 is the measured
``stroke_rate_m_s`` the plant publishes (a displacement sensor with a rate output) when
``sensors.stroke_rate_output`` is true; when it is false (the plant sends 0.0 there) every loop takes
x2 from a :class:`~vehicle_dcc.control.force_loop.StrokeRateEstimator` on the corner's own stroke
samples (bandwidth ``force_loop.rate_filter_rad_s``), as a board does. The velocity-compensated loop
always estimates its own rate (``nfitsmc_velocity`` uses none).

Safe output: non-finite or implausible input (outside generous multiples of the physical ranges,
see the PLAUSIBLE constants), a measurement whose step does not increase, a missing (servo) or
non-finite/implausible reference all give current 0 A (valve at null, which hydraulically locks the
actuator), ``fallback=True`` and the matching FAULT_* bits, for that step only. On the next good
measurement the loop resumes with its filters and integrals re-initialized from that sample (bumpless).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..corners import corner_index
from ..errors import ConfigError
from ..kernel_cache import key_on_callees
from ..params import ProjectConfig
from ..signals import (FAULT_NONFINITE_INPUT, FAULT_REFERENCE_LOST, FAULT_REFERENCE_REJECTED, FAULT_STALE_INPUT,
                       MODE_DCC, MODE_SERVO, CornerCommand, CornerMeasurement, StrokeReferenceSample)
from .force_loop import (FLS_FORCE_DEMAND, FLS_FORCE_ERROR, FLS_IMPLIED_STROKE, FLS_SATURATED, StrokeRateEstimator,
                         VelocityCompensatedForceLoop, force_loop_reset, force_loop_update)
from ._math import take_step
from .impedance import GeneralizedImpedanceRule, stroke_limits_m
from .observer import FiniteTimeDisturbanceObserver
from .prefilter import CriticallyDampedPrefilter, FirstOrderLowPass
from .servo import FlowLinearizedServo
from .smc import TerminalSlidingModeLaw, VelocityTerminalSlidingModeLaw

MODES = {"dcc": MODE_DCC, "servo": MODE_SERVO}

_isfinite = math.isfinite

# Plausibility bounds of a corner's sensors. A value outside (NaN and inf included) is treated like a
# non-finite one: valve at null, FAULT_NONFINITE_INPUT. Without them a few absurd but finite samples
# (e.g. a stroke rate of 1e308 m/s from a corrupted frame) wind the observer up to ~1e100 and hold the
# valve saturated for ever after. Generous multiples of the physical ranges, so no real sample is lost:
PRESSURE_PLAUSIBLE_SUPPLY_MULTIPLE = 4.0   # |P| <= 4 Ps (the plant keeps P in [0.1 MPa, Ps])
STROKE_PLAUSIBLE_RANGE_MULTIPLE = 4.0      # |stroke| <= 4 x the larger end stop
STROKE_RATE_PLAUSIBLE_M_S = 20.0           # the valve's no-load rate at rated current is ~0.6 m/s
REFERENCE_ACCELERATION_PLAUSIBLE_M_S2 = 1.0e4


# --- The compiled corner (the velocity-compensated loop's corners): packed layouts ---------------------
CNP_CAP_AREA = 0
CNP_ROD_AREA = 1
CNP_PRESSURE_BOUND = 2
CNP_STROKE_BOUND = 3
CNP_RATE_BOUND = 4
CNP_REFERENCE_ACCELERATION_BOUND = 5
CNP_STROKE_LOW = 6
CNP_STROKE_HIGH = 7
CNP_DCC = 8             # 1.0 dcc mode (x_r = 0), 0.0 servo mode (the central reference)
CNP_COUNT = 9
# State: the step bookkeeping, then the last step's command in CornerCommand's order.
CNS_HAS_LAST = 0        # 1.0 once a step was taken (the stale-input check starts)
CNS_LAST_STEP = 1
CNS_RESUME = 2          # 1.0: re-initialise the loop from the next good sample
CNS_STEP = 3
CNS_CURRENT = 4
CNS_SATURATED = 5
CNS_FALLBACK = 6
CNS_FAULTS = 7
CNS_FORCE = 8
CNS_FORCE_ERROR = 9
CNS_STROKE_REFERENCE = 10
CNS_STROKE_REFERENCE_RATE = 11
CNS_SLIDING = 12
CNS_DISTURBANCE = 13
CNS_COUNT = 14


@njit(cache=True, error_model="numpy")
def _hold_at_null_compiled(cs, faults):
    cs[CNS_RESUME] = 1.0
    cs[CNS_CURRENT] = 0.0
    cs[CNS_SATURATED] = 0.0
    cs[CNS_FALLBACK] = 1.0
    cs[CNS_FAULTS] = faults
    return 0.0


@njit(cache=True, error_model="numpy")
def force_loop_corner_step(cp, cs, fp, fs, step, cap_pressure_pa, rod_pressure_pa, stroke_m, stroke_rate_m_s,
                           has_reference, reference_m, reference_rate_m_s, reference_acceleration_m_s2):
    """:meth:`CornerController.update_values` of a velocity-compensated corner, compiled: the input checks,
    the safe output, the reference clamp and the law (control/force_loop.force_loop_update) on the corner's
    packed parameters ``cp`` / state ``cs`` (CNP_* / CNS_*) and the law's ``fp`` / ``fs``. Returns the
    current [A]; the rest of the command is in ``cs``. Both engines call this one kernel."""
    faults = take_step(cs, CNS_HAS_LAST, CNS_LAST_STEP, step)
    p1, p2, x1, x2 = cap_pressure_pa, rod_pressure_pa, stroke_m, stroke_rate_m_s
    pb, xb, vb = cp[CNP_PRESSURE_BOUND], cp[CNP_STROKE_BOUND], cp[CNP_RATE_BOUND]
    if not (-pb <= p1 <= pb and -pb <= p2 <= pb and -xb <= x1 <= xb and -vb <= x2 <= vb):
        faults |= FAULT_NONFINITE_INPUT
    dcc = cp[CNP_DCC] > 0.5
    if not dcc:
        ab = cp[CNP_REFERENCE_ACCELERATION_BOUND]
        if not has_reference:
            faults |= FAULT_REFERENCE_LOST
        elif not (-xb <= reference_m <= xb and -vb <= reference_rate_m_s <= vb
                  and -ab <= reference_acceleration_m_s2 <= ab):
            faults |= FAULT_REFERENCE_REJECTED
    cs[CNS_STEP] = step
    if faults:
        return _hold_at_null_compiled(cs, faults)
    force = p1 * cp[CNP_CAP_AREA] - p2 * cp[CNP_ROD_AREA]
    if dcc:
        xr, xr_rate = 0.0, 0.0
    else:
        xr, xr_rate = reference_m, reference_rate_m_s
        if xr < cp[CNP_STROKE_LOW]:
            xr, xr_rate = cp[CNP_STROKE_LOW], 0.0
        elif xr > cp[CNP_STROKE_HIGH]:
            xr, xr_rate = cp[CNP_STROKE_HIGH], 0.0
    if cs[CNS_RESUME] > 0.5:
        force_loop_reset(fp, fs, force, x1)
        cs[CNS_RESUME] = 0.0
    current = force_loop_update(fp, fs, force, x1, xr, xr_rate, p1, p2)
    if not math.isfinite(current):
        return _hold_at_null_compiled(cs, FAULT_NONFINITE_INPUT)
    cs[CNS_CURRENT] = current
    cs[CNS_SATURATED] = fs[FLS_SATURATED]
    cs[CNS_FALLBACK] = 0.0
    cs[CNS_FAULTS] = 0.0
    cs[CNS_FORCE] = force
    cs[CNS_FORCE_ERROR] = fs[FLS_FORCE_ERROR]
    cs[CNS_STROKE_REFERENCE] = fs[FLS_IMPLIED_STROKE]
    cs[CNS_STROKE_REFERENCE_RATE] = xr_rate
    cs[CNS_SLIDING] = 0.0
    cs[CNS_DISTURBANCE] = fs[FLS_FORCE_DEMAND]
    return current


key_on_callees(force_loop_corner_step)   # it inlines control/force_loop's law (vehicle_dcc/kernel_cache.py)


class CornerController:
    """Cascade compliance (dcc) or stroke servo (servo) controller of one corner."""

    def __init__(self, corner: str, config: ProjectConfig, mode: str = "dcc") -> None:
        if mode not in MODES:
            raise ConfigError(f"mode = {mode!r}: a corner controller runs in one of {', '.join(MODES)}")
        corner_index(corner, config.axles)  # rejects an id this vehicle lacks
        self.corner = corner
        self.mode = mode
        self._mode_code = MODES[mode]
        self._dcc = mode == "dcc"
        dcc, actuator = config.dcc, config.actuator
        self._cap_area = actuator.cap_area_m2
        self._rod_area = actuator.rod_area_m2
        self._force_target = dcc.force_target_n
        self._stroke_low, self._stroke_high = stroke_limits_m(config)
        self._pressure_bound = PRESSURE_PLAUSIBLE_SUPPLY_MULTIPLE * actuator.supply_pressure_pa
        self._stroke_bound = STROKE_PLAUSIBLE_RANGE_MULTIPLE * max(abs(actuator.stroke_min_m),
                                                                     abs(actuator.stroke_max_m))
        period = config.simulation.control_period_s
        servo = config.servo
        self.inner_loop = servo.inner_loop
        self.force_filter = FirstOrderLowPass(dcc.force_filter_rad_s, period)
        if self._dcc:
            self.impedance = GeneralizedImpedanceRule(config)
        elif servo.compliance_damping_n_s_m > 0.0:
            # The base spring-damper in SI: K_f = 1, no force integral (the HPS has none).
            self.impedance = GeneralizedImpedanceRule.from_gains(
                servo.compliance_stiffness_n_m, servo.compliance_damping_n_s_m, 1.0, 0.0, 1.0, period,
                self._stroke_low - self._stroke_high, self._stroke_high - self._stroke_low)
        else:
            self.impedance = None
        self.prefilter = CriticallyDampedPrefilter(dcc.reference_filter_rad_s, period)
        self.observer = FiniteTimeDisturbanceObserver(dcc.observer_gains, dcc.observer_lipschitz, dcc.smc_b0,
                                                      period)
        self.servo = FlowLinearizedServo(config) if self.inner_loop == "flow_linearized" else None
        if self.inner_loop == "nfitsmc":
            self.sliding_mode = TerminalSlidingModeLaw(config)
        elif self.inner_loop == "nfitsmc_velocity":
            self.sliding_mode = VelocityTerminalSlidingModeLaw(config)
        else:
            self.sliding_mode = None
        loop_choice = config.force_loop.dcc_corner_loop if self._dcc else config.force_loop.servo_corner_loop
        self.force_loop = (VelocityCompensatedForceLoop(config, mode) if loop_choice == "velocity_compensated"
                           else None)
        # Without a rate output (the plant sends 0.0 there) the corner derives x2 from its stroke samples.
        self.rate_estimator = (StrokeRateEstimator(config.force_loop.rate_filter_rad_s, period)
                               if self.force_loop is None and not config.sensors.stroke_rate_output else None)
        self._last_step: int | None = None
        self._resume = True  # (re)initialize observer and sliding integral on the next good sample
        # The velocity-compensated corner runs compiled (force_loop_corner_step): its parameters and state
        # as packed vectors, the same kernel in the ROS node and the in-process engine.
        self.compiled = self.force_loop is not None
        if self.compiled:
            cp = np.zeros(CNP_COUNT)
            cp[CNP_CAP_AREA] = self._cap_area
            cp[CNP_ROD_AREA] = self._rod_area
            cp[CNP_PRESSURE_BOUND] = self._pressure_bound
            cp[CNP_STROKE_BOUND] = self._stroke_bound
            cp[CNP_RATE_BOUND] = STROKE_RATE_PLAUSIBLE_M_S
            cp[CNP_REFERENCE_ACCELERATION_BOUND] = REFERENCE_ACCELERATION_PLAUSIBLE_M_S2
            cp[CNP_STROKE_LOW] = self._stroke_low
            cp[CNP_STROKE_HIGH] = self._stroke_high
            cp[CNP_DCC] = 1.0 if self._dcc else 0.0
            self.compiled_params = cp
            self.compiled_state = np.zeros(CNS_COUNT)
            self.compiled_state[CNS_RESUME] = 1.0
            self.compiled_state[CNS_STEP] = -1.0
        # The last step's command, as attributes (the names of CornerCommand / engine.COMMAND_FIELDS), so
        # the in-process engine can record them without building a CornerCommand. On a fallback the
        # telemetry keeps the last good values (0.0 before the first good sample).
        self.step = -1
        self.current_a = 0.0
        self.saturated = False
        self.fallback = False
        self.faults = 0
        self.actuator_force_n = 0.0
        self.force_error_n = 0.0
        self.stroke_reference_m = 0.0
        self.stroke_reference_rate_m_s = 0.0
        self.sliding_variable = 0.0
        self.disturbance_estimate = 0.0

    def set_impedance_gains(self, dcc) -> None:
        """A DCC corner takes ``dcc``'s (DccParams) impedance gains from its next step on (a run-time
        parameter change); the rule's state carries over. Only the DCC runs the ``dcc`` impedance. With
        ``force_loop.dcc_corner_loop`` velocity_compensated the rule is not in the loop (the realised
        impedance is ``force_loop.stiffness_n_m`` / ``damping_n_s_m``, fixed for the run), so the change is
        refused with that reason rather than accepted and ignored."""
        if not self._dcc:
            raise ConfigError(f"corner {self.corner} runs in {self.mode} mode: the dcc impedance gains are not its own")
        if self.force_loop is not None:
            raise ConfigError(f"corner {self.corner} runs the velocity-compensated loop: the dcc impedance gains are "
                              "not in it (its impedance is force_loop.stiffness_n_m / damping_n_s_m, set at start)")
        self.impedance.set_gains(dcc.stiffness, dcc.damping, dcc.force_gain, dcc.force_integral_gain)

    def update(self, m: CornerMeasurement, reference: StrokeReferenceSample | None = None) -> CornerCommand:
        """One control step: this corner's measurement (and servo reference) -> its valve command."""
        self.update_values(m.step, m.cap_pressure_pa, m.rod_pressure_pa, m.stroke_m, m.stroke_rate_m_s, reference)
        return CornerCommand(self.step, self.current_a, self.saturated, self.fallback, self._mode_code,
                             self.actuator_force_n, self.force_error_n, self.stroke_reference_m,
                             self.stroke_reference_rate_m_s, self.sliding_variable, self.disturbance_estimate,
                             self.faults)

    def warm_up(self) -> None:
        """Load (or compile) the compiled law now, on scratch copies of its vectors: the first call of a
        numba kernel in a process costs ~0.5 s (numba's start), which a node pays at start-up instead of
        in its answer to step 0. This object's state is untouched."""
        if self.compiled:
            fl = self.force_loop
            force_loop_corner_step(self.compiled_params, self.compiled_state.copy(), fl.params, fl.state.copy(), 0,
                                   0.0, 0.0, 0.0, 0.0, False, 0.0, 0.0, 0.0)

    def pull_compiled_command(self, step: int) -> None:
        """The compiled corner's last command (its packed state) into this object's attributes."""
        (_, _, _, _, current, saturated, fallback, faults, force, force_error, reference, reference_rate, sliding,
         disturbance) = self.compiled_state.tolist()
        self.step = step
        self._report(current, saturated > 0.5, fallback > 0.5, int(faults), force, force_error, reference,
                     reference_rate, sliding, disturbance)

    def _report(self, current, saturated, fallback, faults, force, force_error, reference, reference_rate, sliding,
                disturbance) -> None:
        """The command and telemetry of a step into the attributes :meth:`update` reads (either law path)."""
        self.current_a = current
        self.saturated = saturated
        self.fallback = fallback
        self.faults = faults
        self.actuator_force_n = force
        self.force_error_n = force_error
        self.stroke_reference_m = reference
        self.stroke_reference_rate_m_s = reference_rate
        self.sliding_variable = sliding
        self.disturbance_estimate = disturbance

    def _hold_at_null(self, faults: int) -> float:
        """Valve to null and report ``faults``; the observer and the sliding integral restart on the next
        good sample, and telemetry repeats the last good values (never NaN)."""
        self._resume = True
        self.current_a = 0.0
        self.saturated = False
        self.fallback = True
        self.faults = faults
        return 0.0

    def update_values(self, step: int, cap_pressure_pa: float, rod_pressure_pa: float, stroke_m: float,
                      stroke_rate_m_s: float, reference: StrokeReferenceSample | None = None) -> float:
        """:meth:`update` on plain numbers: returns the valve current [A]; the rest of the command is left
        in the attributes (``saturated``, ``fallback``, ``faults``, telemetry). One code path for both."""
        if self.compiled:
            fl = self.force_loop
            if reference is None:
                current = force_loop_corner_step(self.compiled_params, self.compiled_state, fl.params, fl.state, step,
                                                 cap_pressure_pa, rod_pressure_pa, stroke_m, stroke_rate_m_s, False,
                                                 0.0, 0.0, 0.0)
            else:
                current = force_loop_corner_step(self.compiled_params, self.compiled_state, fl.params, fl.state, step,
                                                 cap_pressure_pa, rod_pressure_pa, stroke_m, stroke_rate_m_s, True,
                                                 reference.stroke_m, reference.stroke_rate_m_s,
                                                 reference.stroke_acceleration_m_s2)
            self.pull_compiled_command(step)
            return current
        faults = 0
        if self._last_step is not None and step <= self._last_step:
            faults |= FAULT_STALE_INPUT
        else:
            self._last_step = step
        p1, p2, x1, x2 = cap_pressure_pa, rod_pressure_pa, stroke_m, stroke_rate_m_s
        # Chained comparisons are False for NaN, so these also reject NaN and inf.
        pb, xb, vb = self._pressure_bound, self._stroke_bound, STROKE_RATE_PLAUSIBLE_M_S
        if not (-pb <= p1 <= pb and -pb <= p2 <= pb and -xb <= x1 <= xb and -vb <= x2 <= vb):
            faults |= FAULT_NONFINITE_INPUT
        if not self._dcc:
            if reference is None:
                faults |= FAULT_REFERENCE_LOST
            elif not (-xb <= reference.stroke_m <= xb and -vb <= reference.stroke_rate_m_s <= vb
                      and -REFERENCE_ACCELERATION_PLAUSIBLE_M_S2 <= reference.stroke_acceleration_m_s2
                      <= REFERENCE_ACCELERATION_PLAUSIBLE_M_S2):
                faults |= FAULT_REFERENCE_REJECTED
        self.step = step
        if faults:
            return self._hold_at_null(faults)

        force = p1 * self._cap_area - p2 * self._rod_area
        estimator = self.rate_estimator
        if estimator is not None:
            if self._resume:
                estimator.reset(x1)
            x2 = estimator.update(x1)
        loop = self.inner_loop
        if self._resume:
            self.force_filter.reset(force)
        force_error = self.force_filter.update(force) - self._force_target  # e_f of eq. 20
        impedance = self.impedance
        if self._dcc:
            xd = impedance.update(force_error)
            if loop == "nfitsmc":
                xd, xd_rate, xd_acc = self.prefilter.update(xd)
            else:
                xd_rate, xd_acc = impedance.rate, 0.0
        else:
            xd = reference.stroke_m
            xd_rate = reference.stroke_rate_m_s
            xd_acc = reference.stroke_acceleration_m_s2
            if impedance is not None:
                xd += impedance.update(force_error)
                xd_rate += impedance.rate
            if xd < self._stroke_low:
                xd, xd_rate, xd_acc = self._stroke_low, 0.0, 0.0
            elif xd > self._stroke_high:
                xd, xd_rate, xd_acc = self._stroke_high, 0.0, 0.0

        if loop == "flow_linearized":
            servo = self.servo
            if self._resume:
                servo.reset(force)
                self._resume = False
            current = servo.update(xd, xd_rate, x1, x2, force)
            saturated = servo.saturated
            sliding, disturbance = 0.0, 0.0
        else:
            observer = self.observer
            smc = self.sliding_mode
            measured = x2 if loop == "nfitsmc" else x1  # the velocity-type FDO observes the stroke itself
            error = x1 - xd
            error_rate = x2 - xd_rate
            if self._resume:
                observer.reset(measured)
                smc.reset(error_rate if loop == "nfitsmc" else error)
                self._resume = False
            disturbance = observer.z1
            if loop == "nfitsmc":
                current = smc.update(error, error_rate, xd_acc, disturbance)
            else:
                current = smc.update(error, xd_rate, disturbance)
            saturated = smc.saturated
            sliding = smc.sliding_variable
        if not _isfinite(current):
            # Absurd but finite input (e.g. a stroke rate near 1e308 m/s) can overflow the law: hold the
            # valve at null like for a non-finite input.
            return self._hold_at_null(FAULT_NONFINITE_INPUT)
        if loop != "flow_linearized":
            self.observer.update(measured, current)
        self._report(current, saturated, False, 0, force, force_error, xd, xd_rate, sliding, disturbance)
        return current
