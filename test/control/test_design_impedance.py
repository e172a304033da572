"""`vehicle-dcc design-impedance`: the procedure's constraints, its overlay and its CLI errors (tiny grids)."""
from __future__ import annotations

import json
import math

import pytest

from vehicle_dcc import cli
from vehicle_dcc.commands import design_impedance as di
from vehicle_dcc.control.ideal import emulated_impedance
from vehicle_dcc.model.scenarios import list_scenarios, load_scenario
from vehicle_dcc.params import builtin_overlay, ideal_actuator_config


def load_config(*paths, **kwargs):
    """Issue 11's subject: the stroke-servo corners on the ideal actuator (config/ideal_actuator.yaml +
    config/stroke_servo_corners.yaml), with ``paths`` on top; the realistic plant's targets are
    test_realistic_targets.py."""
    return ideal_actuator_config(builtin_overlay("stroke_servo_corners"), *paths, **kwargs)

from vehicle_dcc.sim import impedance_design as design


@pytest.fixture(scope="module")
def config():
    return load_config()


def _summary(**changes):
    ok = {"body_accel_ptp": 1.0, "body_accel_rms": 0.1, "stroke_min_m": -0.05, "stroke_max_m": 0.03,
          "tire_force_min_n": 30e3, "tire_dynamic_rms_n": 5e3, "saturation_fraction": 0.0}
    ok.update(changes)
    return ok


def test_limits_are_the_documented_numbers(config):
    limits = design.limits_for(config)
    # travel -180..+90 mm, minus dcc.stroke_margin_m 10 mm, minus 20 mm
    assert limits.stroke_low_m == pytest.approx(-0.15) and limits.stroke_high_m == pytest.approx(0.06)
    assert limits.dcc_stroke_low_m == pytest.approx(-0.17) and limits.dcc_stroke_high_m == pytest.approx(0.08)
    assert limits.tire_rms_limit_n == pytest.approx(60e3 / 3)   # (5500 + 500) kg * 10 m/s^2 / 3
    assert limits.bounce_floor_hz == 0.8 and limits.saturation_limit == 0.01


def test_bounce_is_the_ride_frequency_of_the_spring_in_series_with_the_tire(config):
    # 1.5e5 N/m in series with 1.9e6 N/m on 5500 kg: sqrt(139 024 / 5500) / 2 pi = 0.8002 Hz
    assert design.bounce_frequency_hz(config, 1.5e5) == pytest.approx(math.sqrt(1.5e5 * 1.9e6 / 2.05e6 / 5500) / (2 * math.pi))
    assert design.bounce_frequency_hz(config, 1.5e5) == pytest.approx(0.8002, abs=1e-4)


def test_constraints_reject_each_infeasible_number_and_accept_a_feasible_one(config):
    limits = design.limits_for(config)
    assert design.violations(_summary(), limits, bounce_hz=1.0) == []
    assert any("bounce" in v for v in design.violations(_summary(), limits, bounce_hz=0.6))
    assert any("-151.0 mm" in v for v in design.violations(_summary(stroke_min_m=-0.151), limits))
    assert any("61.0 mm" in v for v in design.violations(_summary(stroke_max_m=0.061), limits))
    assert any("leaves the road" in v for v in design.violations(_summary(tire_force_min_n=0.0), limits))
    assert any("tire load" in v for v in design.violations(_summary(tire_dynamic_rms_n=21e3), limits))
    # The real-DCC check: saturation and the travel minus the set-point margin only (not the extra 20 mm).
    assert any("saturation" in v for v in design.violations(_summary(saturation_fraction=0.02), limits, dcc=True))
    assert design.violations(_summary(stroke_max_m=0.07), limits, dcc=True) == []
    assert any("stroke" in v for v in design.violations(_summary(stroke_max_m=0.085), limits, dcc=True))


def test_design_roads_are_not_test_scenarios():
    roads = design.design_roads()
    assert {r.name for r in roads}.isdisjoint(list_scenarios())
    test_seeds = {c.seed for name in list_scenarios() for c in load_scenario(name).road.components
                  if getattr(c, "kind", "") == "iso8608"}
    design_seeds = {c.seed for r in roads for c in r.road.components if c.kind == "iso8608"}
    assert test_seeds and design_seeds and test_seeds.isdisjoint(design_seeds)
    assert [(r.speed_km_h, r.duration_s) for r in roads] == [pytest.approx((30.0, 60.0)), pytest.approx((10.0, 20.0))]


