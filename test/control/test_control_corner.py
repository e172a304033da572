"""The corner controller and M-PID interfaces: signs, per-sample integral, and safe outputs."""
from __future__ import annotations

import math

import pytest

from vehicle_dcc.control import CornerController, MpidController
from vehicle_dcc.errors import ConfigError
from vehicle_dcc.params import builtin_overlay, ideal_actuator_config, load_config
from vehicle_dcc.signals import (FAULT_NONFINITE_INPUT, FAULT_REFERENCE_LOST, FAULT_REFERENCE_REJECTED,
                                 FAULT_STALE_INPUT, CornerMeasurement, ImuSample, StrokeReferenceSample,
                                 quaternion_from_pitch_roll)

# The stroke-servo cascade's unit (impedance rule -> stroke servo); the velocity-compensated corner's are
# test_force_loop.py and the two at the end of this file.
CFG = ideal_actuator_config(builtin_overlay("stroke_servo_corners"))
SHIPPED = load_config()
A1, A2 = CFG.actuator.cap_area_m2, CFG.actuator.rod_area_m2


def measurement(step, force_n=55000.0, stroke=0.0, rate=0.0):
    p2 = 12.5e6
    return CornerMeasurement(step, (force_n + p2 * A2) / A1, p2, stroke, rate)


