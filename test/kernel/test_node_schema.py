"""The nodes' own parameters (params.NODE_LOCAL_PARAMETERS) and the read trace that derives what each node
declares of the project schema (params.traced_reads, sim.batch.NODE_PARAMETERS)."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vehicle_dcc.errors import ConfigError
from vehicle_dcc.params import (ALL_SECTIONS, NODE_LOCAL_GROUPS, NODE_LOCAL_PARAMETERS, NODE_OWN_READS, ParameterSpec,
                                TracedConfig, in_schema_order, load_config, node_local_specs, parameter_specs,
                                traced_reads)

ROLES = ("plant_sim", "corner_controller", "mpid_controller", "imu_logger", "traffic_meter")


def test_every_role_and_group_is_known_and_no_role_declares_a_name_twice():
    assert set(NODE_LOCAL_GROUPS) == set(ROLES)
    for role, groups in NODE_LOCAL_GROUPS.items():
        assert set(groups) <= set(NODE_LOCAL_PARAMETERS) - set(ROLES), role
        names = [spec.name for key in (role, *groups) for spec in NODE_LOCAL_PARAMETERS[key]]
        assert len(names) == len(set(names)), f"{role} declares a name twice"
        assert not any("." in n for n in names), "a node-local name never looks like a project section.field"


@pytest.mark.parametrize("spec", [s for specs in NODE_LOCAL_PARAMETERS.values() for s in specs], ids=lambda s: s.name)
def test_every_node_local_default_passes_its_own_check(spec):
    """Mutation: a default outside its range (reference_timeout_s 0.0) or its choices."""
    assert spec.check(spec.default) == spec.default
    assert spec.description and spec.kind in (bool, int, float, str, tuple)
    if spec.kind is tuple:
        assert spec.item_kind in (int, str)


@pytest.mark.parametrize("key, name, value, words", [
    ("corner_controller", "reference_timeout_s", 0.0, "reference_timeout_s = 0.0: must be > 0"),
    ("corner_controller", "delay_s", -1.0, "delay_s = -1.0: must be >= 0"),
    ("corner_controller", "late_reference", "soon", "late_reference = 'soon': must be one of wait, hold"),
    ("corner_controller", "corner", 3.0, "corner = 3.0: expected a string (parameter of node n)"),
    ("corner_controller", "mode", True, "mode = True: expected a string (parameter of node n)"),
    ("corner_controller", "newest_sample_only", 1, "newest_sample_only = 1: expected true or false"),
    ("plant_sim", "timing", "fast", "timing = 'fast': must be one of lockstep, realtime"),
    ("plant_sim", "faults", "nan:l1@1", "faults = 'nan:l1@1': expected a list of strings"),
    ("plant_sim", "faults", ["nan:l1@1", True], "faults = ['nan:l1@1', True]: expected a list of strings"),
    ("imu_logger", "receive_time", "wall", "receive_time = 'wall': must be one of node, clock"),
    ("imu_logger", "max_bag_size_bytes", 1.5, "max_bag_size_bytes = 1.5: expected a whole number"),
    ("outside_readers", "observers", -1, "observers = -1: must be >= 0"),
    ("bus_impairment", "bus_loss_probability", 1.0, "bus_loss_probability = 1.0: must be < 1"),
    ("bus_impairment", "bus_loss_probability", math.nan, "bus_loss_probability = nan: must be >= 0"),
    ("rt_scheduling", "rt_priority", 100, "rt_priority = 100: must be <= 99"),
    ("traffic_meter", "axles", 7, "axles = 7: must be <= 6"),
])
def test_a_bad_node_local_value_is_one_line_naming_it(key, name, value, words):
    with pytest.raises(ConfigError) as err:
        node_local_specs(key)[name].check(value, where="parameter of node n")
    assert words in str(err.value) and "\n" not in str(err.value)


def test_an_integer_for_a_number_is_that_number_for_a_string_its_text_and_a_tuple_a_list():
    """`-p cpu_affinity:=1` reaches the node as the integer 1 (ROS reads the value as YAML). Mutation: the
    integer refused (as before: every single-CPU affinity stopped the node)."""
    assert node_local_specs("rt_scheduling")["cpu_affinity"].check(1) == "1"
    assert node_local_specs("corner_controller")["sensor_timeout_s"].check(2) == 2.0
    assert isinstance(node_local_specs("corner_controller")["sensor_timeout_s"].check(2), float)
    assert node_local_specs("fault_holds")["hold_at_steps"].check((3, 5)) == [3, 5]
    assert node_local_specs("plant_sim", with_groups=True).keys() >= {"timing", "rt_priority", "hold_at_steps"}
    with pytest.raises(ConfigError, match="no such role or group"):
        node_local_specs("plant")


def test_project_specs_carry_the_unit_their_description_states():
    """Mutation: _unit_of reads an index ("u[k]") as a unit, or keeps a list's [low, high]."""
    from vehicle_dcc.params import _unit_of

    assert _unit_of("delay [s] of u[k]") == "s" and _unit_of("band [low, high]") == ""
    specs = parameter_specs()
    assert specs["sensors.pressure_adc_bits"].unit == "bit"
    assert specs["vehicle.body_mass_kg"].unit == "kg"
    assert specs["vehicle.axle_positions_m"].unit == "m"
    assert specs["force_loop.adaptation_band_rad_s"].unit == "rad/s"
    assert specs["simulation.command_delay_samples"].unit == "samples"
    assert specs["dcc.stiffness"].unit == "N per impedance stroke unit"
    assert ParameterSpec("x", 1.0, "no unit here").unit == ""


