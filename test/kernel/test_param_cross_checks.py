"""The checks between parameter sections (ProjectConfig): each a one-line ConfigError naming both sides;
every shipped file still loads."""
from pathlib import Path

import pytest

from vehicle_dcc.errors import ConfigError
from vehicle_dcc.params import load_config

CONFIG_DIR = Path(__file__).resolve().parents[2] / "config"
BASE = load_config()


@pytest.mark.parametrize("sections, words", [
    # a force target in kN, or one zero too few: a factor 10 off the corner's m_s g
    ({"dcc": {"force_target_n": 5500.0}},
     "dcc.force_target_n = 5500: must lie within [0.5, 2] times the corner's static force "
     "vehicle.corner_static_mass_kg * vehicle.gravity_m_s2 = 5500 * 10 = 55000 N"),
    ({"vehicle": {"corner_static_mass_kg": 15000.0}, "dcc": {"force_target_n": 140000.0}},
     "vehicle.corner_static_mass_kg * vehicle.gravity_m_s2 = 15000 * 10 = 150000 N: more than the actuator's "
     "largest force actuator.supply_pressure_pa * cap_area_m2 - return_pressure_pa * rod_area_m2 = 141750 N"),
    ({"actuator": {"supply_pressure_pa": 1.5e7}, "sensors": {"pressure_full_scale_pa": 1.5e7},
      "dcc": {"force_target_n": 100000.0}},
     "dcc.force_target_n = 100000: more than the actuator's largest force"),
    ({"actuator": {"stroke_max_m": 0.04}, "dcc": {"stroke_margin_m": 0.05}},
     "dcc.stroke_margin_m = 0.05: leaves no stroke set-point range around rest inside actuator.stroke_min_m = "
     "-0.18, stroke_max_m = 0.04"),
    ({"simulation": {"control_period_s": 0.05, "substeps": 125}, "force_loop": {"adaptation_band_rad_s": [2.0, 80.0]}},
     "force_loop.adaptation_band_rad_s = [2.0, 80.0]: must be below the Nyquist frequency pi / "
     "simulation.control_period_s = pi / 0.05 = 62.83 rad/s"),
    ({"simulation": {"control_period_s": 0.02, "substeps": 50}, "force_loop": {"notch_frequency_rad_s": 200.0}},
     "force_loop.notch_frequency_rad_s = 200: must be below the Nyquist frequency pi / simulation.control_period_s = "
     "pi / 0.02 = 157.1 rad/s"),
    ({"force_loop": {"notch_frequency_rad_s": 900.0}},
     "force_loop.notch_frequency_rad_s = 900: must be below the Nyquist frequency"),
    ({"force_loop": {"adaptation_band_rad_s": [2.0, 800.0]}},
     "force_loop.adaptation_band_rad_s = [2.0, 800.0]: must be below the Nyquist frequency"),
    ({"force_loop": {"adaptation_band_rad_s": [30.0, 2.0]}},
     "force_loop.adaptation_band_rad_s = [30.0, 2.0]: needs 0 < low < high"),
    ({"force_loop": {"adaptation_gain_bounds": [1.2, 3.0]}},
     "force_loop.adaptation_gain_bounds = [1.2, 3.0]: needs 0 < low <= 1 <= high"),
    ({"force_loop": {"adaptation_gain_bounds": [0.5]}},
     "force_loop.adaptation_gain_bounds = [0.5]: needs [low, high]"),
])
def test_a_cross_section_contradiction_is_one_line_naming_both_values(sections, words):
    """Mutation: drop any one check of ProjectConfig.__post_init__ (or ForceLoopParams') -> its case loads."""
    with pytest.raises(ConfigError) as err:
        BASE.replace(**sections)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_a_corner_programmed_for_another_load_is_a_study_not_an_error():
    """A 30 % heavier truck whose corners keep the nominal force target (a study's uncalibrated mass axis), and
    the lightest and heaviest loads the band allows. Mutation: the force target required to equal m_s g."""
    heavier = BASE.replace(vehicle={"corner_static_mass_kg": 5500.0 * 1.3, "body_mass_kg": 33000.0 * 1.3})
    assert heavier.dcc.force_target_n == 55000.0
    for factor in (0.5, 2.0):
        BASE.replace(dcc={"force_target_n": 55000.0 * factor})


def test_the_nyquist_limit_binds_only_the_filters_a_corner_runs():
    """Stroke-servo corners at a 50 ms period: the velocity-compensated loop's notch and flow-gain estimate are not
    run, so they do not stop the configuration; nor does a crossover the gain-margin search scaled past Nyquist.
    Mutation: check them whatever the loop (or hold the crossover to Nyquist too)."""
    config = BASE.replace(simulation={"control_period_s": 0.05, "substeps": 125},
                          force_loop={"dcc_corner_loop": "stroke_servo", "servo_corner_loop": "stroke_servo",
                                      "notch_frequency_rad_s": 200.0, "adaptation_band_rad_s": [2.0, 80.0]})
    assert 3.1416 / 0.05 < config.force_loop.adaptation_band_rad_s[1] < config.force_loop.notch_frequency_rad_s
    from vehicle_dcc.control.force_loop import scale_force_loop_gain

    assert scale_force_loop_gain(BASE, 16.0).force_loop.crossover_rad_s > 3.1416 / 0.004


@pytest.mark.parametrize("path", sorted(p.name for p in CONFIG_DIR.glob("*.yaml")))
def test_every_shipped_parameter_file_loads_over_every_base(path):
    """Every file in config/ over the built-in 3-axle parameters, and each base file alone (and over the paper's
    simulation set the experiment set needs). Mutation: the Nyquist limit at pi / (30 Ts) -> the shipped estimate's
    30 rad/s band at 4 ms (26 rad/s) is refused."""
    if path.startswith("vehicle_dcc"):
        axles = 3 if path == "vehicle_dcc.yaml" else int(path.removeprefix("vehicle_dcc_").removesuffix("axle.yaml"))
        assert load_config(axles=axles).axles == axles
        return
    layers = [CONFIG_DIR / "paper_simulation.yaml"] if path == "dcc_experiment.yaml" else []
    for axles in (2, 3, 6):
        load_config(*layers, CONFIG_DIR / path, axles=axles)
