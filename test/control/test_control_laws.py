"""Unit tests of the control laws against closed-form truths (no plant involved)."""
from __future__ import annotations

import math

import pytest

from vehicle_dcc.control._math import sig_power
from vehicle_dcc.control.impedance import GeneralizedImpedanceRule, stroke_limits_m
from vehicle_dcc.control.observer import FiniteTimeDisturbanceObserver
from vehicle_dcc.control.prefilter import CriticallyDampedPrefilter
from vehicle_dcc.control.smc import TerminalSlidingModeLaw
from vehicle_dcc.params import load_config

CFG = load_config()
TS = CFG.simulation.control_period_s


def test_sig_power_is_odd_finite_and_zero_at_zero():
    assert sig_power(0.0, 0.5) == 0.0
    assert sig_power(-4.0, 0.5) == pytest.approx(-2.0)
    assert sig_power(8.0, 2.0 / 3.0) == pytest.approx(4.0)
    assert math.isfinite(sig_power(-1e-300, 2.0 / 3.0))


def test_prefilter_matches_the_analytic_critically_damped_step_response():
    w = 30.0
    f = CriticallyDampedPrefilter(w, TS)
    for k in range(100):
        x, v, a = f.update(1.0)
        t = k * TS
        # x(t) = 1 - (1 + w t) e^{-w t}, x' = w^2 t e^{-w t}: the textbook zeta = 1 step response
        assert x == pytest.approx(1.0 - (1.0 + w * t) * math.exp(-w * t), abs=1e-12)
        assert v == pytest.approx(w * w * t * math.exp(-w * t), abs=1e-9)
        assert a == pytest.approx(w * w * (1.0 - w * t) * math.exp(-w * t), abs=1e-6)
        assert x <= 1.0 + 1e-12  # critically damped: no overshoot


def test_impedance_rule_retracts_on_a_force_rise_and_settles_at_the_static_spring():
    cfg = CFG.replace(dcc={"force_integral_gain": 0.0})
    rule = GeneralizedImpedanceRule(cfg)
    error = 1000.0  # N more than the target
    tau = cfg.dcc.damping / cfg.dcc.stiffness
    xs = [rule.update(error) for _ in range(int(round(30.0 * tau / TS)))]  # 30 time constants: e^-30 ~ 1e-13
    assert xs[0] < 0.0, "a force rise must retract the actuator (minus signs of eq. 4)"
    kd, kf, unit = cfg.dcc.stiffness, cfg.dcc.force_gain, cfg.dcc.impedance_stroke_unit_m
    # B_d x' + K_d x = -K_f e: x -> -K_f e / K_d (in the impedance unit), first order with tau = B_d / K_d
    assert xs[-1] == pytest.approx(-kf * error / kd * unit, rel=1e-9)
    k = 10
    expected = -kf * error / kd * unit * (1.0 - math.exp(-(k + 1) * TS / tau))
    assert xs[k] == pytest.approx(expected, rel=1e-9)


def test_impedance_integral_removes_a_steady_force_error_direction_and_clamps_at_the_stroke_limit():
    rule = GeneralizedImpedanceRule(CFG)
    low, high = stroke_limits_m(CFG)
    xs = [rule.update(50000.0) for _ in range(5000)]
    assert min(xs) >= low and xs[-1] == pytest.approx(low)
    frozen = rule.integral
    rule.update(50000.0)
    assert rule.integral == frozen, "anti-windup: no integration deeper into the limit"
    x = rule.update(-50000.0)
    assert rule.integral < frozen and x >= low


def test_observer_converges_on_a_known_disturbance():
    """x2' = f + b0 u with f = 2 sin(2t) (|f''| <= 8 < L): z1 must track f (Levant, docs/paper.md §4.4)."""
    dcc = CFG.dcc
    b0 = 5000.0
    obs = FiniteTimeDisturbanceObserver(dcc.observer_gains, dcc.observer_lipschitz, b0, TS)
    obs.reset(0.0)
    x2 = 0.0
    errors = []
    for k in range(2000):
        t = k * TS
        u = 1e-4 * math.sin(5.0 * t)
        f = 2.0 * math.sin(2.0 * t)
        obs.update(x2, u)
        # exact integral of x2' = f + b0 u over one period
        x2 += (-math.cos(2.0 * (t + TS)) + math.cos(2.0 * t)) + b0 * 1e-4 * (
            -math.cos(5.0 * (t + TS)) + math.cos(5.0 * t)) / 5.0
        if t > 3.0:
            errors.append(abs(obs.z1 - 2.0 * math.sin(2.0 * (t + TS))))
    assert max(errors) < 0.1, f"FDO error {max(errors):.3f} on a 2.0 amplitude disturbance"


def test_sliding_law_starts_on_the_surface_saturates_and_freezes_its_integral():
    smc = TerminalSlidingModeLaw(CFG)
    u = smc.update(0.0, 0.3, 0.0, 0.0)
    assert smc.sliding_variable == 0.0, "integral initialised to -e'(0) so s(0) = 0"
    assert abs(u) <= CFG.actuator.rated_current_a
    big = smc.update(0.5, 0.0, 0.0, 0.0)  # huge error: saturates
    assert big == -CFG.actuator.rated_current_a and smc.saturated
    before = smc.integral
    smc.update(0.5, 0.0, 0.0, 0.0)
    assert smc.integral == before, "integral frozen while saturated"


def test_sliding_law_uses_a_boundary_layer_not_a_sign():
    cfg = CFG.replace(dcc={"smc_k1": 0.0, "smc_sigma1": 1e-9, "smc_sigma2": 1e-9})
    phi = cfg.dcc.smc_boundary_layer
    currents = []
    for s in (-2 * phi, -phi / 2, 0.0, phi / 2, 2 * phi):
        smc = TerminalSlidingModeLaw(cfg)
        smc.reset(0.0)
        smc.integral = s
        currents.append(smc.update(0.0, 0.0, 0.0, 0.0))
    k2, b0 = cfg.dcc.smc_k2, cfg.dcc.smc_b0
    assert currents == pytest.approx([k2 / b0, k2 / b0 / 2, 0.0, -k2 / b0 / 2, -k2 / b0], abs=1e-12)
