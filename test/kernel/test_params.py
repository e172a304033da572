"""The one parameter loader: built-in defaults, overrides, and bad input that names the field."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vehicle_dcc.errors import ConfigError
from vehicle_dcc.params import config_from_flat, load_config, parameter_schema


def test_builtin_config_is_the_papers_table_1():
    cfg = load_config()
    assert cfg.axles == 3
    assert cfg.vehicle.body_mass_kg == 33000.0
    assert cfg.vehicle.corner_static_force_n == pytest.approx(55000.0)
    assert cfg.actuator.cap_area_m2 == 5.67e-3 and cfg.actuator.rod_area_m2 == 1.25e-3
    assert list(cfg.vehicle.geometry.x_m) == [1.8875, 1.8875, -1.0625, -1.0625, -2.7125, -2.7125]
    assert cfg.dcc.smc_alpha2 == pytest.approx(2.0 / 3.0)


def test_the_centralized_references_are_one_can_cycle_late_by_default():
    """The prototype's timing (docs/controllers.md): references from cycle k's IMU applied in cycle k+1."""
    assert load_config().mpid.reference_latency_steps == 1


def test_flat_round_trip_gives_the_same_config():
    cfg = load_config()
    assert config_from_flat(cfg.to_flat()) == cfg


def _write(tmp_path, body):
    path = tmp_path / "p.yaml"
    path.write_text(body)
    return path


@pytest.mark.parametrize("body, named", [
    ("/**:\n  ros__parameters:\n    vehicle:\n      body_mass_kg: -5.0\n", "vehicle.body_mass_kg"),
    ("/**:\n  ros__parameters:\n    vehicle:\n      body_mas_kg: 5.0\n", "body_mas_kg"),
    ("/**:\n  ros__parameters:\n    vehicel:\n      body_mass_kg: 5.0\n", "vehicel"),
    ("/**:\n  ros__parameters:\n    actuator:\n      stroke_max_m: 0.5\n", "actuator.stroke_max_m"),
    ("/**:\n  ros__parameters:\n    simulation:\n      substeps: 2.5\n", "simulation.substeps"),
    ("/**:\n  ros__parameters:\n    dcc:\n      smc_k1: .nan\n", "dcc.smc_k1"),
    ("/**:\n  ros__parameters:\n    dcc:\n      observer_gains: [1, 2]\n", "dcc.observer_gains"),
    ("/**:\n  ros__parameters:\n    vehicle:\n      axle_positions_m: [1.0, 2.0]\n", "vehicle.axle_positions_m"),
    ("/**:\n  ros__parameters:\n    vehicle:\n      tire_stiffness_n_m: 'stiff'\n", "vehicle.tire_stiffness_n_m"),
    ("/**:\n  ros__parameters:\n    mpid:\n      reference_latency_steps: -1\n", "mpid.reference_latency_steps"),
    ("/**:\n  ros__parameters:\n    mpid:\n      reference_latency_steps: 0.5\n", "mpid.reference_latency_steps"),
    ("plant_simm:\n  ros__parameters: {}\n", "plant_simm"),
    ("/**: [1, 2\n", "not valid YAML"),
])
def test_bad_parameter_files_are_rejected_naming_the_field(tmp_path, body, named):
    with pytest.raises(ConfigError, match=named.replace(".", r"\.").replace("[", r"\[")):
        load_config(_write(tmp_path, body))


def test_missing_parameter_file_is_a_clear_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read parameter file"):
        load_config(tmp_path / "nope.yaml")


def test_yaml_exponents_without_sign_are_numbers(tmp_path):
    cfg = load_config(_write(tmp_path, "/**:\n  ros__parameters:\n    vehicle:\n      tire_stiffness_n_m: 2e6\n"))
    assert cfg.vehicle.tire_stiffness_n_m == 2e6


FLOAT_PARAMS = sorted(name for name, (default, _) in parameter_schema().items()
                      if isinstance(default, float))


@settings(max_examples=300, deadline=None)
@given(name=st.sampled_from(FLOAT_PARAMS),
       value=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=5), st.booleans(),
                       st.none(), st.lists(st.floats(), max_size=2)))
def test_any_value_for_any_parameter_is_accepted_validly_or_rejected_by_name(name, value):
    """Property: a loaded config holds only finite, in-range values; a rejection names the parameter."""
    try:
        cfg = config_from_flat({name: value})
    except ConfigError as err:
        assert name.split(".")[0] in str(err)
        return
    section, key = name.split(".")
    loaded = getattr(getattr(cfg, section), key)
    assert isinstance(loaded, float) and math.isfinite(loaded)


def test_two_runs_never_claim_the_same_domain(tmp_path, monkeypatch):
    from vehicle_dcc.ros.env import CLAIMED_ENV, DomainClaim

    monkeypatch.delenv(CLAIMED_ENV, raising=False)  # no enclosing claim: this test plays two separate runs

    with DomainClaim(lock_dir=str(tmp_path)) as first, DomainClaim(lock_dir=str(tmp_path)) as second:
        assert first.domain_id != second.domain_id
        with pytest.raises(ConfigError, match=f"ROS_DOMAIN_ID = {first.domain_id}: another vehicle_dcc run"):
            with DomainClaim(first.domain_id, lock_dir=str(tmp_path)):
                pass
    with DomainClaim(first.domain_id, lock_dir=str(tmp_path)) as again:  # released on exit
        assert again.domain_id == first.domain_id


def test_every_default_in_params_py_is_the_value_the_shipped_file_gives():
    """A node started without --params-file, and a section an overlay leaves out, get the dataclass defaults;
    the shipped config/vehicle_dcc.yaml names every parameter itself. The two must not drift apart (they
    did: four DCC and timing defaults were the paper's set while the file shipped the recommended ones)."""
    from vehicle_dcc.params import ProjectConfig, default_params_file, nested_from_params_file

    shipped = nested_from_params_file(default_params_file())
    named = {f"{section}.{key}" for section, values in shipped.items() for key in values}
    defaults = ProjectConfig().to_flat()
    assert named == set(defaults), sorted(named ^ set(defaults))  # the file names every parameter, no other
    loaded = load_config().to_flat()
    assert {k: (v, loaded[k]) for k, v in defaults.items() if v != loaded[k]} == {}
