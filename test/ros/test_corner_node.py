"""The corner_controller node's own logic, driven in process (no DDS traffic): messages are handed
to its callbacks as the executor would hand them over."""
import pytest

from vehicle_dcc.bus.secoc import ACCEPTED, KEY_ENV, STALE, reference_mac
from vehicle_dcc.params import load_config
from vehicle_dcc.ros.nodes.common import period_ns, step_stamp
from vehicle_dcc.ros.nodes.convert import measurement_messages, reference_message, stamp
from vehicle_dcc.signals import CornerMeasurement, StrokeReferenceSample

KEY = bytes(range(32))


@pytest.fixture
def servo_corner(rclpy_context, monkeypatch):
    yield from _servo_corner(rclpy_context, monkeypatch, "wait")


@pytest.fixture
def holding_corner(rclpy_context, monkeypatch):
    """A servo corner as a real-time run starts it (launch: late_reference:=hold)."""
    yield from _servo_corner(rclpy_context, monkeypatch, "hold")


def _servo_corner(rclpy_context, monkeypatch, late_reference: str):
    import rclpy
    from rclpy.parameter import Parameter
    from vehicle_dcc_msgs.msg import StrokeReference, ValveCommand

    from vehicle_dcc import topics
    from vehicle_dcc.ros.nodes.common import CONTROL_QOS
    from vehicle_dcc.ros.nodes.corner_controller import CornerControllerNode

    monkeypatch.setenv(KEY_ENV, KEY.hex())
    node = CornerControllerNode("l1", context=rclpy_context,
                                parameter_overrides=[Parameter("corner", value="l1"), Parameter("mode", value="servo"),
                                                     Parameter("late_reference", value=late_reference)])
    # a central node in the graph (the corner waits for references only while one is there)
    central = rclpy.create_node("mpid_controller", context=rclpy_context)
    central.create_publisher(StrokeReference, topics.corner_stroke_reference("l1"), CONTROL_QOS)
    # and a plant reading the valve (a corner holds its first answer until its readers matched its writers)
    plant = rclpy.create_node("plant_sim", context=rclpy_context)
    plant.create_subscription(ValveCommand, topics.corner_valve_current("l1"), lambda _: None, CONTROL_QOS)
    try:
        assert node.reference_sub.get_publisher_count() == 1  # same participant: known at once
        assert node.valve_pub.get_subscription_count() == 1
        yield node
    finally:
        plant.destroy_node()
        central.destroy_node()
        node.destroy_node()


def sensors(node, step: int) -> None:
    """The plant's pressure and stroke samples of ``step`` reaching the corner."""
    t = stamp(step_stamp(step, period_ns(load_config())))
    m = CornerMeasurement(step=step, cap_pressure_pa=6.0e6, rod_pressure_pa=2.0e6, stroke_m=0.0, stroke_rate_m_s=0.0)
    pressures, stroke = measurement_messages(m, "l1", t)
    node._on_pressure(pressures)
    node._on_stroke(stroke)


def reference(node, step: int, freshness: int) -> None:
    """The central node's signed stroke reference for ``step`` reaching the corner."""
    sample = StrokeReferenceSample(step, 0.001 * step, 0.0, 0.0)
    msg = reference_message(sample, "l1", stamp(step_stamp(step, period_ns(load_config()))), freshness)
    msg.mac = list(reference_mac(KEY, "l1", sample, freshness))
    node._on_reference(msg)


def test_the_first_answer_waits_for_the_plant_to_match_the_valve_writer(servo_corner, rclpy_context):
    """Without a reader on its valve topic the corner does not answer step 0 (it would be lost to it);
    the fixture's plant reader is there, so here it answers. recorders = 1 asks for one more reader."""
    servo_corner.recorders = 1
    sensors(servo_corner, 0)
    reference(servo_corner, 0, 1)
    assert servo_corner._last_step == -1, "answered before the recorder matched"
    servo_corner.recorders = 0
    sensors(servo_corner, 0)  # the plant's re-send retries the answer
    assert servo_corner._last_step == 0


