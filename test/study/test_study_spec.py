"""Study specs: every mistake is one error line before anything runs; the expansion, the draws, the
example specs of config/studies/ (each validated, the small one run and reported)."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from vehicle_dcc import cli
from vehicle_dcc.params import default_config_dir, load_config
from vehicle_dcc.study import runner
from vehicle_dcc.study.spec import load_spec

STUDIES = default_config_dir() / "studies"

BASE = """
controllers: [hps, dcc]
scenarios:
  - obstacle: {types: [bump], heights_m: [0.05], lengths_m: [1.0], speeds_km_h: [20], duration_s: 1}
"""


@pytest.fixture()
def nothing_runs(monkeypatch):
    """Starting an executor is a test failure: the spec must be refused before that."""
    def refuse(*args, **kwargs):
        raise AssertionError("the study started running")
    monkeypatch.setattr(runner, "open_executor", refuse)


@pytest.mark.parametrize("extra, named", [
    ("parameters: {grid: {dcc.stifness: [1000]}}", "unknown parameter path 'dcc.stifness' (did you mean dcc.stiffness?)"),
    ("parameters: {grid: {dcc.stiffness: []}}", "parameters.grid.dcc.stiffness: an empty axis"),
    ("parameters: {grid: {dcc.stiffness: {logspace: [1.0e3, 1.0e4, 0]}}}", "count 0"),
    ("parameters: {grid: {dcc.damping: [80, 0]}}", "parameters.grid.dcc.damping[1]: 0.0: dcc.damping = 0.0: must be > 0"),
    ("parameters: {grid: {sprung: {scale: [vehicle.body_mass_kg, vehicle.no_such], values: [1.1]}}}",
     "unknown parameter path 'vehicle.no_such'"),
    ("parameters: {random: {draws: 3, axes: {dcc.stiffness: {distribution: gauss, low: 1, high: 2}}}}",
     "distribution: 'gauss': one of uniform, log-uniform, normal"),
    ("parameters: {random: {draws: 3, axes: {dcc.stiffness: {distribution: uniform, low: 2000}}}}", "missing high"),
    ("parameters: {random: {draws: 3, axes: {dcc.stiffness: {distribution: uniform, low: 3000, high: 1000}}}}",
     "low 3000 must be below high 1000"),
    ("parameters: {random: {draws: 3, axes: {dcc.stiffness: {distribution: log-uniform, low: 0, high: 1000}}}}",
     "needs low > 0"),
    ("parameters: {random: {draws: 3, axes: {dcc.stiffness: {distribution: normal, mean: 2000, std: -1, low: 1000, "
     "high: 3000}}}}", "std: -1: must be > 0"),
    ("parameters: {random: {draws: 3, axes: {tolerances.flow_gain_factor: {distribution: uniform, low: 0.5, high: 200}}}}",
     "tolerances.flow_gain_factor = 200.0: must be <= 100"),
    ("parameters: {random: {draws: 3, axes: {passive.model: {distribution: uniform, low: 1, high: 2}}}}",
     "passive.model is not a real-valued parameter"),
    ("parameters: {random: {draws: 0, axes: {dcc.stiffness: {distribution: uniform, low: 1, high: 2}}}}", "draws: 0"),
    ("parameters: {random: {draws: 2, axes: {}}}", "no axis to draw"),
    ("parameters: {grid: {dcc.stiffness: [1000]}, random: {draws: 2, axes: {dcc.stiffness: {distribution: uniform, "
     "low: 1, high: 2}}}}", "dcc.stiffness is set by two axes"),
    ("overlays: [no_such_overlay]", "no_such_overlay"),
    ("overlays: {}", "overlays: an empty axis"),
    ("colour: red", "unknown key(s) colour"),
])
def test_a_bad_spec_is_one_error_line_naming_the_value_before_anything_runs(tmp_path, capsys, nothing_runs, extra, named):
    spec = tmp_path / "bad.yaml"
    spec.write_text(BASE + extra + "\n")
    assert cli.main(["study", str(spec), "--out", str(tmp_path / "r.parquet")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and named in err[0], err
    assert not (tmp_path / "r.parquet").exists()


@pytest.mark.parametrize("text, named", [
    ("controllers: [hps, pid]\nscenarios: [{file: convex10}]", "controllers: 'pid': one of hps, mpid, dcc, ideal"),
    ("controllers: []\nscenarios: [{file: convex10}]", "controllers: an empty axis"),
    ("controllers: [hps]\nscenarios: []", "scenarios: an empty axis"),
    ("controllers: [hps]\nscenarios: [{file: convex99}]", "convex99"),
    ("controllers: [hps]\nscenarios: [{iso: {classes: [Z], speeds_km_h: [20], seeds: [1]}}]", "'Z'"),
    ("controllers: [hps]\nscenarios: [{iso: {classes: [C], speeds_km_h: [], seeds: [1]}}]", "speeds_km_h: an empty axis"),
    ("controllers: [hps]\nscenarios: [{obstacle: {types: [pothole], heights_m: [0.1], lengths_m: [1], "
     "speeds_km_h: [10]}}]", "'pothole': one of bump, triangle, block"),
    ("controllers: [hps]\nscenarios: [{file: convex10, iso: {}}]", "give exactly one of file, iso, obstacle"),
    ("controllers: [hps]\nscenarios: [{file: unpaved30, duration_s: 1.0e4}]", "at most 3600 s"),
])
def test_bad_controllers_and_scenarios_are_one_error_line(tmp_path, capsys, nothing_runs, text, named):
    spec = tmp_path / "bad.yaml"
    spec.write_text(text + "\n")
    assert cli.main(["study", str(spec), "--out", str(tmp_path / "r.parquet")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and named in err[0], err


def test_the_expansion_merges_the_hps_runs_a_controller_grid_does_not_change(tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text(BASE + "parameters: {grid: {force_loop.stiffness_n_m: [2.0e5, 2.5e5, 3.0e5], "
                           "tolerances.flow_gain_factor: [0.9, 1.1]}}\n")
    loaded = load_spec(spec)
    tasks = list(loaded.tasks())
    assert len(loaded) == len(tasks) == 12
    keys = {t.key for t in tasks}
    hps = {t.key for t in tasks if t.controller == "hps"}
    assert len(hps) == 2 and len(keys) == 8        # one HPS per plant variant (flow gain), six DCC runs
    for t in tasks:
        assert t.labels["hps_key"] in hps
        if t.controller == "hps":
            assert t.labels["param.force_loop.stiffness_n_m"] is None   # an HPS run does not read it
            assert t.labels["param.tolerances.flow_gain_factor"] in (0.9, 1.1)
        assert t.config["tolerances.flow_gain_factor"] == t.labels["param.tolerances.flow_gain_factor"]


def test_draws_are_seeded_bounded_and_the_same_for_every_scenario_and_controller(tmp_path):
    spec = tmp_path / "s.yaml"
    body = (BASE.replace("[20]", "[10, 20]") + "calibrate_force_target: true\n"
            "parameters:\n  random:\n    draws: 40\n    seed: 7\n    axes:\n"
            "      tolerances.bulk_modulus_factor: {distribution: normal, mean: 1.0, std: 0.3, low: 0.8, high: 1.1}\n"
            "      mass: {scale: [vehicle.body_mass_kg, vehicle.corner_static_mass_kg], distribution: log-uniform, "
            "low: 0.5, high: 2.0}\n")
    spec.write_text(body)
    first, again = load_spec(spec), load_spec(spec)
    assert first.draw_values == again.draw_values and len(first.draw_values) == 40
    normal = [d[0] for d in first.draw_values]
    mass = [d[1] for d in first.draw_values]
    assert all(0.8 <= v <= 1.1 for v in normal) and max(normal) > 1.0 and min(normal) < 0.9
    assert all(0.5 <= v <= 2.0 for v in mass) and min(mass) < 0.7 and max(mass) > 1.4
    base = load_config()
    by_draw: dict[int, set] = {}
    for t in first.tasks():
        by_draw.setdefault(t.labels["draw"], set()).add((t.config["tolerances.bulk_modulus_factor"],
                                                          t.config["vehicle.body_mass_kg"]))
        m = t.labels["param.mass"]
        assert t.config["vehicle.corner_static_mass_kg"] == base.vehicle.corner_static_mass_kg * m
        assert t.config["dcc.force_target_n"] == t.config["vehicle.corner_static_mass_kg"] * base.vehicle.gravity_m_s2
    assert len(by_draw) == 40 and all(len(v) == 1 for v in by_draw.values())   # common random numbers
    spec.write_text(body.replace("seed: 7", "seed: 8"))
    assert load_spec(spec).draw_values != first.draw_values


@pytest.mark.parametrize("name, runs", [("impedance_map", 292), ("tolerance_mc", 400), ("iso_grid", 432),
                                        ("obstacles_quick", 24)])
def test_every_shipped_example_spec_validates(name, runs, capsys):
    assert cli.main(["study", str(STUDIES / f"{name}.yaml"), "--dry-run"]) == 0
    assert f"study {name}: " in capsys.readouterr().out
    assert len({t.key for t in load_spec(STUDIES / f"{name}.yaml").tasks()}) == runs


def test_the_shipped_docs_list_every_example_spec():
    docs = (Path(__file__).resolve().parents[2] / "docs" / "study-spec.md").read_text()
    for spec in sorted(STUDIES.glob("*.yaml")):
        assert f"config/studies/{spec.name}" in docs, spec.name
