"""Bad physics parameters are refused with a message naming them; modes against hand formulas."""
from __future__ import annotations

import json

import numpy as np
import pytest

from vehicle_dcc.cli import main
from vehicle_dcc.errors import ConfigError
from vehicle_dcc.model.modes import undamped_modes, vehicle_modes
from vehicle_dcc.params import load_config


@pytest.mark.parametrize(("section", "values", "word"), [
    ("vehicle", {"body_mass_kg": -33000.0}, "vehicle.body_mass_kg"),
    ("vehicle", {"unsprung_mass_kg": 0.0}, "vehicle.unsprung_mass_kg"),
    ("actuator", {"stroke_max_m": 0.2}, "actuator.stroke_max_m"),      # beyond V02/A2 = 0.099 m
    ("actuator", {"stroke_min_m": -0.25}, "actuator.stroke_min_m"),    # beyond -V01/A1 = -0.201 m
    ("actuator", {"piston_area": 1.0}, "piston_area"),
    ("passive", {"spring_stiffness_n_m": -1.0}, "passive.spring_stiffness_n_m"),
    ("simulation", {"substeps": 0}, "simulation.substeps"),
])
def test_bad_parameters_are_refused_by_name(section, values, word):
    with pytest.raises(ConfigError, match=word.replace(".", r"\.")):
        load_config().replace(**{section: values})


def test_bad_parameter_file_names_the_unknown_key(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("/**:\n  ros__parameters:\n    vehicle:\n      body_mas_kg: 1.0\n")
    with pytest.raises(ConfigError, match="body_mas_kg"):
        load_config(path)


def quarter_car_frequencies_hz(ms, mu, ks, kt):
    a = np.array([[ks / ms, -ks / ms], [-ks / mu, (ks + kt) / mu]])
    return np.sort(np.sqrt(np.linalg.eigvals(a).real)) / (2 * np.pi)


@pytest.mark.parametrize("axles", [2, 4, 6])
def test_heave_of_a_balanced_vehicle_is_the_quarter_car_mode(axles):
    # With sum x_i = 0 and M = 2N m_s, heave decouples and each corner is a quarter car.
    config = load_config(axles=axles)
    v = config.vehicle
    body, wheel = quarter_car_frequencies_hz(v.corner_static_mass_kg, v.unsprung_mass_kg,
                                             config.passive.spring_stiffness_n_m, v.tire_stiffness_n_m)
    modes = dict(undamped_modes(config))
    assert modes["heave"] == pytest.approx(body, rel=1e-9)
    assert min(hz for name, hz in undamped_modes(config) if name.startswith("wheel")) == pytest.approx(wheel, rel=0.01)


def test_damped_heave_of_a_balanced_vehicle_is_the_damped_quarter_car():
    config = load_config(axles=4)
    v, p = config.vehicle, config.passive
    ms, mu, ks, bs, kt, bt = (v.corner_static_mass_kg, v.unsprung_mass_kg, p.spring_stiffness_n_m,
                              p.damping_n_s_m, v.tire_stiffness_n_m, v.tire_damping_n_s_m)
    a = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [-ks / ms, ks / ms, -bs / ms, bs / ms],
                  [ks / mu, -(ks + kt) / mu, bs / mu, -(bs + bt) / mu]])
    root = next(r for r in np.linalg.eigvals(a) if r.imag > 0)   # body and wheel bouncing on the tire
    heave = next(m for m in vehicle_modes(config) if m.name == "heave")
    assert heave.undamped_hz == pytest.approx(abs(root) / (2 * np.pi), rel=1e-6)
    assert heave.damped_hz == pytest.approx(root.imag / (2 * np.pi), rel=1e-6)
    assert heave.damping_ratio == pytest.approx(-root.real / abs(root), rel=1e-6)


def test_modes_command_json(tmp_path, capsys):
    out = tmp_path / "modes.json"
    assert main(["modes", "--axles", "3", "--json", str(out)]) == 0
    payload = json.loads(out.read_text())
    assert {"name", "undamped_hz", "damped_hz", "damping_ratio"} <= set(payload["modes"][0])
    assert sum(m["multiplicity"] for m in payload["undamped_modes"]) == 9  # coincident modes are one entry
    # every eigenvalue of the 18-state first-order system once: a complex pair is one mode of two roots
    assert sum(m["multiplicity"] * (2 if m["damped_hz"] > 0 else 1) for m in payload["modes"]) == 18
    names = [m["name"] for m in payload["undamped_modes"]]
    assert {"heave", "pitch", "roll"} <= set(names)
    assert "Damped modes" in capsys.readouterr().out
    assert main(["modes", "--axles", "7"]) == 2
    assert "--axles = 7" in capsys.readouterr().err


@pytest.mark.parametrize("axles", [2, 3, 4, 5, 6])
def test_mode_labels_are_unique_and_say_what_tells_them_apart(axles):
    """No "#2" labels: 2N - 3 wheel patterns leave the body still (orthogonal to the three columns of
    T), share one frequency and are one entry; the wheel's slow and fast real roots are named so."""
    config = load_config(axles=axles)
    damped, undamped = vehicle_modes(config), undamped_modes(config)
    for names in ([m.name for m in damped], [n for n, _ in undamped]):
        assert len(names) == len(set(names)), names
        assert not any("#" in n for n in names)
    at_rest = [m for m in damped if m.name.startswith("wheel hop with the body at rest")]
    assert [m.multiplicity for m in at_rest] == [2 * axles - 3] * 2
    assert ["slow" in at_rest[0].name, "fast" in at_rest[1].name] == [True, True]
    assert at_rest[0].undamped_hz < at_rest[1].undamped_hz