def test_a_servo_corner_that_is_behind_accepts_the_reference_of_the_newest_sensor_step(servo_corner):
    """Real time: the sensors (and the references) run ahead of a corner that is still busy. The
    reference from the step just sampled is fresh; judged against the last step the corner answered
    (the defect of issue 12 item 4) it was rejected as stale. With the CAN timing the reference
    tagged k is applied at step k + 1 (mpid.reference_latency_steps = 1)."""
    node = servo_corner
    assert node._policy.latency == 1
    sensors(node, 0)
    reference(node, 0, freshness=1)
    assert node._last_step == 0  # answered step 0 (the initial reference; reference 0 was the handshake)
    sensors(node, 1)
    assert node._last_step == 1  # step 1 applies reference 0, already here: no wait
    for k in (2, 3, 4):  # three samples arrive before any reference: the corner waits for reference 1
        sensors(node, k)
    assert node._last_step == 1
    reference(node, 3, freshness=4)
    assert node.verifier.counts[STALE] == 0 and node.verifier.counts[ACCEPTED] == 2
    assert node._last_step == 4  # answered the newest step with the reference made for it
    # the slack is max_age_steps behind the newest sensor step, counted from the step that applies it:
    sensors(node, 5)
    sensors(node, 6)
    reference(node, 3, freshness=5)  # applied at 4: two behind the newest sensor step 6
    assert node.verifier.counts[STALE] == 1
    reference(node, 7, freshness=6)  # from an IMU sample not yet taken
    assert node.verifier.counts[STALE] == 2
    reference(node, 4, freshness=7)  # applied at 5: one behind, still usable
    assert node.verifier.counts[ACCEPTED] == 3 and node._last_step == 5


def test_in_lockstep_a_reference_before_its_sensor_sample_is_fresh(servo_corner):
    """The central node may answer the IMU of step k before the corner has step k's sensors."""
    node = servo_corner
    sensors(node, 0)
    reference(node, 0, freshness=1)
    reference(node, 1, freshness=2)
    sensors(node, 1)
    assert node.verifier.counts == {ACCEPTED: 2, "forged": 0, "replayed": 0, STALE: 0}
    assert node._last_step == 1


def test_the_last_step_waits_for_its_own_reference_so_the_plant_knows_all_were_sent(servo_corner):
    """With run_steps known, the last answer waits for the reference tagged with the last step (never
    applied): the closing handshake that lets the plant wait for a recorder to have every reference."""
    node = servo_corner
    node._policy.run_steps = node._intake.run_steps = 3
    sensors(node, 0)
    reference(node, 0, freshness=1)
    sensors(node, 1)
    assert node._last_step == 1
    sensors(node, 2)
    reference(node, 1, freshness=2)  # the one step 2 applies: not yet enough
    assert node._last_step == 1
    reference(node, 2, freshness=3)
    assert node._last_step == 2


def test_in_lockstep_step_k_applies_the_reference_of_step_k_minus_1_and_never_waits_for_its_own(servo_corner):
    """The CAN timing, step by step: step 0 waits for reference 0 (the handshake) but applies the nominal
    stroke at rest; step k applies reference k - 1, whether or not reference k is already there. The
    answers are those of a fresh CornerController fed the same, bit for bit."""
    from vehicle_dcc.control import CornerController, initial_reference

    node = servo_corner
    law = CornerController("l1", load_config(), "servo")
    sensors(node, 0)
    assert node._last_step == -1  # waits for the central node's first reference
    reference(node, 0, freshness=1)
    assert node._last_step == 0
    m = CornerMeasurement(step=0, cap_pressure_pa=6.0e6, rod_pressure_pa=2.0e6, stroke_m=0.0, stroke_rate_m_s=0.0)
    expected = [law.update(m, initial_reference(0)).current_a]
    assert node._last_answer[2].current_a == expected[0]
    for k in range(1, 6):
        sensors(node, k)  # reference k - 1 is here: answered at once, before reference k exists
        assert node._last_step == k
        expected.append(law.update(CornerMeasurement(k, 6.0e6, 2.0e6, 0.0, 0.0),
                                   StrokeReferenceSample(k - 1, 0.001 * (k - 1), 0.0, 0.0)).current_a)
        assert node._last_answer[2].current_a == expected[k], k
        reference(node, k, freshness=k + 1)
    assert node.verifier.counts == {ACCEPTED: 6, "forged": 0, "replayed": 0, STALE: 0}
    assert node._last_step == 5  # reference 5 waits for step 6
    assert set(node._references) == {5}


def _measurement(k: int) -> CornerMeasurement:
    return CornerMeasurement(step=k, cap_pressure_pa=6.0e6, rod_pressure_pa=2.0e6, stroke_m=0.0, stroke_rate_m_s=0.0)


