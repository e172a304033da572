"""Controllers on the real plant: position-loop tracking, hyperstatic load balancing."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from vehicle_dcc.control import CornerController
from vehicle_dcc.model.plant import Plant
from vehicle_dcc.model.scenarios import load_scenario, scenario_from_mapping
from vehicle_dcc.params import builtin_overlay, ideal_actuator_config


def load_config(*paths, **kwargs):
    """Issue 11's subject: the stroke-servo corners on the ideal actuator (config/ideal_actuator.yaml +
    config/stroke_servo_corners.yaml), with ``paths`` on top; the realistic plant's targets are
    test_realistic_targets.py."""
    return ideal_actuator_config(builtin_overlay("stroke_servo_corners"), *paths, **kwargs)

from vehicle_dcc.signals import StrokeReferenceSample
from vehicle_dcc.sim.engine import run_inproc

# The previous tuned NFITSMC set (servo.inner_loop: nfitsmc): regression tests of the paper's law, which
# stays selectable. The recommended loop's targets are in test_control_targets.py.
TUNED = Path(__file__).resolve().parents[2] / "config" / "dcc_tuned.yaml"
PAPER = Path(__file__).resolve().parents[2] / "config" / "paper_simulation.yaml"
FLAT = scenario_from_mapping({"speed_m_s": 0.0, "duration_s": 3.0, "road": {"components": []}},
                             default_name="flat", where="test")


def sine_tracking_rms(config, amplitude_m=0.01, frequency_hz=1.0, seconds=3.0, rest_s=0.0):
    """Corner l1 servo-tracks a sine on the full nonlinear truck (the other corners hold 0); RMS after 1 s.

    With ``rest_s`` > 0 the reference returns to 0 for that long after the sine; also returns the largest
    stroke peak-to-peak [m] of any corner over the last 0.75 s (a limit cycle shows up there)."""
    plant = Plant(config, FLAT, suspension="active")
    controllers = [CornerController(c, config, "servo") for c in config.vehicle.geometry.ids]
    w = 2.0 * math.pi * frequency_hz
    period = config.simulation.control_period_s
    currents = np.zeros(len(controllers))
    errors, peak_current, late = [], 0.0, []
    total = seconds + rest_s
    for k in range(int(round(total / period))):
        t = k * period
        on = t < seconds
        refs = [StrokeReferenceSample(k, amplitude_m * math.sin(w * t) * on, amplitude_m * w * math.cos(w * t) * on,
                                      -amplitude_m * w * w * math.sin(w * t) * on)]
        refs += [StrokeReferenceSample(k, 0.0, 0.0, 0.0)] * (len(controllers) - 1)
        meas = plant.corner_measurements()
        cmds = [c.update(m, r) for c, m, r in zip(controllers, meas, refs)]
        currents[:] = [c.current_a for c in cmds]
        peak_current = max(peak_current, float(np.max(np.abs(currents))))
        if 1.0 <= t < seconds:
            errors.append(meas[0].stroke_m - refs[0].stroke_m)
        if t >= total - 0.75:
            late.append([m.stroke_m for m in meas])
        plant.advance(currents)
    rms = math.sqrt(float(np.mean(np.square(errors))))
    if rest_s > 0.0:
        return rms, peak_current, float(np.max(np.ptp(np.array(late), axis=0)))
    return rms, peak_current


def test_tuned_position_loop_tracks_a_1hz_10mm_sine():
    config = load_config(TUNED)
    rms, peak = sine_tracking_rms(config)
    # Measured 2.3 mm RMS (23 % of the amplitude; tools/design/tune_inner_loop.py prints the whole grid), far
    # from saturating (peak ~1 mA of 10 mA). The plant's velocity-type valve with a lightly damped
    # 17-20 Hz wheel/oil mode caps a stable loop at a few Hz (docs/results.md).
    assert rms < 3.5e-3, f"tracking RMS {rms * 1e3:.2f} mm"
    assert peak < config.actuator.rated_current_a


@pytest.mark.parametrize("amplitude_m, frequency_hz", [(0.04, 1.0), (0.02, 2.0)])
def test_tuned_servo_loops_come_to_rest_after_a_large_fast_sine(amplitude_m, frequency_hz):
    """Regression: the first tuned set (b0 24000, k1 80, sigma1 100, L 30) tracked 10 mm at 1 Hz well
    but fell into a sustained +-60 mm, ~0.3 Hz oscillation of all six holding loops after a larger or
    faster excursion (it was what made M-PID look like an unstable attitude loop). After the sine every
    corner must come to rest."""
    config = load_config(TUNED)
    _, _, late_ptp = sine_tracking_rms(config, amplitude_m, frequency_hz, seconds=3.0, rest_s=1.5)
    assert late_ptp < 3e-3, f"stroke still moving {late_ptp * 1e3:.1f} mm peak-to-peak after the sine"


def test_tuned_servo_loops_holding_zero_on_the_standing_truck_come_to_a_standstill():
    """Regression: the second tuned set (b0 2921, k1 0.99, sigma1 69, sigma2 0.38) passed the 2 mm "at
    rest" check above yet all six loops holding x_d = 0 sustained a ~2 mm, 24 Hz limit cycle for ever
    (0.41 m/s^2 body acceleration RMS on a flat road), which inflated M-PID's metrics. A truck standing
    on a flat road with every set-point at 0 must come to rest: after a 10 mm, 1 Hz excursion of l1 and
    10 s of holding, no corner may move more than 0.2 mm peak-to-peak (a 24 Hz cycle fills 0.75 s)."""
    config = load_config(TUNED)
    _, _, late_ptp = sine_tracking_rms(config, 0.01, 1.0, seconds=3.0, rest_s=10.0)
    assert late_ptp < 0.2e-3, f"stroke still moving {late_ptp * 1e3:.2f} mm peak-to-peak 10 s after the sine"


def test_paper_gains_in_si_give_a_poor_position_loop():
    """docs/paper.md §4.5 warns the paper's inner-loop gains read in SI are unusable; this pins it down."""
    config = load_config(PAPER)
    rms, peak = sine_tracking_rms(config)
    # b0 = 300 (m/s^2)/A: the valve runs bang-bang; the tracking is several mm off on a 10 mm sine.
    assert rms > 2.0e-3 or peak >= config.actuator.rated_current_a


