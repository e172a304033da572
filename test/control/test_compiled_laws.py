"""The compiled corner laws and the compiled step loop against straightforward Python references.

Each reference is the law written out plainly in Python (the form the laws had before they were
compiled). On random inputs (random gains, saturating and non-finite samples, repeated steps, lost and
absurd references, clamped set-points) the compiled kernels must give the same floats, compared with
``==``: the kernels run without fastmath and keep the operation order, so any difference is a bug.
The compiled in-process loop must give the Python loop's record bit for bit.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vehicle_dcc.control import CornerController, MpidController
from vehicle_dcc.control.force_loop import StrokeRateEstimator, oil_column_stiffness_n_m
from vehicle_dcc.control.impedance import stroke_limits_m
from vehicle_dcc.control.prefilter import CriticallyDampedPrefilter, FirstOrderLowPass
from vehicle_dcc.control.servo import FlowLinearizedServo
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.signals import (FAULT_NONFINITE_INPUT, FAULT_REFERENCE_LOST, FAULT_REFERENCE_REJECTED,
                                 FAULT_STALE_INPUT, ImuSample, StrokeReferenceSample, pitch_roll_from_quaternion,
                                 quaternion_from_pitch_roll)
from vehicle_dcc.sim.engine import run_inproc


class ReferenceNotch:
    """The force notch in plain Python: matched pole-zero, zeros on the unit circle at w, DC gain 1."""

    def __init__(self, omega, zeta, period):
        wt = omega * period
        self.b1, self.b2 = -2.0 * math.cos(wt), 1.0
        if zeta < 1.0:
            r = math.exp(-zeta * wt)
            self.a1, self.a2 = -2.0 * r * math.cos(wt * math.sqrt(1.0 - zeta * zeta)), r * r
        else:
            root = math.sqrt(zeta * zeta - 1.0)
            p1, p2 = math.exp(-(zeta - root) * wt), math.exp(-(zeta + root) * wt)
            self.a1, self.a2 = -(p1 + p2), p1 * p2
        self.g = (1.0 + self.a1 + self.a2) / (1.0 + self.b1 + self.b2)
        self.x1 = self.x2 = self.y1 = self.y2 = 0.0

    def reset(self, value):
        self.x1 = self.x2 = self.y1 = self.y2 = value

    def update(self, x):
        y = self.g * (x + self.b1 * self.x1 + self.b2 * self.x2) - self.a1 * self.y1 - self.a2 * self.y2
        self.x2, self.x1, self.y2, self.y1 = self.x1, x, self.y1, y
        return y


class ReferenceValveGain:
    """The valve flow-gain estimate in plain Python (control/force_loop.ValveGainEstimator's docstring):
    the chambers' measured flow against the datasheet valve's for the commands sent, band-passed, their
    least-squares ratio followed, bounded, frozen without excitation."""

    def __init__(self, config):
        fl, a = config.force_loop, config.actuator
        self.period = period = config.simulation.control_period_s
        lo, hi = fl.adaptation_band_rad_s
        self.low, self.high = fl.adaptation_gain_bounds
        self.kq, self.ps, self.pr = a.flow_gain_m3_s_a_sqrt_pa, a.supply_pressure_pa, a.return_pressure_pa
        self.a1, self.a2 = a.cap_area_m2, a.rod_area_m2
        self.area, self.beta = a.cap_area_m2 + a.rod_area_m2, a.bulk_modulus_pa
        self.v01, self.v02 = a.cap_volume_m3, a.rod_volume_m3
        self.hi, self.lo = math.exp(-hi * period), math.exp(-lo * period)
        self.mem = math.exp(-period / fl.adaptation_forgetting_s)
        self.track = 1.0 - math.exp(-period / fl.valve_gain_adaptation_s)
        self.threshold = fl.adaptation_excitation_m ** 2
        tau = {"first_order": a.spool_time_constant_s,
               "second_order": 2.0 * a.spool_damping_ratio / (2.0 * math.pi * a.spool_natural_frequency_hz)
               }.get(a.spool_model, 0.0)
        self.spool = math.exp(-period / tau) if tau > 0.0 else 0.0
        self.queue = [0.0] * fl.adaptation_model_delay_samples
        self.opening = 0.0
        self.w = self.phi = self.y = self.y_hi = self.y_lo = self.r = self.p = 0.0
        self.x = self.p1 = self.p2 = 0.0
        self.gain = 1.0
        self.restart = True

    def update(self, p1, p2, x):
        if self.restart:
            self.x, self.p1, self.p2 = x, p1, p2
            self.y = self.y_hi = self.y_lo = self.w = self.phi = 0.0
            self.restart = False
        v1, v2 = self.v01 + self.a1 * x, self.v02 - self.a2 * x
        self.y += (x - self.x) + (v1 * (p1 - self.p1) - v2 * (p2 - self.p2)) / (self.beta * self.area)
        self.x, self.p1, self.p2 = x, p1, p2
        self.y_hi = self.y + self.hi * (self.y_hi - self.y)
        self.y_lo = self.y_hi + self.lo * (self.y_lo - self.y_hi)
        z = self.y_hi - self.y_lo
        u = self.opening
        if u >= 0.0:
            edges = math.sqrt(max(self.ps - p1, 0.0)) + math.sqrt(max(p2 - self.pr, 0.0))
        else:
            edges = math.sqrt(max(p1 - self.pr, 0.0)) + math.sqrt(max(self.ps - p2, 0.0))
        q = self.kq * u * edges / self.area
        self.w = q + self.hi * (self.w - q)
        self.phi = self.lo * (self.phi + self.period * self.w)
        self.r = self.mem * self.r + (1.0 - self.mem) * z * self.phi
        self.p = self.mem * self.p + (1.0 - self.mem) * self.phi * self.phi
        if self.p > self.threshold:
            target = min(max(self.r / self.p, self.low), self.high)
            self.gain += self.track * (target - self.gain)
        return self.gain

    def command(self, current):
        if self.queue:
            self.queue.append(current)
            current = self.queue.pop(0)
        self.opening = current + self.spool * (self.opening - current)


class ReferenceCorner:
    """CornerController.update_values of a velocity-compensated corner, in plain Python."""

    def __init__(self, config, mode):
        fl, a = config.force_loop, config.actuator
        period = config.simulation.control_period_s
        self.dcc = mode == "dcc"
        if self.dcc:
            self.k, self.b = fl.stiffness_n_m, fl.damping_n_s_m
            crossover, self.alpha, self.ri = fl.crossover_rad_s, fl.rate_feedforward, fl.integral_rate_1_s
        else:
            self.k, self.b = config.servo.compliance_stiffness_n_m, config.servo.compliance_damping_n_s_m
            crossover, self.alpha, self.ri = fl.servo_crossover_rad_s, fl.servo_rate_feedforward, 0.0
        self.target = config.dcc.force_target_n
        self.gain = crossover / oil_column_stiffness_n_m(config)
        self.period = period
        self.tau, self.ratio = fl.lead_time_s, fl.lead_ratio
        if self.tau > 0.0:
            zero, pole = math.exp(-period / self.tau), math.exp(-self.ratio * period / self.tau)
            g = (1.0 - pole) / (1.0 - zero)
            self.lead = (pole, g, -g * zero)
        span = max(abs(a.stroke_min_m), abs(a.stroke_max_m))
        self.ilimit = self.k * span / self.ri if self.ri > 0.0 else 0.0
        self.limit = a.rated_current_a
        self.flow = FlowLinearizedServo(config)
        self.rate = StrokeRateEstimator(fl.rate_filter_rad_s, period)
        self.filter = FirstOrderLowPass(fl.force_filter_rad_s, period)
        self.notch = (ReferenceNotch(fl.notch_frequency_rad_s, fl.notch_damping, period)
                      if fl.notch_frequency_rad_s > 0.0 else None)
        self.valve = ReferenceValveGain(config) if fl.valve_gain_adaptation_s > 0.0 else None
        self.areas = (a.cap_area_m2, a.rod_area_m2)
        self.pb = 4.0 * a.supply_pressure_pa
        self.xb = 4.0 * max(abs(a.stroke_min_m), abs(a.stroke_max_m))
        self.low, self.high = stroke_limits_m(config)
        self.integral = 0.0
        self.last_sign = 0
        self.fresh = True
        self.lead_in = self.lead_out = 0.0
        self.last_step = None
        self.resume = True
        self.out = dict(current=0.0, saturated=False, fallback=False, faults=0, force=0.0, error=0.0,
                        implied=0.0, xr_rate=0.0, demand=0.0)

    def _law(self, force, stroke, xr, xr_rate, p1, p2):
        v_hat = self.rate.update(stroke)
        filtered = self.filter.update(self.notch.update(force) if self.notch is not None else force)
        if self.ri > 0.0:
            dev = force - self.target
            if not ((dev > 0.0 and self.last_sign < 0) or (dev < 0.0 and self.last_sign > 0)):
                self.integral = min(max(self.integral + dev * self.period, -self.ilimit), self.ilimit)
        demand = self.target - self.k * (stroke - xr) - self.b * (v_hat - xr_rate) - self.ri * self.integral
        error = demand - filtered
        shaped = error
        if self.tau > 0.0:
            if self.fresh:
                self.lead_in = self.lead_out = error
                self.fresh = False
            a, b0, b1 = self.lead
            shaped = a * self.lead_out + b0 * error + b1 * self.lead_in
            self.lead_in, self.lead_out = error, shaped
        v = self.alpha * v_hat + self.gain * shaped
        u = v / self.flow.rate_gain(force, v >= 0.0)
        if self.valve is not None:
            u /= self.valve.update(p1, p2, stroke)
        self.last_sign = 1 if u > self.limit else (-1 if u < -self.limit else 0)
        u = min(max(u, -self.limit), self.limit)
        if self.valve is not None and math.isfinite(u):
            self.valve.command(u)
        implied = stroke + error / self.k if self.k > 0.0 else stroke
        return u, error, demand, implied

    def _null(self, faults):
        self.resume = True
        self.out.update(current=0.0, saturated=False, fallback=True, faults=faults)
        return 0.0

    def update(self, step, p1, p2, x1, x2, ref):
        faults = 0
        if self.last_step is not None and step <= self.last_step:
            faults |= FAULT_STALE_INPUT
        else:
            self.last_step = step
        pb, xb, vb = self.pb, self.xb, 20.0
        if not all(-bound <= value <= bound for value, bound in ((p1, pb), (p2, pb), (x1, xb), (x2, vb))):
            faults |= FAULT_NONFINITE_INPUT
        if not self.dcc:
            if ref is None:
                faults |= FAULT_REFERENCE_LOST
            elif not (abs(ref.stroke_m) <= xb and abs(ref.stroke_rate_m_s) <= vb
                      and abs(ref.stroke_acceleration_m_s2) <= 1.0e4):
                faults |= FAULT_REFERENCE_REJECTED
        if faults:
            return self._null(faults)
        force = p1 * self.areas[0] - p2 * self.areas[1]
        xr, xr_rate = (0.0, 0.0) if self.dcc else (ref.stroke_m, ref.stroke_rate_m_s)
        if not self.dcc and xr < self.low:
            xr, xr_rate = self.low, 0.0
        elif not self.dcc and xr > self.high:
            xr, xr_rate = self.high, 0.0
        if self.resume:
            self.rate.reset(x1)
            self.filter.reset(force)
            if self.notch is not None:
                self.notch.reset(force)
            if self.valve is not None:
                self.valve.restart = True
            self.fresh, self.last_sign, self.resume = True, 0, False
        u, error, demand, implied = self._law(force, x1, xr, xr_rate, p1, p2)
        if not math.isfinite(u):
            return self._null(FAULT_NONFINITE_INPUT)
        self.out.update(current=u, saturated=self.last_sign != 0, fallback=False, faults=0, force=force, error=error,
                        implied=implied, xr_rate=xr_rate, demand=demand)
        return u


def _configs():
    base = load_config()
    rng = np.random.default_rng(5)
    out = [("dcc", base), ("servo", base)]
    for i in range(8):
        fl = {"lead_time_s": float(rng.choice([0.0, rng.uniform(0.002, 0.01)])),
              "lead_ratio": float(rng.uniform(1.5, 4.0)),
              "force_filter_rad_s": float(rng.choice([0.0, rng.uniform(20.0, 400.0)])),
              "rate_filter_rad_s": float(rng.uniform(0.0, 2000.0)),
              "integral_rate_1_s": float(rng.choice([0.0, rng.uniform(0.1, 20.0)])),
              "crossover_rad_s": float(rng.uniform(40.0, 200.0)),
              "servo_crossover_rad_s": float(rng.uniform(40.0, 200.0)),
              # the force notch (off, under and over critical damping) and the valve-gain estimate
              "notch_frequency_rad_s": float(rng.choice([0.0, rng.uniform(100.0, 300.0)])),
              "notch_damping": float(rng.choice([rng.uniform(0.1, 0.9), rng.uniform(1.1, 3.0)])),
              "valve_gain_adaptation_s": float(0.0 if i == 7 else rng.uniform(0.01, 1.0)),
              "adaptation_band_rad_s": [float(rng.uniform(0.5, 5.0)), float(rng.uniform(10.0, 60.0))],
              "adaptation_forgetting_s": float(rng.uniform(0.1, 2.0)),
              "adaptation_excitation_m": float(rng.choice([0.0, 1.0e-5, 1.5e-4])),
              "adaptation_gain_bounds": [float(rng.uniform(0.3, 1.0)), float(rng.uniform(1.0, 4.0))],
              "adaptation_model_delay_samples": int(rng.integers(0, 4))}
        actuator = {"spool_model": ("none", "first_order", "second_order")[i % 3]}
        out.append(("dcc" if i % 2 == 0 else "servo", base.replace(force_loop=fl, actuator=actuator)))
    return out


@pytest.mark.parametrize("case", range(len(_configs())))
def test_compiled_corner_equals_the_reference_on_random_inputs(case):
    mode, config = _configs()[case]
    rng = np.random.default_rng(100 + case)
    law, ref = CornerController("l1", config, mode), ReferenceCorner(config, mode)
    a = config.actuator
    p2 = 10.0e6
    seen, estimates = set(), set()
    step = 0
    for k in range(3000):
        force = config.dcc.force_target_n + rng.normal(0.0, 8000.0) * (20.0 if k % 97 < 6 else 1.0)
        p1 = (force + p2 * a.rod_area_m2) / a.cap_area_m2
        x = 0.02 * math.sin(0.01 * k) + rng.normal(0.0, 2e-4)
        roll = rng.random()
        step = step if roll < 0.01 else step + 1          # a repeated (stale) step now and then
        if roll > 0.995:
            p1 = math.nan
        elif roll > 0.99:
            x = 1.0                                        # beyond any plausible stroke
        reference = None
        if mode == "servo":
            r = rng.random()
            if r < 0.01:
                reference = None                           # lost
            elif r < 0.02:
                reference = StrokeReferenceSample(step, 0.0, 1.0e6, 0.0)   # absurd rate: rejected
            else:
                xr = rng.normal(0.0, 0.05) * (4.0 if r > 0.95 else 1.0)   # beyond the limits now and then: clamped
                reference = StrokeReferenceSample(step, xr, rng.normal(0.0, 0.05), rng.normal(0.0, 1.0))
        got = law.update_values(step, p1, p2, x, 0.0, reference)
        want = ref.update(step, p1, p2, x, 0.0, reference)
        o = ref.out
        assert (got, law.current_a, law.saturated, law.fallback, law.faults) == \
            (want, o["current"], o["saturated"], o["fallback"], o["faults"]), f"step {k}"
        assert (law.actuator_force_n, law.force_error_n, law.stroke_reference_m, law.stroke_reference_rate_m_s,
                law.disturbance_estimate) == (o["force"], o["error"], o["implied"], o["xr_rate"], o["demand"]), k
        if ref.valve is not None:
            assert law.force_loop.valve_gain_estimate == ref.valve.gain, f"step {k}"
            estimates.add(ref.valve.gain)
        seen.add((law.fallback, law.saturated, law.faults))
    assert (False, True, 0) in seen and (True, False, FAULT_NONFINITE_INPUT) in seen   # saturated and faulted
    assert any(f & FAULT_STALE_INPUT for _, _, f in seen)
    if ref.valve is not None:
        assert len(estimates) > 100   # the estimate moved (the comparison covers its fit, not a frozen 1.0)


class ReferenceMpid:
    def __init__(self, config):
        m, g = config.mpid, config.vehicle.geometry
        self.gains = (m.kp_pitch, m.ki_pitch, m.kp_roll, m.ki_roll)
        self.x, self.y = list(g.x_m), list(g.y_m)
        self.low, self.high = stroke_limits_m(config)
        period = config.simulation.control_period_s
        self.filters = [CriticallyDampedPrefilter(config.dcc.reference_filter_rad_s, period) for _ in self.x]
        self.sums = [0.0, 0.0]
        self.targets = [0.0] * len(self.x)
        self.last = None
        self.faults = 0

    def update(self, imu):
        faults = FAULT_STALE_INPUT if self.last is not None and imu.step <= self.last else 0
        if not faults:
            self.last = imu.step
        if not all(math.isfinite(c) for c in imu.orientation_xyzw):
            faults |= FAULT_NONFINITE_INPUT
        self.faults = faults
        if not faults:
            pitch, roll = pitch_roll_from_quaternion(imu.orientation_xyzw)
            kp_p, ki_p, kp_r, ki_r = self.gains
            ps, rs = self.sums[0] - pitch, self.sums[1] - roll
            up, ur = kp_p * -pitch + ki_p * ps, kp_r * -roll + ki_r * rs
            raw = [x * up + y * ur for x, y in zip(self.x, self.y)]
            self.targets = [min(max(t, self.low), self.high) for t in raw]
            if all(self.low <= t <= self.high for t in raw):
                self.sums = [ps, rs]
        return [StrokeReferenceSample(imu.step, *f.update(t)) for f, t in zip(self.filters, self.targets)]


def test_compiled_mpid_equals_the_reference_on_random_attitudes():
    config = load_config().replace(mpid={"ki_pitch": 0.05, "ki_roll": 0.05})
    rng = np.random.default_rng(9)
    law, ref = MpidController(config), ReferenceMpid(config)
    step, clamped = 0, 0
    for k in range(3000):
        step = step if rng.random() < 0.01 else step + 1
        pitch, roll = rng.normal(0.0, 0.01) * (30.0 if k % 200 < 5 else 1.0), rng.normal(0.0, 0.01)
        q = quaternion_from_pitch_roll(pitch, roll)
        if rng.random() < 0.01:
            q = (math.nan, q[1], q[2], q[3])
        imu = ImuSample(step, q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        assert law.update(imu) == ref.update(imu), f"step {k}"
        assert (law.pitch_sum, law.roll_sum, law.faults) == (ref.sums[0], ref.sums[1], ref.faults)
        clamped += any(t in (ref.low, ref.high) for t in ref.targets)
    assert clamped > 0


def _short(name, seconds):
    return dataclasses.replace(load_scenario(name), duration_s=seconds)


@pytest.mark.parametrize("controller", ["hps", "dcc", "mpid"])
@pytest.mark.parametrize("variant", ["shipped", "delay2_latency2", "ideal_sensors_no_delay", "six_axles"])
def test_the_compiled_loop_records_what_the_python_loop_records(controller, variant):
    """run_inproc's compiled loop and its Python loop (compiled_loop=False), the same record bit for bit;
    5 s crosses a block of sensor draws and a block of the compiled loop."""
    from vehicle_dcc.params import builtin_overlay  # noqa: PLC0415

    config = load_config(builtin_overlay("vehicle_dcc_6axle")) if variant == "six_axles" else load_config()
    if variant == "delay2_latency2":
        config = config.replace(simulation={"command_delay_samples": 2}, mpid={"reference_latency_steps": 2})
    elif variant == "ideal_sensors_no_delay":
        config = config.replace(simulation={"command_delay_samples": 0},
                                sensors={"pressure_noise_pa": 0.0, "pressure_adc_bits": 0, "stroke_noise_m": 0.0,
                                         "stroke_adc_bits": 0, "stroke_rate_output": True,
                                         "imu_accel_noise_density": 0.0, "imu_gyro_noise_density": 0.0,
                                         "imu_attitude_error_rad": 0.0})
    scenario = _short("bump10", 5.0)
    fast = run_inproc(config, scenario, controller).record
    slow = run_inproc(config, scenario, controller, compiled_loop=False).record
    assert set(fast.signals) == set(slow.signals)
    for key in fast.signals:
        assert fast.signals[key].dtype == slow.signals[key].dtype, key
        assert fast.signals[key].tobytes() == slow.signals[key].tobytes(), key
    assert controller == "hps" or np.any(fast.signals["current_a"] != 0.0)


def test_the_compiled_loops_cache_key_follows_the_kernels_it_inlines(monkeypatch):
    """numba keys a cached kernel on its own file; run_block inlines the corner law of another module, so
    vehicle_dcc.kernel_cache adds a digest of every kernel it reaches (and of the numbers they read): a
    changed index in control/force_loop.py, two modules away, must change run_block's key."""
    from vehicle_dcc.control import force_loop
    from vehicle_dcc.kernel_cache import callee_digest
    from vehicle_dcc.sim.compiled_loop import run_block

    before = callee_digest(run_block)
    assert callee_digest(run_block) == before
    monkeypatch.setattr(force_loop, "FLP_EST", force_loop.FLP_EST + 1)
    assert callee_digest(run_block) != before
    monkeypatch.undo()
    assert callee_digest(run_block) == before
    assert run_block._cache._index_key.__name__ == "index_key"   # the digest is in the key numba looks up
