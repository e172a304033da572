"""The flow-linearised servo, the rule's own rate, the velocity-type NFITSMC and the command delay, alone."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from vehicle_dcc.control.impedance import GeneralizedImpedanceRule
from vehicle_dcc.control.prefilter import FirstOrderLowPass
from vehicle_dcc.control.servo import FlowLinearizedServo
from vehicle_dcc.control.smc import VelocityTerminalSlidingModeLaw
from vehicle_dcc.model.plant import Plant
from vehicle_dcc.model.scenarios import scenario_from_mapping
from vehicle_dcc.params import load_config

CONFIG_DIR = Path(__file__).resolve().parents[2] / "config"
# today's ideal actuator and stroke-servo corners, whatever the defaults become
CFG = load_config(CONFIG_DIR / "ideal_actuator.yaml", CONFIG_DIR / "stroke_servo_corners.yaml")
FLAT = scenario_from_mapping({"speed_m_s": 0.0, "duration_s": 2.0, "road": {"components": []}},
                             default_name="flat", where="test")


def test_rate_gain_is_the_plants_steady_flow_rate():
    """The flow linearisation against the plant's own hydraulics (eqs. 2-3 in vehicle_dcc.model.plant): at the
    chamber pressures of steady flow at load F, the stroke rate K_v(F) u leaves both chamber pressures
    steady (up to the tiny leakage), extending and retracting."""
    servo = FlowLinearizedServo(CFG)
    a = CFG.actuator
    force = CFG.vehicle.corner_static_force_n
    for current in (2e-3, -2e-3):
        rate = servo.rate_gain(force, current > 0.0) * current
        k = a.flow_gain_m3_s_a_sqrt_pa * abs(current)
        if current > 0.0:   # supply -> cap, rod -> return
            p1, p2 = a.supply_pressure_pa - (a.cap_area_m2 * rate / k) ** 2, (a.rod_area_m2 * rate / k) ** 2
        else:               # supply -> rod, cap -> return
            p1, p2 = (a.cap_area_m2 * rate / k) ** 2, a.supply_pressure_pa - (a.rod_area_m2 * rate / k) ** 2
        assert math.isclose(p1 * a.cap_area_m2 - p2 * a.rod_area_m2, force, rel_tol=1e-9)
        plant = Plant(CFG, FLAT, suspension="active")
        layout = plant.layout
        plant.state[layout.cap_pressure.start] = p1
        plant.state[layout.rod_pressure.start] = p2
        plant.state[layout.wheel_rate.start] = -rate      # l1's stroke rate = +rate, body at rest
        plant.currents_a[0] = current
        rates = plant.rates()
        leak_scale = a.bulk_modulus_pa / a.rod_volume_m3 * a.leakage_m3_s_pa * abs(p1 - p2) * 10.0
        assert abs(rates[layout.cap_pressure.start]) < leak_scale
        assert abs(rates[layout.rod_pressure.start]) < leak_scale


def test_servo_feeds_the_rate_forward_and_saturates():
    servo = FlowLinearizedServo(CFG)
    force = CFG.vehicle.corner_static_force_n
    u = servo.update(0.0, 0.01, 0.0, 0.0, force)          # no error: u = (1.1 * x_d') / K_v
    assert math.isclose(u, 1.1 * 0.01 / servo.rate_gain(force, True), rel_tol=1e-12)
    assert servo.update(0.0, 10.0, 0.0, 0.0, force) == CFG.actuator.rated_current_a and servo.saturated


def test_pressure_feedback_is_a_high_pass():
    """A force step moves the current at once by -K_dpf * step; a force held long enough does not."""
    servo = FlowLinearizedServo(CFG)
    force = CFG.vehicle.corner_static_force_n
    servo.update(0.0, 0.0, 0.0, 0.0, force)
    kv = servo.rate_gain(force + 1000.0, True)
    first = servo.update(0.0, 0.0, 0.0, 0.0, force + 1000.0)
    assert math.isclose(first, -CFG.servo.pressure_feedback_gain_a_n * 1000.0, rel_tol=1e-9)
    for _ in range(5000):  # 20 s >> 1 / 1.13 rad/s
        last = servo.update(0.0, 0.0, 0.0, 0.0, force + 1000.0)
    assert abs(last) < 1e-3 * abs(first)
    assert kv > 0.0


def test_impedance_rate_is_the_rules_own_derivative():
    """x_d' handed to the servo is B_d x_d' = forcing - K_d x_d: it matches the exact step's slope."""
    rule = GeneralizedImpedanceRule(CFG)
    period = CFG.simulation.control_period_s
    previous = rule.update(2000.0)
    rate = rule.rate
    current = rule.update(2000.0)
    assert rate < 0.0  # a force rise retracts
    assert math.isclose((current - previous) / period, rate, rel_tol=0.05)


