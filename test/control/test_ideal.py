"""The ideal impedance (vehicle_dcc.control.ideal, Plant suspension "ideal", engine.run_ideal).

Truths used here come from outside the code under test: the HPS run (the passive plant the project
already verifies in test_physics_*), statics of a spring with a force offset, and the closed form of
a sampled first-order integral loop.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vehicle_dcc.control.ideal import IdealImpedance, emulated_impedance, impedance_gains
from vehicle_dcc.errors import ConfigError
from vehicle_dcc.model.plant import Plant
from vehicle_dcc.model.scenarios import load_scenario, scenario_from_mapping
from vehicle_dcc.params import builtin_overlay, ideal_actuator_config


def load_config(*paths, **kwargs):
    """Issue 11's subject: the stroke-servo corners on the ideal actuator (config/ideal_actuator.yaml +
    config/stroke_servo_corners.yaml), with ``paths`` on top; the realistic plant's targets are
    test_realistic_targets.py."""
    return ideal_actuator_config(builtin_overlay("stroke_servo_corners"), *paths, **kwargs)

from vehicle_dcc.sim.engine import CONTROLLERS, run_ideal, run_inproc

# The paper's simulation set in N and mm (docs/paper.md §4.1): k_eff 6e5 N/m, b_eff 1.6e4 N s/m, K_I/K_f 0.2/s.
PAPER_GAINS = {"stiffness": 3000.0, "damping": 80.0, "force_gain": 5.0, "force_integral_gain": 1.0,
               "impedance_stroke_unit_m": 1.0e-3}


def _config_with(stiffness_n_m: float, damping_n_s_m: float, integral_gain: float | None = None):
    config = load_config().replace(dcc=PAPER_GAINS)
    kd, bd = impedance_gains(config, stiffness_n_m, damping_n_s_m)
    dcc = {"stiffness": kd, "damping": bd}
    if integral_gain is not None:
        dcc["force_integral_gain"] = integral_gain
    return config.replace(dcc=dcc)


def test_emulated_impedance_of_the_paper_set_is_the_reading_s_n_per_mm_spring_and_damper():
    k, b, ratio = emulated_impedance(load_config().replace(dcc=PAPER_GAINS))
    assert k == pytest.approx(6.0e5) and b == pytest.approx(1.6e4) and ratio == pytest.approx(0.2)
    config = _config_with(1.5e5, 1.2e4)
    assert emulated_impedance(config)[:2] == pytest.approx((1.5e5, 1.2e4))


@pytest.mark.parametrize("name", ["convex10", "bump10"])
def test_ideal_with_the_hps_spring_damper_and_no_integral_reproduces_the_hps_run(name):
    hps_config = load_config()
    config = _config_with(hps_config.passive.spring_stiffness_n_m, hps_config.passive.damping_n_s_m,
                          integral_gain=0.0)
    scenario = load_scenario(name)
    hps = run_inproc(hps_config, scenario, "hps")
    ideal = run_ideal(config, scenario)
    assert ideal.controller == "ideal" and ideal.engine == "inproc" and ideal.steps == hps.steps
    assert set(ideal.metrics) == set(hps.metrics)
    assert set(ideal.record.signals) == set(hps.record.signals)
    for key in ("body_accel_m_s2", "pitch_rad", "stroke_m", "tire_force_n", "actuator_force_n", "wheel_m"):
        a, b = hps.record.signals[key], ideal.record.signals[key]
        scale = max(float(np.max(np.abs(a))), 1e-12)
        assert float(np.max(np.abs(a - b))) <= 1e-9 * scale, key
    assert ideal.metrics["body_accel_ptp"] == pytest.approx(hps.metrics["body_accel_ptp"], rel=1e-9)


def test_ideal_is_not_a_ros_graph_controller():
    assert "ideal" not in CONTROLLERS


@pytest.mark.parametrize("point", [(6.0e5, 1.6e4), (1.5e5, 1.2e4)])
def test_force_integral_restores_every_corner_s_static_load_on_block_l1(point):
    config = _config_with(*point)
    # The integral's time constant is K_f/K_I * (k_eff + k_t)/k_t: 5.4 s at 1.5e5 N/m, 6.6 s at 6e5 (the
    # offset acts through the spring in series with the tire). 10 s leave 0.5-2.3 kN of the imbalance; give
    # it 28 s after the block is in, as test_control_plant does for the DCC.
    scenario = dataclasses.replace(load_scenario("block_l1"), duration_s=30.0)
    target = config.vehicle.corner_static_force_n
    ideal = run_ideal(config, scenario).record.signals["actuator_force_n"][-1]
    hps = run_inproc(config, scenario, "hps").record.signals["actuator_force_n"][-1]
    assert float(np.max(np.abs(hps - target))) > 2000.0   # the hyperstatic chassis, passive: uneven
    assert float(np.max(np.abs(ideal - target))) < 500.0, ideal - target


def test_offset_integral_is_a_rectangle_sum_with_gain_minus_ki_over_kf():
    ideal = IdealImpedance(corners=2, ratio=0.2, period_s=0.004)
    error = np.array([1000.0, -250.0])
    for k in range(1, 11):
        offsets = ideal.update(error)
        np.testing.assert_allclose(ideal.integral, k * error * 0.004, rtol=1e-12)
        np.testing.assert_allclose(offsets, -0.2 * k * error * 0.004, rtol=1e-12)


def test_sampled_integral_loop_decays_geometrically():
    # Loop e[k] = e0 + offset[k-1] (a corner whose force follows the offset one for one):
    # I[k] = I[k-1] + e[k] Ts, offset[k] = -r I[k]  =>  e[k] = e0 (1 - r Ts)^k, exactly.
    r, ts, e0 = 0.5, 0.004, 3000.0
    ideal = IdealImpedance(corners=1, ratio=r, period_s=ts)
    offset = 0.0
    for k in range(2000):
        e = e0 + offset
        assert e == pytest.approx(e0 * (1.0 - r * ts) ** k, rel=1e-9)
        offset = float(ideal.update(np.array([e]))[0])


def test_ideal_plant_applies_the_offset_unsaturated_through_the_emulated_spring():
    config = _config_with(1.5e5, 1.2e4)
    k, b, _ = emulated_impedance(config)
    flat = scenario_from_mapping({"speed_m_s": 0.0, "duration_s": 20.0, "road": {"components": []}},
                                 default_name="flat", where="test")
    plant = Plant(config, flat, suspension="ideal")
    offset = 2.0e3   # N: 200 000 times the rated current, which an active plant would clip
    offsets = np.full(plant.corners, offset)
    plant.advance(offsets)
    np.testing.assert_array_equal(plant.currents_a, offsets)
    _, _, stroke, rate = plant.sensor_lists()
    force = plant.log_row()["actuator_force_n"]
    expected = config.vehicle.corner_static_force_n - k * np.array(stroke) - b * np.array(rate) + offset
    np.testing.assert_allclose(force, expected, rtol=1e-12)
    while not plant.finished:
        plant.advance(offsets)
    # Statics: equal offsets lift the body until every spring balances its offset, k x = offset,
    # with every wheel back at its static load (tires undeflected).
    np.testing.assert_allclose(plant.sensor_lists()[2], offset / k, rtol=1e-6)
    assert float(np.max(np.abs(plant.state[plant.layout.wheel]))) < 1e-8


def test_ideal_needs_a_force_gain():
    config = load_config().replace(dcc={"force_gain": 0.0})
    with pytest.raises(ConfigError, match="force_gain"):
        emulated_impedance(config)
    with pytest.raises(ConfigError, match="K_I/K_f"):
        IdealImpedance(corners=1, ratio=math.nan, period_s=0.004)