def test_in_real_time_a_step_whose_reference_is_late_applies_the_newest_one_and_counts_it(holding_corner):
    """late_reference = hold (real time): step 2's sensors come before reference 1, so step 2 is answered
    at once with reference 0, the newest the corner has, and counted as late; reference 1 then comes, is
    accepted (SecOC: authentic, fresh), counted as come after its step, and answers nothing again; step 3's
    own reference 2 is late too, and it holds reference 1, the newest by then. Every answer is that of a
    fresh CornerController fed the references the corner applied, bit for bit."""
    from vehicle_dcc.control import CornerController, initial_reference

    node = holding_corner
    law = CornerController("l1", load_config(), "servo")
    sensors(node, 0)
    assert node._last_step == -1, "step 0 is the handshake: it waits for reference 0 in real time too"
    reference(node, 0, freshness=1)
    expected = {0: law.update(_measurement(0), initial_reference(0)).current_a}
    sensors(node, 1)  # reference 0 is here: on time
    expected[1] = law.update(_measurement(1), StrokeReferenceSample(0, 0.0, 0.0, 0.0)).current_a
    assert (node._last_step, node._policy.late_references) == (1, 0)
    sensors(node, 2)  # reference 1 is late: reference 0 is held
    assert node._last_step == 2 and node._policy.late_references == 1 and node._policy.late_reference_steps == [2]
    expected[2] = law.update(_measurement(2), StrokeReferenceSample(0, 0.0, 0.0, 0.0)).current_a
    assert node._last_answer[2].current_a == expected[2]
    published = []
    node.valve_pub.publish = published.append  # what the corner sends from here on
    reference(node, 1, freshness=2)  # too late for step 2: kept, not answered with
    assert published == [] and node._policy.references_after_answer == 1
    sensors(node, 3)  # reference 2 late as well: reference 1 is the newest now
    expected[3] = law.update(_measurement(3), StrokeReferenceSample(1, 0.001, 0.0, 0.0)).current_a
    assert (node._last_step, node._policy.late_references, node._policy.late_reference_steps) == (3, 2, [2, 3])
    assert node._last_answer[2].current_a == expected[3]
    reference(node, 2, freshness=3)  # too late for step 3: counted too
    reference(node, 3, freshness=4)
    sensors(node, 4)  # on time again
    expected[4] = law.update(_measurement(4), StrokeReferenceSample(3, 0.003, 0.0, 0.0)).current_a
    assert (node._last_step, node._policy.late_references) == (4, 2)
    assert node._last_answer[2].current_a == expected[4]
    assert len(published) == 2  # one answer per step, none for a late reference
    assert node.verifier.counts == {ACCEPTED: 4, "forged": 0, "replayed": 0, STALE: 0}
    totals = node.totals()
    assert (totals["late_reference"], totals["late_references"], totals["references_after_answer"]) == ("hold", 2, 2)


def test_holding_never_lets_an_old_or_replayed_reference_in(holding_corner):
    """SecOC still judges every reference that comes: a replayed one (old freshness) is rejected and not
    held; and a held reference older than reference_timeout_s is none: the step gets no reference
    (FAULT_REFERENCE_LOST, valve at null), as when the central node is silent, not an old set-point."""
    from vehicle_dcc.signals import FAULT_REFERENCE_LOST

    node = holding_corner
    sensors(node, 0)
    reference(node, 0, freshness=5)
    sensors(node, 1)
    reference(node, 1, freshness=5)  # a replay of freshness 5: rejected, nothing stored
    assert node.verifier.counts["replayed"] == 1 and 1 not in node._references
    sensors(node, 2)  # holds reference 0 (the replayed 1 is not the newest: it was never accepted)
    assert node._last_step == 2 and node._policy.applied_reference.step == 0
    assert node._last_answer[2].faults & FAULT_REFERENCE_LOST == 0
    steps_in_timeout = round(node.reference_timeout_s * 1e9 / node._period_ns)
    late = steps_in_timeout + 2  # reference 0 is then older than reference_timeout_s
    sensors(node, late)
    assert node._last_step == late
    assert node._last_answer[2].faults & FAULT_REFERENCE_LOST and node._last_answer[2].current_a == 0.0


def test_in_lockstep_a_late_reference_is_waited_for_not_held(servo_corner):
    """late_reference = wait (the default, lockstep): the step waits for its own reference, as the
    in-process engine assumes, so the graph stays bit-identical to it."""
    node = servo_corner
    sensors(node, 0)
    reference(node, 0, freshness=1)
    sensors(node, 1)
    sensors(node, 2)
    assert node._last_step == 1 and node._policy.late_references == 0
    reference(node, 1, freshness=2)
    assert node._last_step == 2


def test_a_rejected_reference_flags_the_next_answer_only(servo_corner):
    """SecOC rejects a forged reference; the answer after it carries FAULT_REFERENCE_REJECTED (through the law's
    output guard, SafeCornerLaw.flag) and the one after that does not."""
    from vehicle_dcc.signals import FAULT_REFERENCE_REJECTED

    node = servo_corner
    sensors(node, 0)
    forged = reference_message(StrokeReferenceSample(0, 0.0, 0.0, 0.0), "l1", stamp((0, 0)), 1)
    forged.mac = [0] * len(reference_mac(KEY, "l1", StrokeReferenceSample(0, 0.0, 0.0, 0.0), 1))
    node._on_reference(forged)
    assert node.verifier.counts["forged"] == 1 and node._last_step == -1
    reference(node, 0, freshness=2)
    assert node._last_step == 0 and node._last_answer[2].faults & FAULT_REFERENCE_REJECTED
    sensors(node, 1)
    assert node._last_step == 1 and node._last_answer[2].faults & FAULT_REFERENCE_REJECTED == 0


