"""The corner's on-line valve flow-gain estimate and the force notch (control/force_loop.py): the estimate
on the realistic plant with a known valve-gain error, its bounds and its freeze without excitation, the
notch's response, and the margins' step with a valve at 2.5 x its datasheet gain, with and without it."""
from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_dcc.control.force_loop import Notch, ValveGainEstimator
from vehicle_dcc.errors import ConfigError
from vehicle_dcc.params import load_config
from vehicle_dcc.sim import margin_search
from vehicle_dcc.sim.engine import run_inproc

ADAPT = {"valve_gain_adaptation_s": 0.3}


def _estimates(monkeypatch, config, scenario) -> dict[str, float]:
    """Each DCC corner's valve-gain estimate at the end of an in-process run (its controllers caught as the
    engine builds them)."""
    from vehicle_dcc.sim import engine

    built = {}
    original = engine.build_controllers

    def catching(cfg, controller):
        central, corners = original(cfg, controller)
        built["corners"] = corners
        return central, corners

    monkeypatch.setattr(engine, "build_controllers", catching)
    run_inproc(config, scenario, "dcc")
    return {c.corner: c.force_loop.valve_gain_estimate for c in built["corners"]}


@pytest.mark.parametrize("gain", [0.6, 2.0])
def test_the_stepped_corner_finds_its_valve_gain(monkeypatch, gain):
    """The margins' flat step (10 mm under l1) on the realistic plant, the true valve at ``gain`` x the
    datasheet: l1's estimate ends within 3 % of it; no corner's leaves the band between 1 and the truth."""
    config = load_config().replace(tolerances={"flow_gain_factor": gain})
    estimates = _estimates(monkeypatch, config, margin_search.flat_step_scenario())
    assert estimates["l1"] == pytest.approx(gain, rel=0.03)
    low, high = min(1.0, gain) * 0.97, max(1.0, gain) * 1.03
    assert all(low <= g <= high for g in estimates.values()), estimates


def test_the_estimate_is_clipped_to_its_bounds(monkeypatch):
    config = load_config().replace(tolerances={"flow_gain_factor": 2.5},
                                   force_loop={"adaptation_gain_bounds": [0.5, 1.5]})
    estimates = _estimates(monkeypatch, config, margin_search.flat_step_scenario())
    assert max(estimates.values()) <= 1.5
    assert estimates["l1"] == pytest.approx(1.5, rel=1e-6)   # approached from below, never passed


def test_the_standing_truck_keeps_the_datasheet_gain(monkeypatch):
    """No step: sensor noise alone never lifts the band-passed command over the excitation threshold, so
    every estimate stays exactly 1 (the fixed-gain law), though the valve is at x 2."""
    from vehicle_dcc.model.road import RoadSpec
    from vehicle_dcc.model.scenarios import Scenario

    still = Scenario(name="still", description="standing truck, flat", speed_m_s=0.0, duration_s=4.0,
                     road=RoadSpec(components=(), resolution_m=0.01))
    config = load_config().replace(tolerances={"flow_gain_factor": 2.0})
    assert set(_estimates(monkeypatch, config, still).values()) == {1.0}


def test_bad_adaptation_parameters_are_refused():
    with pytest.raises(ConfigError, match="adaptation_gain_bounds"):
        ValveGainEstimator(load_config().replace(force_loop={**ADAPT, "adaptation_gain_bounds": [1.2, 3.0]}))
    with pytest.raises(ConfigError, match="adaptation_band_rad_s"):
        ValveGainEstimator(load_config().replace(force_loop={**ADAPT, "adaptation_band_rad_s": [30.0, 2.0]}))


def _steady_gain(notch: Notch, omega: float, period: float) -> float:
    n = 4000
    y = np.array([notch.update(math.sin(omega * k * period)) for k in range(n)])
    return float(np.sqrt(2.0 * np.mean(y[n // 2:] ** 2)))


def test_notch_passes_dc_and_far_frequencies_and_removes_its_own():
    period = 0.004
    notch = Notch(160.0, 0.25, period)
    notch.reset(3.0)
    assert notch.update(3.0) == pytest.approx(3.0, rel=1e-12)
    assert _steady_gain(Notch(160.0, 0.25, period), 160.0, period) < 1e-3
    assert _steady_gain(Notch(160.0, 0.25, period), 6.0, period) == pytest.approx(1.0, abs=0.01)
    with pytest.raises(ConfigError, match="Nyquist"):
        Notch(1000.0, 0.25, period)


def test_a_valve_at_twice_its_datasheet_gain_holds_with_the_estimate_and_not_without():
    """The flat-road step of the simulated margins with the true valve at x 2.5: the fixed-gain corner of
    the same gains oscillates; the corner that estimates its valve's gain settles."""
    base = load_config().replace(tolerances={"flow_gain_factor": 2.5})
    verdicts = {}
    for name, tau in (("adaptive", 0.3), ("fixed", 0.0)):
        config = base.replace(force_loop={"valve_gain_adaptation_s": tau})
        record = run_inproc(config, margin_search.flat_step_scenario(), "dcc").record
        verdicts[name] = margin_search.limit_cycle(record, config.actuator.rated_current_a, "flat")["limit_cycle"]
    assert verdicts == {"adaptive": False, "fixed": True}
