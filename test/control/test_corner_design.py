"""The corner design procedure and the spread campaign's pieces: roads, draws, the constraint check."""
from __future__ import annotations

import numpy as np
import pytest

from vehicle_dcc.model.scenarios import list_scenarios, load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.sim import corner_design, spread
from vehicle_dcc.sim.road_families import iso_road, iso_sweep, obstacle_road

CONFIG = load_config()


def _seeds(roads):
    return {c.seed for r in roads for c in r.road.components if c.kind == "iso8608"}


def test_design_roads_are_neither_test_scenarios_nor_sweep_roads():
    design = corner_design.design_set()
    tests = [load_scenario(n) for n in list_scenarios()]
    assert _seeds(design) and _seeds(design).isdisjoint(_seeds(tests) | _seeds(iso_sweep()))
    assert {r.name for r in design}.isdisjoint({r.name for r in tests})
    speeds = sorted({round(r.speed_m_s * 3.6) for r in design if r.name.startswith("iso_")})
    assert speeds[0] <= 20 and speeds[-1] == 60          # the set spans the 10-60 km/h range


def test_draws_are_seeded_and_stay_inside_the_bounds():
    centre = corner_design.centre_gains(CONFIG)
    a = [corner_design.draw_gains(np.random.Generator(np.random.PCG64(3)), centre) for _ in range(1)]
    b = [corner_design.draw_gains(np.random.Generator(np.random.PCG64(3)), centre) for _ in range(1)]
    assert a == b
    rng = np.random.Generator(np.random.PCG64(4))
    edges = [{key: bound[side] for key, bound in corner_design.GAINS.items()} for side in (0, 1)]
    for start in (centre, *edges):     # from a design on a bound, half the draws would leave it unclamped
        for _ in range(100):
            gains = corner_design.draw_gains(rng, start)
            for key, (low, high) in corner_design.GAINS.items():
                assert low <= gains[key] <= high, key


def test_a_design_that_limit_cycles_is_infeasible_and_the_shipped_one_is_not():
    road = obstacle_road("bump", 0.05, 1.0, 20.0, duration_s=3.0)
    hps = corner_design.hps_baselines(CONFIG, [road])
    shipped = corner_design.evaluate(CONFIG, corner_design.centre_gains(CONFIG), [road], hps)
    assert shipped.feasible, shipped.violations
    wild = corner_design.evaluate(CONFIG, {**corner_design.centre_gains(CONFIG), "force_filter_rad_s": 0.0},
                                  [road], hps)   # no force low-pass: the ablation's limit cycle
    assert not wild.feasible and any("limit cycle" in v for v in wild.violations)
    assert wild.score > 10.0 > shipped.score


def test_a_spread_draw_changes_the_plant_and_calibrates_the_force_target():
    factors = {"bulk_modulus": 1.2, "flow_gain": 0.8, "sprung_mass": 1.3, "unsprung_mass": 0.9,
               "tire_stiffness": 1.1, "friction": 2.0, "noise": 0.5}
    drawn = spread.draw_config(CONFIG, factors)
    assert drawn.tolerances.flow_gain_factor == 0.8 and drawn.tolerances.bulk_modulus_factor == 1.2
    assert drawn.actuator.flow_gain_m3_s_a_sqrt_pa == CONFIG.actuator.flow_gain_m3_s_a_sqrt_pa  # the corner's datasheet
    assert drawn.vehicle.body_mass_kg == pytest.approx(1.3 * CONFIG.vehicle.body_mass_kg)
    assert drawn.dcc.force_target_n == pytest.approx(drawn.vehicle.corner_static_force_n)
    assert drawn.actuator.friction_coulomb_n == pytest.approx(2.0 * CONFIG.actuator.friction_coulomb_n)
    assert drawn.sensors.stroke_noise_m == pytest.approx(0.5 * CONFIG.sensors.stroke_noise_m)


def test_generated_roads_name_what_they_are():
    assert iso_road("C", 40.0, 12).name == "iso_C_40kmh_s12"
    assert len(iso_sweep()) == 24 and len(_seeds(iso_sweep())) == 24


def test_the_margin_screen_passes_the_shipped_gains_and_names_what_a_hot_loop_fails():
    """design-corner's screen (three 6 s flat-step runs): the shipped design holds +4 dB of force-loop gain,
    +6 dB of valve and 2 extra samples; at twice its crossover the force gain +4 dB limit-cycles (the ~25 Hz
    wheel/oil-column mode) and the screen says so."""
    centre = corner_design.centre_gains(CONFIG)
    assert corner_design.margin_screen(CONFIG, centre) == []
    hot = corner_design.margin_screen(CONFIG, {**centre, "crossover_rad_s": 2.0 * centre["crossover_rad_s"]})
    assert hot == ["margin screen: limit cycle at force gain +4 dB"]


def test_draws_move_only_the_gains_they_are_given():
    centre = corner_design.centre_gains(CONFIG)
    rng = np.random.Generator(np.random.PCG64(8))
    for _ in range(20):
        gains = corner_design.draw_gains(rng, centre, ["stiffness_n_m", "notch_frequency_rad_s"])
        assert {k for k in centre if gains[k] != centre[k]} <= {"stiffness_n_m", "notch_frequency_rad_s"}
        assert gains["notch_frequency_rad_s"] == 0.0 or 120.0 <= gains["notch_frequency_rad_s"] <= 250.0


def test_the_delay_margin_can_be_required_in_time_at_any_corner_period():
    fast = CONFIG.at_control_period(0.001)
    assert corner_design.required_delay_margin_samples(CONFIG) == corner_design.DELAY_MARGIN_SAMPLES == 2
    assert corner_design.required_delay_margin_samples(CONFIG, 8e-3) == 2      # 2 samples are 8 ms at 4 ms
    assert corner_design.required_delay_margin_samples(fast, 8e-3) == 8
    assert corner_design.required_delay_margin_samples(fast, 8.5e-3) == 9     # whole samples, rounded up
    assert corner_design.required_delay_margin_samples(fast, 1e-3) == 2       # never fewer than 2 samples


def test_the_objective_speed_decides_whether_a_fast_road_is_ridden_or_only_bounded():
    road = iso_road("A", 60.0, 123, duration_s=1.5)
    hps = corner_design.hps_baselines(CONFIG, [road])
    gains = corner_design.centre_gains(CONFIG)
    envelope = corner_design.evaluate(CONFIG, gains, [road], hps)
    ridden = corner_design.evaluate(CONFIG, gains, [road], hps, objective_max_speed_km_h=60.0)
    assert envelope.worst_road == "" and envelope.objective == 0.0
    assert ridden.worst_road == road.name and ridden.objective == pytest.approx(max(ridden.roads[road.name][k]
                                                                                     for k in ("ptp", "rms", "wk_rms")))


@pytest.mark.parametrize("kwargs, needle", [({"objective_max_speed_km_h": 0.0}, "objective_max_speed_km_h = 0.0"),
                                            ({"objective_max_speed_km_h": float("nan")}, "nan"),
                                            ({"delay_margin_s": -1e-3}, "delay_margin_s = -0.001")])
def test_bad_design_options_are_one_error_naming_the_value(kwargs, needle):
    from vehicle_dcc.errors import ConfigError

    with pytest.raises(ConfigError, match=needle):
        corner_design.search(CONFIG, samples=0, **kwargs)