def _law_corner(rclpy_context, mode: str):
    """A corner running law ``mode``, a plant reading its valve and someone reading its telemetry."""
    import rclpy
    from rclpy.parameter import Parameter
    from vehicle_dcc_msgs.msg import CornerTelemetry, ValveCommand

    from vehicle_dcc import topics
    from vehicle_dcc.ros.nodes.common import CONTROL_QOS
    from vehicle_dcc.ros.nodes.corner_controller import CornerControllerNode

    node = CornerControllerNode("l1", context=rclpy_context,
                                parameter_overrides=[Parameter("corner", value="l1"), Parameter("mode", value=mode)])
    plant = rclpy.create_node("plant_sim", context=rclpy_context)
    plant.create_subscription(ValveCommand, topics.corner_valve_current("l1"), lambda _: None, CONTROL_QOS)
    plant.create_subscription(CornerTelemetry, topics.corner_telemetry("l1"), lambda _: None, CONTROL_QOS)
    return node, plant


class _Constant:
    """A user's corner law: a fixed current, NaN from step 2 on (the output guard's case), telemetry by name."""

    saturated = fallback = False
    faults = 0
    actuator_force_n, force_error_n, stroke_reference_m = 1.0, 2.0, 3.0
    stroke_reference_rate_m_s, sliding_variable, disturbance_estimate = 4.0, 5.0, 6.0

    def __init__(self, corner, config) -> None:
        self.references = []

    def update_values(self, step, cap, rod, stroke, rate, reference=None):
        self.references.append(reference)
        return 0.25 if step < 2 else float("nan")


def test_mode_names_any_registered_corner_law_and_its_spec_decides_the_reference_and_the_telemetry(rclpy_context,
                                                                                                    monkeypatch):
    """The node's ``mode`` is a corner law's name (control/registry.py): a user's law runs by it; without
    ``takes_reference`` there is no reference reader, with it there is; telemetry carries the spec's mode code;
    a non-finite current goes to the valve as null with fallback and FAULT_NONFINITE_INPUT (SafeCornerLaw)."""
    from vehicle_dcc import architectures
    from vehicle_dcc.control import initial_reference, registry
    from vehicle_dcc.ros.nodes import wire
    from vehicle_dcc.signals import FAULT_NONFINITE_INPUT, MODE_DCC, MODE_SERVO

    # registered for this test only (and this file not noted as a law module for later graph runs)
    monkeypatch.setattr(registry, "_CORNER_LAWS", dict(registry._CORNER_LAWS))
    monkeypatch.setattr(architectures, "_LAW_ORIGINS", list(architectures._LAW_ORIGINS))
    register_corner_law = registry.register_corner_law
    register_corner_law("test_constant", _Constant, replace=True)
    register_corner_law("test_constant_ref", _Constant, takes_reference=True, replace=True)
    for mode, code in (("test_constant", MODE_DCC), ("test_constant_ref", MODE_SERVO)):
        node, plant = _law_corner(rclpy_context, mode)
        try:
            assert (node.reference_sub is not None) == (mode == "test_constant_ref")
            assert isinstance(node.law.law, _Constant)
            valves, telemetry = [], []
            node.valve_pub.publish, node.telemetry_pub.publish = valves.append, telemetry.append
            for k in (0, 1, 2):  # no central node in the graph: a reference law applies none, and never waits
                sensors(node, k)
            answers = [wire.read_valve_answer(v) for v in valves]
            assert [(a.step, a.current, a.fallback) for a in answers] == [(0, 0.25, False), (1, 0.25, False),
                                                                          (2, 0.0, True)]
            assert answers[2].faults & FAULT_NONFINITE_INPUT
            applied = node.law.law.references
            assert applied == ([initial_reference(0), None, None] if mode == "test_constant_ref" else [None] * 3)
            body = wire.read_body(wire.TELEMETRY, telemetry[0])
            assert (body.mode, body.actuator_force, body.disturbance_estimate, body.current) == (code, 1.0, 6.0, 0.25)
        finally:
            plant.destroy_node()
            node.destroy_node()


def test_an_unknown_mode_is_one_error_line_naming_it(rclpy_context):
    from vehicle_dcc.errors import ConfigError

    with pytest.raises(ConfigError, match="mode = 'no_such_law': not a registered corner law"):
        _law_corner(rclpy_context, "no_such_law")