def test_dcc_restores_every_corner_load_on_a_block_while_passive_leaves_it_uneven():
    config = load_config(TUNED)
    # K_f / K_I = 5 s is the force integral's time constant: give it 28 s after the block is in.
    scenario = dataclasses.replace(load_scenario("block_l1"), duration_s=30.0)
    target = config.vehicle.corner_static_force_n
    spread = {}
    for controller in ("hps", "dcc"):
        result = run_inproc(config, scenario, controller)
        final = result.record.signals["actuator_force_n"][-50:].mean(axis=0)
        spread[controller] = float(np.max(np.abs(final - target)))
    # A 50 mm block under l1 of a hyperstatic chassis: the passive springs leave kN-level imbalance
    # (l1 and its diagonal r2 loaded, the others unloaded); the force integrals of the DCC remove it.
    assert spread["hps"] > 2000.0, spread
    assert spread["dcc"] < 0.1 * spread["hps"], spread
    assert spread["dcc"] < 500.0, spread  # measured ~130 N (0.2 % of 55 kN) after 28 s


def _standing_on(height_left_m, height_right_m, start_m, length_m):
    return scenario_from_mapping({"speed_m_s": 0.0, "duration_s": 8.0, "road": {"resolution_m": 0.01, "components": [
        {"type": "block", "start_m": start_m, "length_m": length_m, "height_left_m": height_left_m,
         "height_right_m": height_right_m, "ramp_start_s": 0.5, "ramp_time_s": 1.0}]}},
        default_name="standing", where="test")


@pytest.mark.parametrize("params", [TUNED, None], ids=["rigid_nfitsmc", "default_compliant"])
def test_mpid_levels_the_body_end_to_end_plant_imu_quaternion_geometry_servos(params):
    """The sign chain plant pitch/roll -> IMU quaternion -> M-PID -> x_i, y_i -> stroke references ->
    servo currents -> actuators: standing with both front wheels (or the whole left track) on a 40 mm
    block, the locked suspension (M-PID gains 0) keeps the tilt; M-PID's integral removes it. A sign
    error anywhere would double the tilt or drive the strokes into the stops. Both on the rigid servos of
    the first implementation and on the default compliant corners (the HPS spring-damper as base)."""
    config = load_config(*([params] if params else []))
    locked = config.replace(mpid={"kp_pitch": 0.0, "ki_pitch": 0.0, "kp_roll": 0.0, "ki_roll": 0.0})
    for scenario, key in ((_standing_on(0.04, 0.04, -0.5, 1.0), "pitch_rad"), (_standing_on(0.04, 0.0, -6.0, 7.0), "roll_rad")):
        held = run_inproc(locked, scenario, "mpid").record.signals[key][-1]
        levelled = run_inproc(config, scenario, "mpid").record.signals[key][-1]
        # pitch: front up by 40 mm over 4.6 m of wheelbase -> ~0.3-0.6 deg nose-up; roll: left up ~1 deg
        assert held > math.radians(0.2), (key, held)
        assert abs(levelled) < 0.1 * held, (key, held, levelled)
