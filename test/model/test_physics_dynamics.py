"""Plant dynamics against truths written independently of the kernel: energy, the linear model,
exact wheelbase delays, tire lift-off, end stops, pressure bounds and the IMU's sign conventions."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from physics_helpers import run, scenario
from scipy.integrate import solve_ivp

from vehicle_dcc.model.modes import linear_passive_vehicle
from vehicle_dcc.model.plant import ST_HEAVE, ST_HEAVE_RATE, ST_PITCH, ST_PITCH_RATE, ST_ROLL, ST_ROLL_RATE, Plant
from vehicle_dcc.model.road import Block, Bump, Triangle
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import ideal_actuator_config as load_config  # the paper's plant: these check its equations
from vehicle_dcc.signals import pitch_roll_from_quaternion


def passive_energy(plant: Plant) -> float:
    """Kinetic + spring energy of the passive vehicle about equilibrium on flat road, tires in contact.

    Gravity does not appear: in the deviation form the static loads cancel exactly.
    """
    cfg, s, lay = plant.config, plant.state, plant.layout
    v = cfg.vehicle
    geo = plant.geometry
    stroke = s[ST_HEAVE] + geo.x_m * s[ST_PITCH] + geo.y_m * s[ST_ROLL] - s[lay.wheel]
    kinetic = 0.5 * (v.body_mass_kg * s[ST_HEAVE_RATE] ** 2 + v.pitch_inertia_kg_m2 * s[ST_PITCH_RATE] ** 2
                     + v.roll_inertia_kg_m2 * s[ST_ROLL_RATE] ** 2 + v.unsprung_mass_kg * np.sum(s[lay.wheel_rate] ** 2))
    springs = 0.5 * cfg.passive.spring_stiffness_n_m * np.sum(stroke ** 2) \
        + 0.5 * v.tire_stiffness_n_m * np.sum(s[lay.wheel] ** 2)
    return float(kinetic + springs)


@pytest.mark.parametrize("axles", [3, 6])
def test_passive_vehicle_never_gains_energy_without_road_input(axles):
    # b_s = 1e4 as well as the table's 1e5, so there is oscillation to watch, not only creep.
    for damping in (1.0e5, 1.0e4):
        config = load_config(axles=axles).replace(passive={"damping_n_s_m": damping})
        plant = Plant(config, scenario(duration_s=3.0), suspension="passive")
        lay = plant.layout
        plant.state[ST_HEAVE] = 0.01
        plant.state[ST_PITCH] = 0.004
        plant.state[ST_ROLL] = -0.003
        plant.state[ST_ROLL_RATE] = 0.02
        plant.state[lay.wheel_rate] = np.linspace(-0.05, 0.05, plant.corners)
        energies = [passive_energy(plant)]
        while not plant.finished:
            plant.advance(np.zeros(plant.corners))
            energies.append(passive_energy(plant))
        energies = np.array(energies)
        assert np.all(np.diff(energies) <= 1e-9 * energies[0]), "energy grew in some control period"
        assert energies[-1] < 0.05 * energies[0]


def test_small_amplitude_response_matches_the_linear_model():
    """Plant (passive, nonlinear tire and stops inactive at 2 mm) vs the matrices of vehicle_dcc.model.modes."""
    config = load_config()
    sc = scenario([Triangle(start_m=1.0, length_m=1.0, height_left_m=0.002, height_right_m=0.001),
                   Bump(start_m=3.0, length_m=0.8, height_left_m=0.0, height_right_m=-0.0015)],
                  speed_m_s=10.0 / 3.6, duration_s=4.0)
    plant = Plant(config, sc, suspension="passive")
    log = run(plant)
    lin = linear_passive_vehicle(config)
    a, b = lin.state_space()
    offsets = plant.geometry.x_m - plant.geometry.x_m[0]
    tracks = [0 if cid.startswith("l") else 1 for cid in plant.geometry.ids]
    road, v = plant.road, sc.speed_m_s

    # Road heights and rates under each wheel, tabulated finely (vectorised) and read by index.
    dt = 1e-4
    grid_t = np.arange(0.0, sc.duration_s + 2 * dt, dt)
    x = v * grid_t[:, None] + offsets[None, :]
    table = np.hstack([np.column_stack([road.height(x[:, i], tracks[i]) for i in range(len(offsets))]),
                       np.column_stack([road.height_rate(x[:, i], tracks[i], v) for i in range(len(offsets))])])

    def road_input(t):
        i = min(int(t / dt), len(grid_t) - 2)
        frac = t / dt - i
        return table[i] + frac * (table[i + 1] - table[i])

    t_eval = log["time_s"]
    sol = solve_ivp(lambda t, x: a @ x + b @ road_input(t), (0.0, t_eval[-1]), np.zeros(a.shape[0]),
                    t_eval=t_eval, method="RK45", rtol=1e-8, atol=1e-12, max_step=2e-3)
    n = lin.size
    heave, pitch, roll = sol.y[0], sol.y[1], sol.y[2]
    wheels = sol.y[3:n].T
    for name, linear in (("heave_m", heave), ("pitch_rad", pitch), ("roll_rad", roll)):
        assert_allclose(log[name], linear, atol=2e-3 * np.max(np.abs(linear)), err_msg=name)
    assert_allclose(log["wheel_m"], wheels, atol=2e-3 * np.max(np.abs(wheels)))
    accel = (a @ sol.y + b @ np.array([road_input(t) for t in t_eval]).T)[n]
    assert_allclose(log["body_accel_m_s2"], accel, atol=5e-3 * np.max(np.abs(accel)))


def test_each_axle_sees_the_road_exactly_one_wheelbase_later():
    # 12.5 m/s makes both axle gaps (2.95 m, 4.6 m) whole numbers of 4 ms steps (59 and 92).
    bump10 = load_scenario("bump10")
    sc = scenario(bump10.road.components, speed_m_s=12.5, duration_s=4.0)
    plant = Plant(load_config(), sc, suspension="passive")
    log = run(plant)
    road = log["road_m"]
    period = plant.control_period_s
    for axle in (1, 2):
        delay_s = (plant.geometry.x_m[0] - plant.geometry.x_m[2 * axle]) / sc.speed_m_s
        lag = delay_s / period
        assert lag == pytest.approx(round(lag), abs=1e-9)
        lag = int(round(lag))
        for side in (0, 1):
            assert_allclose(road[lag:, 2 * axle + side], road[:-lag, side], rtol=0, atol=1e-12)
    # Off the step grid too: the road object at any time.
    t = 1.2345
    for i in range(plant.corners):
        x_i = sc.speed_m_s * t + plant.geometry.x_m[i] - plant.geometry.x_m[0]
        delay = (plant.geometry.x_m[i % 2] - plant.geometry.x_m[i]) / sc.speed_m_s
        x_front_earlier = sc.speed_m_s * (t - delay)
        assert plant.road.height(x_i, i % 2) == pytest.approx(plant.road.height(x_front_earlier, i % 2), abs=1e-15)


@pytest.mark.parametrize(("suspension", "depth_m"), [("passive", 0.8), ("active", 0.25)])
def test_a_wheel_over_a_pit_leaves_the_road_and_its_tire_does_not_pull(suspension, depth_m):
    # The soft HPS lets the body corner follow the wheel down, so it needs a deeper pit than the
    # hydraulically locked actuator (zero current) before the wheel hangs free.
    config = load_config()
    pit = Block(start_m=-0.5, length_m=1.0, height_left_m=-depth_m, height_right_m=0.0, ramp_start_s=0.2,
                ramp_time_s=0.5)
    plant = Plant(config, scenario([pit], duration_s=3.0), suspension=suspension)
    log = run(plant)
    tire = log["tire_force_n"]
    assert np.all(tire >= 0.0)
    late = log["time_s"] > 1.5
    assert np.all(tire[late, 0] == 0.0), "l1 must carry nothing once lifted"
    assert np.all(log["wheel_m"][late, 0] > log["road_m"][late, 0] + 0.05)   # it really left the road
    if suspension == "passive":
        # The hanging wheel is held by the extension stop: penetration ~ load / k_stop, a millimetre.
        stroke_max = config.actuator.stroke_max_m
        assert stroke_max < np.max(log["stroke_m"][:, 0]) < stroke_max + 3e-3
        assert np.all(log["end_stop_force_n"][:, 0] <= 1e-9)   # the extension stop only pushes the body down


def test_a_dropped_vehicle_falls_with_zero_tire_force_until_it_lands():
    config = load_config()
    plant = Plant(config, scenario(duration_s=0.6), suspension="passive")
    plant.state[ST_HEAVE] = 0.5                      # the whole vehicle 0.5 m above its rest position
    plant.state[plant.layout.wheel] = 0.5
    log = run(plant)
    static_deflection = (config.vehicle.corner_static_mass_kg + config.vehicle.unsprung_mass_kg) \
        * config.vehicle.gravity_m_s2 / config.vehicle.tire_stiffness_n_m
    airborne = log["wheel_m"] - log["road_m"] > static_deflection + 1e-3
    assert airborne.sum() > 20                       # the wheels were in the air for a while
    assert np.all(log["tire_force_n"][airborne] == 0.0)
    assert np.all(log["tire_force_n"] >= 0.0)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_pressures_stay_within_bounds_and_stops_hold_under_saturated_current(sign):
    config = load_config()
    act = config.actuator
    plant = Plant(config, scenario(duration_s=4.0), suspension="active")
    log = run(plant, currents=np.full(plant.corners, sign * 5.0))   # 500x rated: saturates at 10 mA
    assert np.all(plant.currents_a == sign * act.rated_current_a)
    for key in ("cap_pressure_pa", "rod_pressure_pa"):
        assert np.min(log[key]) >= act.min_pressure_pa
        assert np.max(log[key]) <= act.supply_pressure_pa
    stroke = log["stroke_m"]
    assert np.max(stroke) < act.stroke_max_m + 5e-3
    assert np.min(stroke) > act.stroke_min_m - 5e-3
    end = stroke[-1]
    if sign > 0:
        assert np.all(end > act.stroke_max_m)   # driven into the extension stop
    else:
        assert np.all(end < act.stroke_min_m)   # driven into the retraction stop
    assert np.all(np.isfinite(log["body_accel_m_s2"]))


def test_non_finite_currents_are_refused_without_touching_the_state():
    plant = Plant(load_config(), scenario(), suspension="active")
    before = plant.state.copy()
    with pytest.raises(ValueError, match="r2"):
        plant.advance(np.array([0.0, 0.0, 0.0, math.nan, 0.0, 0.0]))
    assert plant.step == 0
    assert np.array_equal(plant.state, before)
    with pytest.raises(ValueError, match="shape"):
        plant.advance(np.zeros(4))


def test_imu_reports_rep103_body_rates_and_the_model_attitude():
    plant = Plant(load_config(), scenario(), suspension="passive")
    plant.state[ST_PITCH] = 0.02        # nose up
    plant.state[ST_ROLL] = -0.01        # left side down
    plant.state[ST_PITCH_RATE] = 0.3    # nose rising
    plant.state[ST_ROLL_RATE] = 0.1     # left side rising
    plant.rates()                       # refresh the cached evaluation after editing the state
    imu = plant.imu_sample()
    pitch, roll = pitch_roll_from_quaternion(imu.orientation_xyzw)
    assert pitch == pytest.approx(0.02, abs=1e-12)
    assert roll == pytest.approx(-0.01, abs=1e-12)
    wx, wy, wz = imu.angular_velocity_rad_s
    assert wx == pytest.approx(0.1)                      # +x rotation lifts the left side
    assert wy == pytest.approx(-0.3 * math.cos(-0.01))   # nose-up is a negative rotation about +y (left)
    assert abs(wz) < 0.01
    # Nose up: the front of the body is higher, so a rotation by the quaternion lifts the +x axis.
    x, y, z, w = imu.orientation_xyzw
    nose_z = 2.0 * (x * z - w * y)    # z component of R @ (1, 0, 0)
    assert nose_z > 0.0


def test_block_l1_raises_only_the_front_left_corner():
    plant = Plant(load_config(), load_scenario("block_l1"), suspension="passive")
    log = run(plant)
    road = log["road_m"]
    assert road[0, 0] == 0.0 and road[-1, 0] == pytest.approx(0.05)
    assert np.all(road[:, 1:] == 0.0)
