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
    import rclpy
    from rclpy.parameter import Parameter
    from vehicle_dcc_msgs.msg import StrokeReference, ValveCommand

    from vehicle_dcc import topics
    from vehicle_dcc.ros.nodes.common import CONTROL_QOS
    from vehicle_dcc.ros.nodes.corner_controller import CornerControllerNode

    monkeypatch.setenv(KEY_ENV, KEY.hex())
    node = CornerControllerNode("l1", context=rclpy_context,
                                parameter_overrides=[Parameter("corner", value="l1"), Parameter("mode", value="servo")])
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
    assert node._latency == 1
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
    node.run_steps = 3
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
