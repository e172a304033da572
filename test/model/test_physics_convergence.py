"""The integration step is fine enough: halving it changes convex10's metrics by < 0.5 %."""
from __future__ import annotations

import numpy as np
import pytest
from physics_helpers import run

from vehicle_dcc.model.plant import Plant
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import load_config


def stroke_hold(gain_a_m):
    """A trivial proportional stroke loop (current = -gain * stroke), enough to open the valves."""
    def controller(plant):
        return -gain_a_m * np.array([m.stroke_m for m in plant.corner_measurements()])
    return controller


def metrics(substeps, suspension, controller):
    base = load_scenario("convex10")
    config = load_config().replace(simulation={"substeps": substeps})
    plant = Plant(config, base, suspension=suspension)
    # First 6 s: every axle has crossed the obstacle (the rear clears it at ~3.8 s).
    log = run(plant, steps=int(6.0 / plant.control_period_s), controller=controller)
    accel = log["body_accel_m_s2"]
    return np.array([np.ptp(accel), np.sqrt(np.mean(accel ** 2)), np.ptp(log["tire_force_n"]),
                     np.ptp(log["pitch_rad"])])


@pytest.mark.parametrize(("suspension", "gain"), [("passive", None), ("active", 0.0), ("active", 0.3)])
def test_halving_the_integration_step_changes_the_metrics_by_less_than_half_a_percent(suspension, gain):
    controller = None if gain is None else stroke_hold(gain)
    default = load_config().simulation.substeps
    coarse = metrics(default, suspension, controller)
    fine = metrics(2 * default, suspension, controller)
    change = np.abs(coarse / fine - 1.0)
    assert np.all(change < 0.005), f"relative changes {change}"
