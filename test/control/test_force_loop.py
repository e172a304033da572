"""The velocity-compensated corner (control/force_loop.py) and the stroke-rate estimator every corner uses
without a rate output: analytic filter responses, the law's static point, its bumpless restart, and whole
runs on the realistic plant (the shipped config/vehicle_dcc.yaml) at 4, 2 and 1 ms."""
from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_dcc.control import CornerController
from vehicle_dcc.control.force_loop import StrokeRateEstimator, scale_force_loop_gain
from vehicle_dcc.errors import ConfigError
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.sim.engine import run_inproc
from vehicle_dcc.sim.metrics import limit_cycle_metrics

VC = {"dcc_corner_loop": "velocity_compensated"}
HF_LIMIT = 0.03   # valve current r.m.s. above 20 Hz, fraction of rated: the stroke servo's limit cycle is 0.8


def _realistic(**sections):
    config = load_config()
    assert not config.sensors.stroke_rate_output and config.actuator.spool_model != "none"
    assert config.simulation.command_delay_samples >= 1  # the plant the old corner limit-cycles on
    return config.replace(**sections) if sections else config


def test_estimator_ramp_is_the_continuous_filter_at_the_samples():
    """A ramp r t from rest: backward difference r from the second sample, low-passed exactly, so
    v_hat[k] = r (1 - exp(-w k T)), the continuous first-order response, to rounding."""
    period, omega, rate = 0.004, 553.0, 0.037
    est = StrokeRateEstimator(omega, period)
    est.reset(0.0)
    for k in range(1, 40):
        assert est.update(rate * k * period) == pytest.approx(rate * (1.0 - math.exp(-omega * k * period)),
                                                            rel=1e-12, abs=1e-15)


def test_estimator_step_is_one_period_rate_pulse_and_reset_is_bumpless():
    """A stroke step h at sample 1 is a rate pulse h/T over one period: (1 - E) E^(k-1) h / T after it;
    a reset at a new stroke gives rate 0 on the next sample at that stroke, however far it jumped."""
    period, omega, h = 0.002, 200.0, 1.0e-3
    decay = math.exp(-omega * period)
    est = StrokeRateEstimator(omega, period)
    assert est.update(0.0) == 0.0  # the first sample only initialises
    for k in range(1, 20):
        assert est.update(h) == pytest.approx((1.0 - decay) * decay ** (k - 1) * h / period, rel=1e-12)
    est.reset(0.05)
    assert est.update(0.05) == 0.0


def _pressures(config, force_n, rod_pa=2.0e6):
    a = config.actuator
    return (force_n + rod_pa * a.rod_area_m2) / a.cap_area_m2, rod_pa


@pytest.mark.parametrize("stroke_m", [0.0, 0.005])
def test_static_point_gives_zero_current(stroke_m):
    """At rest on the realised spring (F = m_s g - k x, x constant, no integral) the law commands
    exactly nothing, step after step: u = 0, force error 0, F_d = F."""
    config = _realistic(force_loop={**VC, "integral_rate_1_s": 0.0})
    k = config.force_loop.stiffness_n_m
    force = config.dcc.force_target_n - k * stroke_m
    p1, p2 = _pressures(config, force)
    law = CornerController("l1", config, "dcc")
    for step in range(50):
        current = law.update_values(step, p1, p2, stroke_m, 0.0)
        assert abs(current) < 1e-15 and not law.saturated and not law.fallback
        assert abs(law.force_error_n) < 1e-6
        assert law.disturbance_estimate == pytest.approx(force, abs=1e-6)


def test_force_integral_returns_the_corner_to_its_static_load():
    """With r_I > 0 a corner at rest carrying 1 kN too much keeps retracting (u < 0, growing) until
    the load is back: the integral term, not just the spring."""
    config = _realistic(force_loop=VC)
    p1, p2 = _pressures(config, config.dcc.force_target_n + 1000.0)
    law = CornerController("l1", config, "dcc")
    first = law.update_values(0, p1, p2, 0.0, 0.0)
    for step in range(1, 500):
        last = law.update_values(step, p1, p2, 0.0, 0.0)
    assert first < 0.0 and last < first