def test_first_order_low_pass_steps_exactly_and_zero_passes_through():
    lpf = FirstOrderLowPass(80.0, 0.004)
    lpf.reset(0.0)
    assert math.isclose(lpf.update(1.0), 1.0 - math.exp(-0.32), rel_tol=1e-12)
    through = FirstOrderLowPass(0.0, 0.004)
    assert through.update(0.1) == 0.1 and through.update(0.3) == 0.3


def _velocity_law_error(zone_m: float) -> np.ndarray:
    """|stroke error| over 1 s of the velocity law closed on its own nominal model (x1' = b0 u, no
    disturbance), from 2 mm above the set-point; the corner loops as today's (the overlays pin them)."""
    config = load_config(CONFIG_DIR / "ideal_actuator.yaml", CONFIG_DIR / "stroke_servo_corners.yaml")
    config = config.replace(dcc={"smc_b0": 65.0, "smc_k1": 5.0, "smc_linear_zone_m": zone_m})
    law = VelocityTerminalSlidingModeLaw(config)
    period, b0 = config.simulation.control_period_s, 65.0
    stroke, errors = 0.002, []
    for step in range(int(round(1.0 / period))):
        u = law.update(stroke, 0.0, 0.0)
        if step == 0:
            assert law.sliding_variable == 0.0 and u < 0.0  # starts on the surface, retracts
        stroke += period * b0 * u
        errors.append(abs(stroke))
    return np.array(errors)


def test_velocity_sliding_law_starts_on_the_surface_and_drives_the_error_down():
    """With the linear zone config/dcc_tuned.yaml ships (10 mm) the error decays every step, to below
    1e-8 m within 1 s. The paper's law (no zone) limit-cycles on a 4 ms loop: its infinite gain at 0
    keeps the error at +-0.32 mm here, bounded but not converging."""
    tuned = _velocity_law_error(0.01)
    assert np.all(np.diff(tuned) <= 1e-15) and tuned[-1] < 1e-8, tuned[-5:]
    paper = _velocity_law_error(0.0)
    assert paper.max() <= 0.002 and np.all(paper[50:] < 0.35e-3) and paper[-1] > 0.3e-3, paper[-5:]


def test_command_delay_applies_each_command_one_period_later():
    delayed = Plant(CFG.replace(simulation={"command_delay_samples": 1}), FLAT, suspension="active")
    direct = Plant(CFG, FLAT, suspension="active")
    step = np.zeros(direct.corners)
    step[0] = 1e-3
    delayed.advance(step)
    direct.advance(np.zeros(direct.corners))
    assert np.array_equal(delayed.state, direct.state), "the first period still runs the null command"
    delayed.advance(np.zeros(direct.corners))
    direct.advance(step)
    assert np.array_equal(delayed.state, direct.state)


def test_a_closed_pipe_ends_a_command_quietly():
    """`vehicle-dcc ... | head -1`: the reader goes away; no BrokenPipeError traceback, exit 141."""
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415

    proc = subprocess.Popen([sys.executable, "-m", "vehicle_dcc.cli", "modes", "--axles", "6"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the command prints
    _, err = proc.communicate(timeout=120)
    assert b"Traceback" not in err and b"BrokenPipe" not in err, err
    assert proc.returncode == 141


def test_servo_response_names_a_bad_parameter_file(tmp_path, capsys):
    from vehicle_dcc import cli  # noqa: PLC0415

    assert cli.main(["servo-response", "--params", str(tmp_path / "missing.yaml")]) == 2
    assert "missing.yaml" in capsys.readouterr().err