def test_tiny_grid_rejects_the_too_soft_point_and_writes_an_overlay_that_loads(tmp_path, config, capsys):
    out, js = tmp_path / "designed.yaml", tmp_path / "design.json"
    code = cli.main(["design-impedance", "--params", str(builtin_overlay("ideal_actuator")), "--params",
                     str(builtin_overlay("stroke_servo_corners")), "--stiffness", "3e4,1.5e5", "--damping", "2e4",
                     "--candidates", "1", "--output", str(out), "--json", str(js)])
    assert code == 0
    doc = json.loads(js.read_text())
    soft, chosen_point = doc["grid"]
    assert not soft["feasible_ideal"] and any("bounce" in v for v in soft["violations"])
    assert chosen_point["feasible_ideal"], chosen_point["violations"]
    assert doc["chosen"]["stiffness_n_m"] == 1.5e5 and doc["chosen"]["damping_n_s_m"] == 2e4
    for road in doc["chosen"]["dcc"].values():
        assert road["saturation_fraction"] <= 0.01
    loaded = load_config(out)
    k, b, _ = emulated_impedance(loaded)
    assert k == pytest.approx(1.5e5) and b == pytest.approx(2e4)
    text = out.read_text()
    assert text.startswith("# Designed DCC impedance") and "design_iso_c30" in text
    assert "chosen k_eff = 150000 N/m" in capsys.readouterr().out


def test_a_point_the_dcc_cannot_realise_is_rejected(tmp_path):
    """Constraint (5): b_eff 1e4 is a fine ideal suspension, but the real DCC lands more than 25 % above
    its ideal PTP on the design roads (the force loop's per-sample gain grows as K_h T / b_eff)."""
    js = tmp_path / "design.json"
    code = cli.main(["design-impedance", "--params", str(builtin_overlay("ideal_actuator")), "--params",
                     str(builtin_overlay("stroke_servo_corners")), "--stiffness", "1.5e5", "--damping", "1e4",
                     "--candidates", "1", "--output", str(tmp_path / "never.yaml"), "--json", str(js)])
    assert code == 2
    (check,) = json.loads(js.read_text())["dcc_checks"]
    assert not check["passed"] and any("DCC/ideal body_accel_ptp" in v for v in check["violations"])


def test_realisation_violations_name_the_ratio():
    ideal = {"body_accel_rms": 1.0, "body_accel_ptp": 4.0}
    assert design.realisation_violations({"body_accel_rms": 1.1, "body_accel_ptp": 4.8}, ideal) == []
    broken = design.realisation_violations({"body_accel_rms": 1.2, "body_accel_ptp": 5.2}, ideal)
    assert len(broken) == 2 and "1.200" in broken[0] and "1.300" in broken[1]


def test_a_grid_with_no_feasible_point_is_a_clear_error(tmp_path, capsys):
    out = tmp_path / "never.yaml"
    code = cli.main(["design-impedance", "--stiffness", "2e4", "--damping", "1e4", "--output", str(out)])
    assert code == 2 and not out.exists()
    assert "no grid point passes" in capsys.readouterr().err


@pytest.mark.parametrize("argv, named", [
    (["--stiffness", "abc"], "'abc'"),
    (["--stiffness", "1e5,-3"], "'-3'"),
    (["--damping", "nan"], "'nan'"),
    (["--damping", "1e4,,2e4"], "--damping"),
    (["--candidates", "0"], "--candidates 0"),
    (["--output", " "], "--output"),
    (["--output", "/dev/null/x.yaml"], "/dev/null/x.yaml"),
    (["--json", "/"], "'/'"),
    (["--params", "/no/such.yaml"], "/no/such.yaml"),
    (["--plots", "/proc/no_such_dir/plots"], "/proc/no_such_dir/plots"),
])
def test_bad_flags_give_one_error_line_naming_the_value(argv, named, capsys):
    assert cli.main(["design-impedance", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0] and named in err[0], err


def test_map_figure_marks_the_chosen_and_the_paper_point(tmp_path):
    result = {"grid": [{"stiffness_n_m": k, "damping_n_s_m": b, "feasible_ideal": k > 1e5}
                       for k in (1e5, 6e5) for b in (1e4, 1.6e4)],
              "chosen": {"stiffness_n_m": 6e5, "damping_n_s_m": 1e4},
              "map": {"stiffness_n_m": [1e5, 6e5], "damping_n_s_m": [1e4, 1.6e4], "worst_ratio": [[0.5, 0.6], [1.2, 2.1]]}}
    path = di.map_figure(result, tmp_path / "map.png")
    import matplotlib.image as mpimg
    import numpy as np

    image = mpimg.imread(path)[..., :3]
    assert image.shape[:2] == (round(6.5 * 120), round(9.5 * 120))  # figsize (9.5, 6.5) in at 120 dpi
    red = ((image[..., 0] > 0.6) & (image[..., 1] < 0.35) & (image[..., 2] < 0.35)).sum()    # ratio 2.1 > 1
    green = ((image[..., 1] > 0.45) & (image[..., 0] < 0.35) & (image[..., 2] < 0.45)).sum()  # ratio 0.5 < 1
    blue = ((image[..., 2] > 0.8) & (image[..., 0] < 0.2) & (image[..., 1] < 0.2)).sum()     # the chosen star
    assert red > 5000 and green > 5000 and blue > 100, (red, green, blue)
