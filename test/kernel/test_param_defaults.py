"""Defaults have one home, vehicle_dcc/params.py: the shipped base files restate none of them differently.

config/vehicle_dcc.yaml lists every parameter with its code default (test_params.py); the multi-axle files
name only what differs from those defaults, and exactly the keys below, so a default changed in the code
or a value edited in a file cannot drift apart unseen.
"""
import pytest

from vehicle_dcc.params import ProjectConfig, default_params_file, load_config, nested_from_params_file

# What a multi-axle variant changes: the layout and the body (tools/make_axle_configs.py, docs/physics.md) and the
# two corner gains those files kept when the 3-axle corner was redesigned (their comment says why).
LAYOUT = {"vehicle.axle_positions_m", "vehicle.body_mass_kg", "vehicle.pitch_inertia_kg_m2",
          "vehicle.roll_inertia_kg_m2"}
KEPT_GAINS = {"force_loop.crossover_rad_s", "force_loop.integral_rate_1_s"}


def _named(path) -> set[str]:
    return {f"{section}.{key}" for section, values in nested_from_params_file(path).items() for key in values}


@pytest.mark.parametrize("axles", [2, 4, 5, 6])
def test_a_multi_axle_file_names_only_what_differs_from_the_defaults(axles):
    """Mutation: restate a default in config/vehicle_dcc_4axle.yaml (tire_stiffness_n_m: 1.9e6), or set the code
    default of force_loop.crossover_rad_s to 128 -> the file restates a default."""
    path = default_params_file(axles)
    defaults = ProjectConfig().to_flat()
    loaded = load_config(axles=axles).to_flat()
    named = _named(path)
    assert named == LAYOUT | KEPT_GAINS, sorted(named ^ (LAYOUT | KEPT_GAINS))
    restated = sorted(name for name in named if loaded[name] == defaults[name])
    assert restated == [], f"{path.name} restates the default of {restated}"
    assert len(loaded["vehicle.axle_positions_m"]) == axles