def test_resume_after_a_fallback_is_bumpless():
    """A rejected sample holds the valve at null; the next good one restarts the rate estimate from its
    own stroke, so a stroke that moved 10 mm during the gap gives no rate spike (no saturation)."""
    config = _realistic(force_loop=VC)
    p1, p2 = _pressures(config, config.dcc.force_target_n)
    law = CornerController("l1", config, "dcc")
    for step in range(20):
        law.update_values(step, p1, p2, 0.0, 0.0)
    assert law.update_values(20, math.nan, p2, 0.0, 0.0) == 0.0 and law.fallback
    k = config.force_loop.stiffness_n_m
    p1b, p2b = _pressures(config, config.dcc.force_target_n - k * 0.01)
    current = law.update_values(21, p1b, p2b, 0.01, 0.0)
    assert not law.fallback and not law.saturated
    assert law.force_loop.rate_estimate_m_s == 0.0
    assert abs(current) < 0.05 * config.actuator.rated_current_a


def test_without_a_rate_output_the_stroke_servo_ignores_the_message_rate():
    """sensors.stroke_rate_output false: the old stroke servo's x2 comes from the corner's own stroke
    samples, so what the rate field holds does not change the command."""
    config = _realistic(force_loop={"dcc_corner_loop": "stroke_servo"})
    p1, p2 = _pressures(config, config.dcc.force_target_n + 500.0)
    a, b = CornerController("l1", config, "dcc"), CornerController("l1", config, "dcc")
    for step in range(30):
        x = 0.001 * math.sin(0.3 * step)
        assert a.update_values(step, p1, p2, x, 0.0) == b.update_values(step, p1, p2, x, 0.4)


def test_scale_force_loop_gain_scales_the_selected_loop():
    base = load_config()
    vc = scale_force_loop_gain(base.replace(force_loop=VC), 1.5)
    assert vc.force_loop.crossover_rad_s == pytest.approx(1.5 * base.force_loop.crossover_rad_s)
    assert vc.dcc == base.dcc
    old = scale_force_loop_gain(base.replace(force_loop={"dcc_corner_loop": "stroke_servo"}), 2.0)
    assert old.dcc.force_gain == pytest.approx(2.0 * base.dcc.force_gain)
    assert old.dcc.force_integral_gain == pytest.approx(2.0 * base.dcc.force_integral_gain)
    assert old.force_loop.crossover_rad_s == base.force_loop.crossover_rad_s
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ConfigError, match="gain factor"):
            scale_force_loop_gain(base, bad)


def _run(config, controller="dcc", scenario="convex10"):
    result = run_inproc(config, load_scenario(scenario), controller)
    hf = limit_cycle_metrics(result.record, config.actuator.rated_current_a)["valve_current_hf_rms_fraction"]
    return result.metrics, hf


@pytest.fixture(scope="module")
def hps_convex10():
    return _run(load_config(), "hps")[0]


def test_velocity_compensated_dcc_has_no_limit_cycle_on_the_realistic_plant(hps_convex10):
    """convex10 on the shipped plant (5 ms spool, one sample of delay, noise, 12-bit ADC, friction, no
    rate output): the velocity-compensated DCC keeps the valve current above 20 Hz small and rides
    better than the HPS; the stroke-servo corner on the same plant limit-cycles (the contrast that
    shows the detector works)."""
    metrics, hf = _run(_realistic(force_loop=VC))
    assert hf < HF_LIMIT, f"valve current above 20 Hz: {hf:.3f} of rated"
    assert metrics["body_accel_rms"] < 0.8 * hps_convex10["body_accel_rms"]
    assert metrics["body_accel_ptp"] < hps_convex10["body_accel_ptp"]
    assert metrics["saturation_fraction"] < 0.01 and metrics["fallback_steps"] == 0
    _, hf_old = _run(_realistic(force_loop={"dcc_corner_loop": "stroke_servo"}))
    assert hf_old > 10 * HF_LIMIT


def test_velocity_compensated_mpid_corners_are_stable_on_the_realistic_plant():
    metrics, hf = _run(_realistic(force_loop={"servo_corner_loop": "velocity_compensated"}), "mpid")
    assert hf < HF_LIMIT and metrics["saturation_fraction"] < 0.01


@pytest.mark.parametrize("period_s", [0.001, 0.002])
def test_velocity_compensated_dcc_is_stable_at_shorter_periods(period_s):
    """The same law at 1 and 2 ms (the RK4 step kept at or under 0.4 ms): no limit cycle, better than HPS."""
    substeps = math.ceil(period_s / 0.4e-3 - 1e-9)
    config = _realistic(force_loop=VC, simulation={"control_period_s": period_s, "substeps": substeps})
    metrics, hf = _run(config)
    hps, _ = _run(config, "hps")
    assert hf < HF_LIMIT, f"{period_s} s: valve current above 20 Hz {hf:.3f} of rated"
    assert metrics["body_accel_rms"] < 0.8 * hps["body_accel_rms"]
    assert np.isfinite(metrics["body_accel_ptp"]) and metrics["saturation_fraction"] < 0.01
