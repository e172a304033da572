"""The plant's hardware imperfections, each switch on its own, against independent expectations.

Spool dynamics against the analytic first- and second-order step responses, the spool's travel limit,
cylinder friction, the sensor models (seeded determinism, noise statistics, ADC counts, no rate output,
IMU drift), the hydro-pneumatic strut's slope and damping at rest, the valve's supply flow and throttled
power, and the plant-only tolerances.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from physics_helpers import run, scenario
from vehicle_dcc.model.plant import Plant, hydropneumatic_strut
from vehicle_dcc.params import ideal_actuator_config, load_config

RATED = 0.010


def _ideal(**sections):
    return ideal_actuator_config().replace(**sections) if sections else ideal_actuator_config()


def test_first_order_spool_follows_the_held_current_with_its_time_constant():
    tau = 0.005
    config = _ideal(actuator={"spool_model": "first_order", "spool_time_constant_s": tau})
    plant = Plant(config, scenario(duration_s=0.04), suspension="active")
    u = 0.2 * RATED
    rows = run(plant, np.full(plant.corners, u))
    t = rows["time_s"]
    expected = u * (1.0 - np.exp(-t / tau))
    np.testing.assert_allclose(rows["valve_opening_a"][:, 0], expected, rtol=0, atol=1e-6 * u)  # RK4, h/tau 0.08


def test_second_order_spool_matches_the_underdamped_step_response():
    f_n, zeta = 60.0, 0.7
    config = _ideal(actuator={"spool_model": "second_order", "spool_natural_frequency_hz": f_n,
                              "spool_damping_ratio": zeta})
    plant = Plant(config, scenario(duration_s=0.04), suspension="active")
    u = 0.2 * RATED
    rows = run(plant, np.full(plant.corners, u))
    t = rows["time_s"]
    w = 2 * math.pi * f_n
    wd = w * math.sqrt(1 - zeta ** 2)
    expected = u * (1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t)))
    np.testing.assert_allclose(rows["valve_opening_a"][:, 0], expected, rtol=0, atol=1e-5 * u)
    assert rows["valve_opening_a"][:, 0].max() > 1.04 * u   # it does overshoot (zeta 0.7: 4.6 %)


def test_a_spool_stops_at_its_rated_opening():
    config = _ideal(actuator={"spool_model": "second_order", "spool_damping_ratio": 0.2})
    plant = Plant(config, scenario(duration_s=0.1), suspension="active")
    rows = run(plant, np.full(plant.corners, 5 * RATED))   # the plant saturates the command at RATED
    opening = rows["valve_opening_a"]
    assert opening.max() == pytest.approx(RATED, rel=1e-12)
    assert np.all(opening <= RATED)


def test_static_valve_opening_is_the_applied_current():
    plant = Plant(_ideal(), scenario(duration_s=0.02), suspension="active")
    u = 0.3 * RATED
    rows = run(plant, np.full(plant.corners, u))
    assert np.all(rows["valve_opening_a"][1:] == u)


def test_supply_flow_and_throttled_power_follow_the_valve_equation():
    config = _ideal()
    plant = Plant(config, scenario(duration_s=0.02), suspension="active")
    u = 0.3 * RATED
    run(plant, np.full(plant.corners, u), steps=3)
    row = plant.log_row()
    act = config.actuator
    p1, p2 = row["cap_pressure_pa"], row["rod_pressure_pa"]
    q1 = act.flow_gain_m3_s_a_sqrt_pa * u * np.sqrt(act.supply_pressure_pa - p1)
    q2 = act.flow_gain_m3_s_a_sqrt_pa * u * np.sqrt(p2 - act.return_pressure_pa)
    np.testing.assert_allclose(row["supply_flow_m3_s"], q1, rtol=1e-12)
    np.testing.assert_allclose(row["valve_power_w"], q1 * (act.supply_pressure_pa - p1) + q2 * p2, rtol=1e-12)
    # retracting: the supply feeds the rod side
    plant = Plant(config, scenario(duration_s=0.02), suspension="active")
    run(plant, np.full(plant.corners, -u), steps=3)
    row = plant.log_row()
    p1, p2 = row["cap_pressure_pa"], row["rod_pressure_pa"]
    q2 = act.flow_gain_m3_s_a_sqrt_pa * u * np.sqrt(act.supply_pressure_pa - p2)
    np.testing.assert_allclose(row["supply_flow_m3_s"], q2, rtol=1e-12)


def test_flow_gain_tolerance_scales_the_true_valve_only():
    u = 0.3 * RATED
    flows = []
    for factor in (1.0, 1.3):
        plant = Plant(_ideal(tolerances={"flow_gain_factor": factor}), scenario(duration_s=0.02),
                      suspension="active")
        plant.advance(np.full(plant.corners, u))
        # one period in: the pressures moved a little (1 %), so the flow scales with the factor
        flows.append(plant.log_row()["supply_flow_m3_s"][0])
    assert flows[1] / flows[0] == pytest.approx(1.3, rel=0.02)


@pytest.mark.parametrize("suspension", ["active", "passive"])
def test_cylinder_friction_is_smoothed_coulomb_plus_viscous_against_the_stroke_rate(suspension):
    fc, vs, b = 500.0, 0.002, 2000.0
    config = _ideal(actuator={"friction_coulomb_n": fc, "friction_smoothing_m_s": vs, "friction_viscous_n_s_m": b})
    plant = Plant(config, scenario(duration_s=0.02), suspension=suspension)
    plant.state[3] = 0.003                       # heave rate: every stroke extends at 3 mm/s
    row = plant.log_row()
    expected = -(fc * math.tanh(0.003 / vs) + b * 0.003)
    np.testing.assert_allclose(row["friction_force_n"], expected, rtol=1e-12)
    # the pressure sensors do not see it: the actuator force is the hydraulic (or spring-damper) force only
    act, passive = config.actuator, config.passive
    if suspension == "active":
        hydraulic = row["cap_pressure_pa"] * act.cap_area_m2 - row["rod_pressure_pa"] * act.rod_area_m2
    else:
        hydraulic = 55000.0 - passive.damping_n_s_m * 0.003
    np.testing.assert_allclose(row["actuator_force_n"], hydraulic, rtol=1e-12)
    # and the body does: its heave acceleration is the sum of the friction forces over the body mass
    assert row["body_accel_m_s2"] == pytest.approx(
        (np.sum(row["actuator_force_n"] + row["friction_force_n"]) - 6 * 55000.0) / config.vehicle.body_mass_kg,
        rel=1e-9)


def test_the_friction_smoothing_is_tanh_to_a_few_units_of_the_last_place():
    # model.plant._smooth_sign replaces math.tanh in the kernel for speed; it must stay the same model: close
    # to tanh relative to its own size near rest (its Taylor branch), absolutely elsewhere, exactly +-1 once
    # tanh is, odd, and continuous across its two branch points.
    from vehicle_dcc.model.plant import _smooth_sign

    r = np.concatenate([np.geomspace(1e-300, 25.0, 40001), np.linspace(0.0, 25.0, 100001),
                        [0.01, np.nextafter(0.01, 0.0), 19.1, np.nextafter(19.1, 0.0)]])
    got = np.array([_smooth_sign(x) for x in r])
    mirrored = np.array([_smooth_sign(-x) for x in r])
    expected = np.tanh(r)
    np.testing.assert_array_equal(mirrored, -got)
    small = r < 0.01
    np.testing.assert_allclose(got[~small], expected[~small], rtol=0.0, atol=2.3e-16)   # 1 ulp of 1.0
    np.testing.assert_allclose(got[small], expected[small], rtol=1e-15, atol=0.0)
    assert np.all(got[r >= 19.1] == 1.0) and np.all(expected[r >= 19.1] == 1.0)
    assert _smooth_sign(0.0) == 0.0 and _smooth_sign(math.inf) == 1.0 and math.isnan(_smooth_sign(math.nan))


def test_the_ideal_corner_has_no_cylinder_friction():
    plant = Plant(load_config(), scenario(duration_s=0.02), suspension="ideal")
    plant.state[3] = 0.01
    assert np.all(plant.log_row()["friction_force_n"] == 0.0)


def _sensor_run(config, steps=400):
    plant = Plant(config, scenario(duration_s=steps * config.simulation.control_period_s), suspension="active")
    readings, truth = [], []
    while not plant.finished:
        readings.append(np.array(plant.sensor_lists()))
        row = plant.log_row()
        truth.append(np.array([row["cap_pressure_pa"], row["rod_pressure_pa"], row["stroke_m"]]))
        plant.advance(np.zeros(plant.corners))
    return np.array(readings), np.array(truth)


def test_sensor_noise_is_seeded_and_drawn_once_per_step_whoever_reads():
    config = load_config()
    a, _ = _sensor_run(config, 50)
    b, _ = _sensor_run(config, 50)
    assert np.array_equal(a, b)
    c, _ = _sensor_run(config.replace(sensors={"seed": 2}), 50)
    assert not np.array_equal(a, c)
    # reading the sensors twice a step, or not at all, gives the same samples later on
    plant = Plant(config, scenario(duration_s=0.2), suspension="active")
    for k in range(50):
        if k % 3 == 0:
            plant.sensor_lists()
            plant.imu_sample()
        plant.advance(np.zeros(plant.corners))
    other = Plant(config, scenario(duration_s=0.2), suspension="active")
    for _ in range(50):
        other.advance(np.zeros(other.corners))
    assert plant.sensor_lists() == other.sensor_lists()
    assert plant.imu_sample() == other.imu_sample()


def test_sensor_noise_and_adc_counts_have_the_configured_size():
    config = load_config()
    sensors, act = config.sensors, config.actuator
    readings, truth = _sensor_run(config, 2000)
    p_lsb = sensors.pressure_full_scale_pa / 2 ** sensors.pressure_adc_bits
    s_lsb = (act.stroke_max_m - act.stroke_min_m) / 2 ** sensors.stroke_adc_bits
    cap = readings[:, 0]
    stroke = readings[:, 2]
    # every reading is a whole ADC count
    np.testing.assert_allclose(cap / p_lsb, np.round(cap / p_lsb), atol=1e-6)
    counts = (stroke - act.stroke_min_m) / s_lsb
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    # noise plus quantisation error: RMS sqrt(sigma^2 + lsb^2 / 12) within sampling error
    p_err = (cap - truth[:, 0]).ravel()
    s_err = (stroke - truth[:, 2]).ravel()
    assert np.std(p_err) == pytest.approx(math.hypot(sensors.pressure_noise_pa, p_lsb / math.sqrt(12)), rel=0.05)
    assert np.std(s_err) == pytest.approx(math.hypot(sensors.stroke_noise_m, s_lsb / math.sqrt(12)), rel=0.05)
    assert abs(np.mean(s_err)) < 0.1 * sensors.stroke_noise_m
    # no rate sensor: the rate field is 0.0
    assert np.all(readings[:, 3] == 0.0)


def test_ideal_sensors_read_the_true_values():
    readings, truth = _sensor_run(_ideal(), 20)
    assert np.array_equal(readings[:, :3], truth)


def test_imu_attitude_error_drifts_with_its_rms_and_correlation_time():
    config = load_config().replace(sensors={"imu_attitude_correlation_s": 0.2})
    plant = Plant(config, scenario(duration_s=60.0), suspension="passive")
    errors = []
    while not plant.finished:
        errors.append(plant.sensors.attitude_error_rad.copy())
        plant.advance(np.zeros(plant.corners))
    e = np.array(errors)[:, 0]
    sigma = config.sensors.imu_attitude_error_rad
    assert np.std(e) == pytest.approx(sigma, rel=0.15)
    lag = int(round(0.2 / config.simulation.control_period_s))
    corr = np.corrcoef(e[:-lag], e[lag:])[0, 1]
    assert corr == pytest.approx(math.exp(-1.0), abs=0.1)


def test_hydropneumatic_strut_has_the_hps_slope_and_damping_at_rest():
    config = _ideal(passive={"model": "hydropneumatic"})
    strut = hydropneumatic_strut(config)
    # V0 = n p0 A^2 / k_s, p0 = m_s g / A (Table 1: 55 kN on 5.67e-3 m^2, k_s 1.5e5 N/m, n 1.3)
    assert strut["gas_volume_m3"] == pytest.approx(1.3 * 55000.0 * 5.67e-3 / 1.5e5, rel=1e-12)
    forces = []
    for dz in (-1e-5, 1e-5):
        plant = Plant(config, scenario(duration_s=0.02), suspension="passive")
        plant.state[0] = dz                  # heave: every stroke extends by dz
        forces.append(plant.log_row()["actuator_force_n"][0])
    assert (forces[0] - forces[1]) / 2e-5 == pytest.approx(1.5e5, rel=1e-4)
    plant = Plant(config, scenario(duration_s=0.02), suspension="passive")
    plant.state[3] = 0.1                     # the reference speed: bleed + orifice give b_s v_ref
    assert plant.log_row()["actuator_force_n"][0] == pytest.approx(55000.0 - 1.0e5 * 0.1, rel=1e-9)