def test_a_trace_records_fields_properties_resolve_and_a_whole_config_counts_as_everything():
    config = load_config()
    reads: set[str] = set()
    traced = TracedConfig(config, reads)
    assert traced.vehicle.corner_static_force_n == config.vehicle.corner_static_force_n
    assert reads == {"vehicle.corner_static_mass_kg", "vehicle.gravity_m_s2"}
    assert traced.axles == 3 and "vehicle.axle_positions_m" in reads
    traced.to_flat()
    assert reads == set(parameter_specs())


def _law_like(config):
    """A law whose reads depend on two switches, one only reachable through the other."""
    config.simulation.control_period_s
    if config.servo.inner_loop == "nfitsmc":
        config.dcc.smc_k1
        if config.sensors.stroke_rate_output:
            config.dcc.smc_k2


def test_a_trace_follows_every_choice_it_sees_read_and_the_switches_a_branch_makes_matter():
    """Mutation: traced_reads no longer varies a choice (or true/false) parameter it saw read -> the nfitsmc
    branch's reads (and the rate-output switch read only there) go missing."""
    reads = traced_reads(_law_like, load_config())
    assert reads == {"simulation.control_period_s", "servo.inner_loop", "dcc.smc_k1", "sensors.stroke_rate_output",
                     "dcc.smc_k2"}


def test_a_variant_covers_a_numeric_switch_and_a_failing_variant_still_counts():
    def law(config):
        if config.servo.compliance_damping_n_s_m == 0.0:
            config.servo.compliance_stiffness_n_m
            raise ConfigError("this law refuses a rigid servo")

    assert traced_reads(law, load_config()) == {"servo.compliance_damping_n_s_m"}
    assert traced_reads(law, load_config(), [{"servo": {"compliance_damping_n_s_m": 0.0}}]) == {
        "servo.compliance_damping_n_s_m", "servo.compliance_stiffness_n_m"}


def test_schema_order_and_unknown_names():
    assert in_schema_order({"mpid.kp_roll", "vehicle.body_mass_kg"}) == ("vehicle.body_mass_kg", "mpid.kp_roll")
    assert len(in_schema_order(ALL_SECTIONS)) == len(parameter_specs())
    with pytest.raises(ConfigError, match="vehicle.body_mas_kg"):
        in_schema_order({"vehicle.body_mas_kg"})


def test_the_derived_node_parameters():
    """What each node declares, derived from its laws: the logger everything; the M-PID node its PI gains
    and the geometry, not a corner's; a corner the DCC and servo sections and the estimate's spool model, not
    the M-PID gains; the plant the physical sections and what it reads itself. Mutation: NODE_OWN_READS left
    out of the derivation -> the plant misses mpid.reference_latency_steps."""
    from vehicle_dcc.sim.batch import NODE_PARAMETERS

    assert set(NODE_PARAMETERS) == {"plant_sim", "corner_controller", "mpid_controller", "imu_logger"}
    assert NODE_PARAMETERS["imu_logger"] == tuple(parameter_specs())
    mpid, corner, plant = (set(NODE_PARAMETERS[r]) for r in ("mpid_controller", "corner_controller", "plant_sim"))
    assert {"mpid.kp_pitch", "mpid.ki_roll", "vehicle.axle_positions_m", "vehicle.gravity_m_s2"} <= mpid
    assert not any(n.startswith(("force_loop.", "servo.", "passive.")) for n in mpid)
    assert {n for n in parameter_specs() if n.split(".")[0] in ("dcc", "servo", "force_loop")} <= corner
    assert "actuator.spool_time_constant_s" in corner and "mpid.kp_pitch" not in corner
    assert {n for n in parameter_specs() if n.split(".")[0] in ("vehicle", "actuator", "passive", "sensors")} <= plant
    assert set(NODE_OWN_READS["plant_sim"]) <= plant and not any(n.startswith(("dcc.", "servo.")) for n in plant)
    with pytest.raises(ConfigError, match="no parameter set"):
        NODE_PARAMETERS["plant"]


LOCAL_SPECS = [s for specs in NODE_LOCAL_PARAMETERS.values() for s in specs]


@settings(max_examples=300, deadline=None)
@given(spec=st.sampled_from(LOCAL_SPECS),
       value=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-2**40, 2**40), st.booleans(),
                       st.text(max_size=5), st.none(), st.lists(st.one_of(st.integers(-5, 5), st.text(max_size=3)),
                                                                max_size=3)))
def test_any_value_for_any_node_local_parameter_is_taken_validly_or_refused_by_name(spec, value):
    """Property: what a check lets through has the parameter's type and lies in its range or choices; a refusal
    is one line that names the parameter. Mutation: ParameterSpec._scalar without its type check."""
    try:
        checked = spec.check(value)
    except ConfigError as err:
        assert str(err).startswith(f"{spec.name} = ") and "\n" not in str(err)
        return
    if spec.kind is tuple:
        assert isinstance(checked, list) and all(type(v) is spec.item_kind for v in checked)
        return
    assert type(checked) is spec.kind
    if spec.choices:
        assert checked in spec.choices
    if spec.low is not None:
        assert checked > spec.low if spec.low_open else checked >= spec.low
    if spec.high is not None:
        assert checked < spec.high if spec.high_open else checked <= spec.high
