"""Controllers on the real plant: position-loop tracking, hyperstatic load balancing."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from vehicle_dcc.control import CornerController
from vehicle_dcc.engine import run_inproc
from vehicle_dcc.params import load_config
from vehicle_dcc.plant import Plant
from vehicle_dcc.scenarios import load_scenario, scenario_from_mapping
from vehicle_dcc.signals import StrokeReferenceSample

TUNED = Path(__file__).resolve().parent.parent / "config" / "dcc_tuned.yaml"
FLAT = scenario_from_mapping({"speed_m_s": 0.0, "duration_s": 3.0, "road": {"components": []}},
                             default_name="flat", where="test")


def sine_tracking_rms(config, amplitude_m=0.01, frequency_hz=1.0, seconds=3.0):
    """Corner l1 servo-tracks a sine on the full nonlinear truck (the other corners hold 0); RMS after 1 s."""
    plant = Plant(config, FLAT, suspension="active")
    controllers = [CornerController(c, config, "servo") for c in config.vehicle.geometry.ids]
    w = 2.0 * math.pi * frequency_hz
    period = config.simulation.control_period_s
    currents = np.zeros(len(controllers))
    errors, peak_current = [], 0.0
    for k in range(int(seconds / period)):
        t = k * period
        refs = [StrokeReferenceSample(k, amplitude_m * math.sin(w * t), amplitude_m * w * math.cos(w * t),
                                      -amplitude_m * w * w * math.sin(w * t))]
        refs += [StrokeReferenceSample(k, 0.0, 0.0, 0.0)] * (len(controllers) - 1)
        meas = plant.corner_measurements()
        cmds = [c.update(m, r) for c, m, r in zip(controllers, meas, refs)]
        currents[:] = [c.current_a for c in cmds]
        peak_current = max(peak_current, float(np.max(np.abs(currents))))
        if t >= 1.0:
            errors.append(meas[0].stroke_m - refs[0].stroke_m)
        plant.advance(currents)
    return math.sqrt(float(np.mean(np.square(errors)))), peak_current


def test_tuned_position_loop_tracks_a_1hz_10mm_sine():
    config = load_config(TUNED)
    rms, peak = sine_tracking_rms(config)
    # Measured 0.35 mm RMS (3.5 % of the amplitude) without saturating (peak ~1.5 mA of 10 mA).
    assert rms < 1.0e-3, f"tracking RMS {rms * 1e3:.2f} mm"
    assert peak < config.actuator.rated_current_a


def test_paper_gains_in_si_give_a_poor_position_loop():
    """reading.md §2.4 warns the paper's inner-loop gains read in SI are unusable; this pins it down."""
    config = load_config()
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