def imu(step, pitch=0.0, roll=0.0):
    return ImuSample(step, quaternion_from_pitch_roll(pitch, roll), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_dcc_force_rise_commands_retraction():
    c = CornerController("l1", CFG, "dcc")
    cmds = [c.update(measurement(k, force_n=60000.0)) for k in range(20)]
    assert cmds[-1].force_error_n == pytest.approx(5000.0)
    assert cmds[-1].stroke_reference_m < 0.0 and cmds[-1].current_a < 0.0
    assert all(not cmd.fallback and cmd.faults == 0 for cmd in cmds)


@pytest.mark.parametrize("field", ["cap_pressure_pa", "rod_pressure_pa", "stroke_m", "stroke_rate_m_s"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_holds_the_valve_at_null(field, bad):
    c = CornerController("r2", CFG, "dcc")
    for k in range(5):
        c.update(measurement(k, force_n=58000.0))
    values = measurement(5).__dict__ | {field: bad}
    cmd = c.update(CornerMeasurement(**values))
    assert cmd.current_a == 0.0 and cmd.fallback and cmd.faults & FAULT_NONFINITE_INPUT
    numbers = [v for v in cmd.__dict__.values() if isinstance(v, float)]
    assert all(math.isfinite(v) for v in numbers), "telemetry never carries NaN"
    recovered = c.update(measurement(6, force_n=58000.0))
    assert not recovered.fallback and recovered.faults == 0 and recovered.sliding_variable == 0.0


def test_first_sample_non_finite_is_safe():
    cmd = CornerController("l1", CFG, "dcc").update(CornerMeasurement(0, math.nan, 1e7, 0.0, 0.0))
    assert cmd.current_a == 0.0 and cmd.fallback and all(
        math.isfinite(v) for v in cmd.__dict__.values() if isinstance(v, float))


def test_stale_step_is_refused():
    c = CornerController("l1", CFG, "dcc")
    c.update(measurement(3))
    for step in (3, 2):
        cmd = c.update(measurement(step, force_n=70000.0))
        assert cmd.current_a == 0.0 and cmd.fallback and cmd.faults == FAULT_STALE_INPUT
    assert not c.update(measurement(4)).fallback


def test_servo_mode_without_or_with_bad_reference_is_safe():
    c = CornerController("l2", CFG, "servo")
    cmd = c.update(measurement(0))
    assert cmd.current_a == 0.0 and cmd.fallback and cmd.faults == FAULT_REFERENCE_LOST
    cmd = c.update(measurement(1), StrokeReferenceSample(1, math.nan, 0.0, 0.0))
    assert cmd.current_a == 0.0 and cmd.faults == FAULT_REFERENCE_REJECTED
    cmd = c.update(measurement(2), StrokeReferenceSample(2, 0.01, 0.0, 0.0))
    assert not cmd.fallback and cmd.current_a > 0.0 and cmd.stroke_reference_m == 0.01


def test_bad_corner_or_mode_is_a_config_error():
    with pytest.raises(ConfigError, match="l4"):
        CornerController("l4", CFG, "dcc")
    with pytest.raises(ConfigError, match="passive"):
        CornerController("l1", CFG, "passive")


def test_mpid_maps_nose_up_pitch_to_front_retract_rear_extend_and_left_up_roll_to_left_retract():
    pitch = 0.01
    refs = None
    m = MpidController(CFG)
    for k in range(50):
        refs = m.update(imu(k, pitch=pitch))
    ids = CFG.vehicle.geometry.ids
    by = dict(zip(ids, refs))
    assert by["l1"].stroke_m < 0 and by["r1"].stroke_m < 0 and by["l3"].stroke_m > 0
    m = MpidController(CFG)
    for k in range(50):
        refs = m.update(imu(k, roll=0.01))
    by = dict(zip(ids, refs))
    assert by["l1"].stroke_m < 0 < by["r1"].stroke_m


def test_mpid_integral_is_per_sample():
    """u_theta[k] = Kp e + KI * (k+1) e for a constant error e; x_d,i = x_i u_theta (before the prefilter)."""
    m = MpidController(CFG)
    pitch = 0.002
    n = 30
    for k in range(n):
        m.update(imu(k, pitch=pitch))
    assert m.pitch_sum == pytest.approx(-pitch * n)
    kp, ki = CFG.mpid.kp_pitch, CFG.mpid.ki_pitch
    x_front = CFG.vehicle.axle_positions_m[0]
    assert m._targets[0] == pytest.approx(x_front * (kp * -pitch + ki * -pitch * n))


def test_mpid_non_finite_or_stale_imu_holds():
    m = MpidController(CFG)
    m.update(imu(0, pitch=0.01))
    held = m.pitch_sum
    refs = m.update(ImuSample(1, (math.nan, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    assert m.faults & FAULT_NONFINITE_INPUT and m.pitch_sum == held
    assert all(math.isfinite(r.stroke_m) for r in refs)
    m.update(imu(1, pitch=0.01))
    m.update(imu(1, pitch=0.01))
    assert m.faults == FAULT_STALE_INPUT


@pytest.mark.parametrize("mode", ["dcc", "servo"])
def test_a_law_output_that_is_not_finite_holds_the_valve_and_recovers(mode):
    """Belt and braces: if the paper's sliding-mode law ever returned NaN/inf (overflow on absurd but
    finite input), the corner answers valve null with FAULT_NONFINITE_INPUT, keeps the observer clean and
    restarts on the next sample."""
    c = CornerController("l1", CFG.replace(servo={"inner_loop": "nfitsmc"}), mode)
    c.update(measurement(0), StrokeReferenceSample(0, 0.0, 0.0, 0.0))
    law = c.sliding_mode

    class Overflowing:
        saturated = False
        sliding_variable = 0.0

        def reset(self, error_rate):
            law.reset(error_rate)

        def update(self, *args):
            return math.nan

    c.sliding_mode = Overflowing()
    z1 = c.observer.z1
    cmd = c.update(measurement(1), StrokeReferenceSample(1, 0.0, 0.0, 0.0))
    assert cmd.current_a == 0.0 and cmd.fallback and cmd.faults & FAULT_NONFINITE_INPUT
    assert c.observer.z1 == z1, "the observer is not advanced with a non-finite current"
    c.sliding_mode = law
    recovered = c.update(measurement(2), StrokeReferenceSample(2, 0.0, 0.0, 0.0))
    assert not recovered.fallback and math.isfinite(recovered.current_a) and recovered.sliding_variable == 0.0


@pytest.mark.parametrize("mode", ["dcc", "servo"])
def test_a_servo_output_that_is_not_finite_holds_the_valve_and_recovers(mode):
    """The same guard for the flow-linearised servo (the default inner loop)."""
    c = CornerController("l1", CFG, mode)
    c.update(measurement(0), StrokeReferenceSample(0, 0.0, 0.0, 0.0))
    servo = c.servo

    class Overflowing:
        saturated = False

        def reset(self, force_n):
            servo.reset(force_n)

        def update(self, *args):
            return math.inf

    c.servo = Overflowing()
    cmd = c.update(measurement(1), StrokeReferenceSample(1, 0.0, 0.0, 0.0))
    assert cmd.current_a == 0.0 and cmd.fallback and cmd.faults & FAULT_NONFINITE_INPUT
    c.servo = servo
    recovered = c.update(measurement(2), StrokeReferenceSample(2, 0.0, 0.0, 0.0))
    assert not recovered.fallback and math.isfinite(recovered.current_a)


@pytest.mark.parametrize("mode", ["dcc", "servo"])
@pytest.mark.parametrize("field, value", [("stroke_rate_m_s", 1e308), ("stroke_rate_m_s", -1e300),
                                          ("stroke_m", 1e200), ("cap_pressure_pa", 1e300), ("rod_pressure_pa", -1e12)])
def test_absurd_finite_sensor_samples_are_refused_and_do_not_wind_the_loop_up(mode, field, value):
    """Regression: three samples with a stroke rate of 1e308 m/s used to wind the FDO up to ~1e100 and
    hold the valve saturated at -10 mA for ever. Now they are refused like non-finite ones."""
    c = CornerController("l1", CFG, mode)
    for k in range(3):
        c.update(measurement(k), StrokeReferenceSample(k, 0.0, 0.0, 0.0))
    for k in range(3, 6):
        values = measurement(k).__dict__ | {field: value}
        cmd = c.update(CornerMeasurement(**values), StrokeReferenceSample(k, 0.0, 0.0, 0.0))
        assert cmd.current_a == 0.0 and cmd.fallback and cmd.faults & FAULT_NONFINITE_INPUT
    cmds = [c.update(measurement(k), StrokeReferenceSample(k, 0.0, 0.0, 0.0)) for k in range(6, 60)]
    assert not any(cmd.fallback or cmd.saturated for cmd in cmds)
    assert abs(cmds[-1].current_a) < 0.1 * CFG.actuator.rated_current_a


def test_implausible_servo_reference_is_rejected():
    c = CornerController("l2", CFG, "servo")
    cmd = c.update(measurement(0), StrokeReferenceSample(0, 0.0, 1e308, 0.0))
    assert cmd.current_a == 0.0 and cmd.faults == FAULT_REFERENCE_REJECTED


def test_shipped_dcc_corner_retracts_on_a_force_rise():
    """The velocity-compensated corner (the shipped one): more force than m_s g retracts the actuator."""
    c = CornerController("l1", SHIPPED, "dcc")
    cmds = [c.update(measurement(k, force_n=60000.0)) for k in range(20)]
    assert all(cmd.current_a < 0.0 for cmd in cmds[1:])
    assert all(not cmd.fallback and cmd.faults == 0 for cmd in cmds)


def test_shipped_corner_holds_the_valve_when_its_law_returns_non_finite():
    """The compiled law gives NaN (its rate feed-forward poisoned): valve at null, fallback, then recovery."""
    from vehicle_dcc.control.force_loop import FLP_ALPHA  # noqa: PLC0415

    c = CornerController("l1", SHIPPED, "dcc")
    c.update(measurement(0))
    alpha = c.force_loop.params[FLP_ALPHA]
    c.force_loop.params[FLP_ALPHA] = math.nan
    cmd = c.update(measurement(1))
    assert cmd.current_a == 0.0 and cmd.fallback and cmd.faults & FAULT_NONFINITE_INPUT
    c.force_loop.params[FLP_ALPHA] = alpha
    recovered = c.update(measurement(2))
    assert not recovered.fallback and math.isfinite(recovered.current_a)
