"""The corner designed for a 1 ms loop (config/dcc_corner_1ms.yaml) against the realism issue's DCC targets,
at its 1 ms, as deterministic simulations; and its published figures (docs/data/corner_period.json,
``designed_1ms``, written by tools/design/corner_period.py) against fresh runs.

Unlike the built-in 4 ms corner (test_realistic_targets.py, which records where it misses), this one is
required to meet each target outright: the test roads, every ISO sweep road, the detectors, saturation and
the margins. Its delay margin is required in time as well (8 ms, what the 4 ms design's 2 extra samples
are; docs/corner-design.md, "A corner for a 1 ms loop").
"""
from __future__ import annotations

import json
import math
from functools import lru_cache

import pytest

from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import builtin_overlay, default_config_dir, load_config
from vehicle_dcc.sim import corner_design, margin_search, margins, spread
from vehicle_dcc.sim.engine import run_inproc
from vehicle_dcc.sim.road_families import iso_sweep

pytestmark = pytest.mark.control_quality

CONFIG = load_config(builtin_overlay("dcc_corner_1ms"))
PUBLISHED = json.loads((default_config_dir().parent / "docs" / "data" / "corner_period.json").read_text())["designed_1ms"]
ROADS = ("convex7", "convex10", "unpaved30", "bump10")
RATIOS = (("body_accel_ptp", "ptp_ratio"), ("body_accel_rms", "rms_ratio"), ("body_accel_wk_rms", "wk_rms_ratio"))
TARGET = {"body_accel_ptp": 0.65, "body_accel_rms": 0.70}
HF_CURRENT_LIMIT = 0.10
HF_STROKE_LIMIT_M = 0.3e-3
# Where the HPS's own stroke above 20 Hz reaches ROAD_HF_STROKE_M, the stroke detector reads the road (the
# design procedure's rule): rough roads at 40-60 km/h.
ROAD_HF_STROKE_M = corner_design.ROAD_HF_STROKE_M


def test_the_overlay_is_the_1_ms_loop_of_the_built_in_plant():
    assert CONFIG.simulation == load_config().at_control_period(0.001).simulation
    assert CONFIG.simulation.command_delay_samples == 1 and CONFIG.actuator.spool_model != "none"


@lru_cache(maxsize=None)
def _pair(road):
    return run_inproc(CONFIG, road, "dcc").metrics, run_inproc(CONFIG, road, "hps").metrics


def _check_against_published(name: str, dcc: dict, hps: dict, published: dict) -> None:
    for key, ratio in RATIOS:
        assert dcc[key] / hps[key] == pytest.approx(published[ratio], rel=1e-9), (name, key)


@pytest.mark.parametrize("scenario", ROADS)
def test_it_meets_the_issue_ratios_on_the_test_roads_without_a_limit_cycle(scenario):
    dcc, hps = _pair(load_scenario(scenario))
    for key, target in TARGET.items():
        assert dcc[key] <= target * hps[key], (key, dcc[key] / hps[key])
    assert dcc["valve_current_hf_rms_fraction"] <= HF_CURRENT_LIMIT
    assert dcc["stroke_hf_rms_m"] <= HF_STROKE_LIMIT_M
    assert dcc["saturation_fraction"] <= 0.05
    _check_against_published(scenario, dcc, hps, PUBLISHED["roads"][scenario])


def test_it_is_below_hps_on_every_road_of_the_iso_sweep():
    above, cycling = [], []
    for road in iso_sweep():
        dcc, hps = _pair(road)
        above += [(road.name, key) for key, _ in RATIOS if not dcc[key] < hps[key]]
        stroke_limit = HF_STROKE_LIMIT_M if hps["stroke_hf_rms_m"] < ROAD_HF_STROKE_M else math.inf
        if dcc["valve_current_hf_rms_fraction"] > HF_CURRENT_LIMIT or dcc["stroke_hf_rms_m"] > stroke_limit:
            cycling.append(road.name)
        assert dcc["saturation_fraction"] <= 0.05, road.name
        _check_against_published(road.name, dcc, hps, PUBLISHED["sweep"][road.name])
    assert above == [] and cycling == []


# Point checks at exactly the required margins on the simulated margins' roads and detector (as
# test_realistic_targets does for the 4 ms corner): 8 extra samples of delay (8 ms), the valve at +6 dB, the
# force-loop gain at +4 dB; the bisected values are published (PUBLISHED["margins"]).
DELAY_MARGIN_SAMPLES, VALVE_GAIN_MARGIN_DB, FORCE_GAIN_MARGIN_DB, PHASE_MARGIN_DEG = 8, 6.0, 4.0, 40.0


@pytest.mark.parametrize("road", ["flat", "rough"])
def test_it_holds_the_margins_by_simulation(road):
    nominal = margin_search.judge(CONFIG, "dcc", road)
    assert not nominal["limit_cycle"], nominal
    delay = CONFIG.simulation.command_delay_samples + DELAY_MARGIN_SAMPLES
    cases = {"delay": CONFIG.replace(simulation={"command_delay_samples": delay}),
             "valve": CONFIG.replace(tolerances={"flow_gain_factor": CONFIG.tolerances.flow_gain_factor
                                                 * 10.0 ** (VALVE_GAIN_MARGIN_DB / 20.0)}),
             "force": margin_search.scale_force_gain(CONFIG, 10.0 ** (FORCE_GAIN_MARGIN_DB / 20.0))}
    cycling = [name for name, config in cases.items()
               if margin_search.judge(config, "dcc", road, reference=nominal)["limit_cycle"]]
    assert cycling == []
    published = PUBLISHED["margins"]["simulated"]
    assert published["delay_margin_samples"] >= DELAY_MARGIN_SAMPLES
    assert published["valve_gain_margin_db"] >= VALVE_GAIN_MARGIN_DB
    assert published["force_gain_margin_db"] >= FORCE_GAIN_MARGIN_DB


def test_the_linearised_corner_keeps_the_phase_margin_and_is_stable():
    linear = margins.linear_margins(CONFIG, "dcc")
    assert linear["closed_loop_stable"]
    assert linear["phase_margin_deg"] >= PHASE_MARGIN_DEG
    assert linear["phase_margin_deg"] == pytest.approx(PUBLISHED["margins"]["linear"]["phase_margin_deg"], rel=1e-9)


def test_no_draw_of_the_parameter_spread_limit_cycles():
    result = spread.campaign(CONFIG, 100, seed=1)
    assert result["limit_cycles"] == 0, [r["factors"] for r in result["rows"] if r["limit_cycle"]]
    for metric in ("ptp_ratio", "rms_ratio"):
        for stat in ("median", "worst"):
            assert result[metric][stat] == pytest.approx(PUBLISHED["spread"][metric][stat], rel=1e-9), (metric, stat)
    assert result["limit_cycles"] == PUBLISHED["spread"]["limit_cycles"]
