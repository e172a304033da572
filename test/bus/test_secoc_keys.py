"""SecOC keys: what the environment may hold, a receiver with the wrong key, and a corner with
authentication off (no key in its environment: references are taken without a MAC)."""
from __future__ import annotations

import pytest

from vehicle_dcc.bus.secoc import (ACCEPTED, FORGED, KEY_ENV, MAC_BYTES, REPLAYED, ReferenceSigner, ReferenceVerifier,
                                   key_from_environment, new_run_key)
from vehicle_dcc.errors import ConfigError

KEY = bytes(range(32))


def test_a_missing_or_empty_key_means_authentication_off():
    assert key_from_environment({}) is None
    assert key_from_environment({KEY_ENV: ""}) is None


@pytest.mark.parametrize("length", [16, 32, 64])
def test_a_hex_key_of_16_bytes_or_more_is_taken_as_written(length):
    key = bytes((7 * i + 3) % 256 for i in range(length))
    assert key_from_environment({KEY_ENV: key.hex()}) == key


@pytest.mark.parametrize("text, named", [
    ((b"k" * 15).hex(), "15 bytes"), ("00", "1 bytes"), ("zz" * 16, "hexadecimal"), ("abc", "hexadecimal")])
def test_a_short_or_non_hex_key_is_one_config_error_naming_the_variable(text, named):
    with pytest.raises(ConfigError) as err:
        key_from_environment({KEY_ENV: text})
    assert KEY_ENV in str(err.value) and named in str(err.value)


def test_run_keys_are_32_fresh_bytes():
    a, b = new_run_key(), new_run_key()
    assert len(a) == len(b) == 32 and a != b


def test_frames_signed_with_another_key_are_rejected_counted_and_leave_the_freshness_alone():
    verifier = ReferenceVerifier(KEY, "l1")
    intruder = ReferenceSigner(bytes(reversed(KEY)), "l1")
    for freshness in (1, 2, 3):
        assert verifier.check_values(4, 0.01, 0.0, 0.0, freshness, intruder.mac(4, 0.01, 0.0, 0.0, freshness),
                                     4) == FORGED
    assert verifier.counts == {ACCEPTED: 0, FORGED: 3, REPLAYED: 0, "stale": 0} and verifier.last_freshness == -1
    # the rightful sender, even with a freshness the forgeries used, is accepted
    own = ReferenceSigner(KEY, "l1")
    assert verifier.check_values(4, 0.01, 0.0, 0.0, 1, own.mac(4, 0.01, 0.0, 0.0, 1), 4) == ACCEPTED
    # a MAC of the wrong corner, a truncated one and an empty one are forged too
    other_corner = ReferenceSigner(KEY, "r1").mac(4, 0.01, 0.0, 0.0, 2)
    for mac in (other_corner, own.mac(4, 0.01, 0.0, 0.0, 2)[:MAC_BYTES - 1], b""):
        assert verifier.check_values(4, 0.01, 0.0, 0.0, 2, mac, 4) == FORGED
    assert verifier.counts[FORGED] == 6 and verifier.counts[ACCEPTED] == 1 and verifier.last_freshness == 1


def _corner(rclpy_context, monkeypatch, key: bytes | None):
    import rclpy
    from rclpy.parameter import Parameter
    from vehicle_dcc_msgs.msg import StrokeReference, ValveCommand

    from vehicle_dcc import topics
    from vehicle_dcc.ros.nodes.common import CONTROL_QOS
    from vehicle_dcc.ros.nodes.corner_controller import CornerControllerNode

    if key is None:
        monkeypatch.delenv(KEY_ENV, raising=False)
    else:
        monkeypatch.setenv(KEY_ENV, key.hex())
    node = CornerControllerNode("l1", context=rclpy_context,
                                parameter_overrides=[Parameter("corner", value="l1"), Parameter("mode", value="servo")])
    central = rclpy.create_node("mpid_controller", context=rclpy_context)
    central.create_publisher(StrokeReference, topics.corner_stroke_reference("l1"), CONTROL_QOS)
    plant = rclpy.create_node("plant_sim", context=rclpy_context)
    plant.create_subscription(ValveCommand, topics.corner_valve_current("l1"), lambda _: None, CONTROL_QOS)
    return node, (plant, central, node)


def _step0(node, mac: bytes) -> None:
    """Step 0's sensor sample and the central node's reference for it, as the executor hands them over."""
    from vehicle_dcc.params import load_config
    from vehicle_dcc.ros.nodes.common import period_ns, step_stamp
    from vehicle_dcc.ros.nodes.convert import measurement_messages, reference_message, stamp
    from vehicle_dcc.signals import CornerMeasurement, StrokeReferenceSample

    t = stamp(step_stamp(0, period_ns(load_config())))
    pressures, stroke = measurement_messages(CornerMeasurement(0, 6.0e6, 2.0e6, 0.0, 0.0), "l1", t)
    node._on_pressure(pressures)
    node._on_stroke(stroke)
    msg = reference_message(StrokeReferenceSample(0, 0.002, 0.0, 0.0), "l1", t, 1)
    msg.mac = list(mac)
    node._on_reference(msg)


def test_with_authentication_off_a_corner_takes_an_unsigned_reference(rclpy_context, monkeypatch):
    node, nodes = _corner(rclpy_context, monkeypatch, None)
    try:
        assert node.verifier is None
        _step0(node, b"")
        assert node._last_step == 0 and node._references[0].stroke_m == 0.002
    finally:
        for n in nodes:
            n.destroy_node()


def test_with_a_key_the_same_unsigned_or_wrongly_keyed_reference_is_rejected_and_counted(rclpy_context,
                                                                                         monkeypatch):
    node, nodes = _corner(rclpy_context, monkeypatch, KEY)
    try:
        _step0(node, b"")
        _step0(node, ReferenceSigner(bytes(32), "l1").mac(0, 0.002, 0.0, 0.0, 1))
        assert node.verifier.counts[FORGED] == 2 and node.verifier.counts[ACCEPTED] == 0
        assert node._last_step == -1 and 0 not in node._references  # nothing applied, no answer
        _step0(node, ReferenceSigner(KEY, "l1").mac(0, 0.002, 0.0, 0.0, 1))
        assert node.verifier.counts[ACCEPTED] == 1 and node._last_step == 0
    finally:
        for n in nodes:
            n.destroy_node()
