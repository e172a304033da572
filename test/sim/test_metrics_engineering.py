"""Road holding, working space, hydraulic power and limit cycles in compute_metrics, on synthetic
records with hand-computed values, and an in-process run's metrics holding every new key."""
from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_dcc.sim.engine import RunRecord
from vehicle_dcc.sim.metrics import MetricContext, compute_metrics, engineering_metrics

CORNERS = ("l1", "r1")
STATIC_N = 60000.0
CONTEXT = MetricContext(static_tire_load_n=STATIC_N, rated_current_a=0.01, supply_pressure_pa=2.0e7, speed_m_s=10.0)

NEW_KEYS = ("tire_load_rms_ratio", "tire_load_rms_ratio_worst", "stroke_rms_m", "stroke_rms_m_worst",
            "stroke_max_excursion_m", "stroke_max_excursion_m_worst", "supply_power_kw", "supply_power_kw_total",
            "valve_power_kw", "valve_power_kw_total", "supply_energy_kj_per_km", "valve_current_hf_rms_fraction",
            "stroke_hf_rms_m")


def _record(**corner_signals) -> RunRecord:
    steps = len(next(iter(corner_signals.values())))
    signals = {"time_s": np.arange(steps) * 0.004}
    signals.update({k: np.asarray(v, dtype=np.float64) for k, v in corner_signals.items()})
    for key in ("tire_force_n", "stroke_m", "current_a", "supply_flow_m3_s", "valve_power_w"):
        signals.setdefault(key, np.zeros((steps, len(CORNERS))))
    return RunRecord(CORNERS, 0.004, signals)


def test_tire_load_ratio_per_corner_and_worst():
    # l1: deviations +-6000 N -> r.m.s. 6000 N -> 0.1; r1: (0, 0, 0, -24000) -> sqrt(24000^2 / 4) = 12000 N -> 0.2
    tire = [[STATIC_N + 6000, STATIC_N], [STATIC_N - 6000, STATIC_N], [STATIC_N + 6000, STATIC_N],
            [STATIC_N - 6000, STATIC_N - 24000]]
    m = engineering_metrics(_record(tire_force_n=tire), CONTEXT)
    assert m["tire_load_rms_ratio"] == {"l1": pytest.approx(0.1), "r1": pytest.approx(0.2)}
    assert m["tire_load_rms_ratio_worst"] == pytest.approx(0.2)


def test_stroke_rms_and_max_excursion_from_static():
    stroke = [[0.03, 0.0], [-0.04, 0.0], [0.0, 0.02], [0.0, 0.0]]
    m = engineering_metrics(_record(stroke_m=stroke), CONTEXT)
    # l1: sqrt((9 + 16) e-4 / 4) = 0.025; r1: sqrt(4e-4 / 4) = 0.01; excursions 0.04 (the negative one), 0.02
    assert m["stroke_rms_m"] == {"l1": pytest.approx(0.025), "r1": pytest.approx(0.01)}
    assert m["stroke_rms_m_worst"] == pytest.approx(0.025)
    assert m["stroke_max_excursion_m"] == {"l1": pytest.approx(0.04), "r1": pytest.approx(0.02)}
    assert m["stroke_max_excursion_m_worst"] == pytest.approx(0.04)


def test_supply_and_throttled_power_and_energy_per_km():
    flow = [[1e-4, 0.0], [3e-4, 5e-5]]       # means 2e-4 and 2.5e-5 m^3/s at 20 MPa: 4 kW and 0.5 kW
    power = [[1000.0, 0.0], [3000.0, 500.0]]  # means 2 kW and 0.25 kW
    m = engineering_metrics(_record(supply_flow_m3_s=flow, valve_power_w=power), CONTEXT)
    assert m["supply_power_kw"] == {"l1": pytest.approx(4.0), "r1": pytest.approx(0.5)}
    assert m["supply_power_kw_total"] == pytest.approx(4.5)
    assert m["valve_power_kw"] == {"l1": pytest.approx(2.0), "r1": pytest.approx(0.25)}
    assert m["valve_power_kw_total"] == pytest.approx(2.25)
    # 4.5 kW for 1 h at 36 km/h: 16 200 kJ over 36 km = 450 kJ/km
    assert m["supply_energy_kj_per_km"] == pytest.approx(450.0)


def test_no_valve_gives_zero_power_and_zero_current_detector():
    m = engineering_metrics(_record(stroke_m=np.zeros((200, 2))), CONTEXT)
    assert m["supply_power_kw_total"] == 0.0 and m["valve_power_kw_total"] == 0.0
    assert m["supply_energy_kj_per_km"] == 0.0
    assert m["valve_current_hf_rms_fraction"] == 0.0 and m["stroke_hf_rms_m"] == 0.0


def test_missing_arrays_no_context_and_standing_still_give_nan():
    steps = 200
    legacy = RunRecord(CORNERS, 0.004, {"time_s": np.zeros(steps), "tire_force_n": np.full((steps, 2), STATIC_N),
                                        "stroke_m": np.zeros((steps, 2)), "current_a": np.zeros((steps, 2)),
                                        "supply_flow_m3_s": np.full((steps, 2), np.nan)})
    m = engineering_metrics(legacy, CONTEXT)
    assert math.isnan(m["supply_power_kw_total"]) and math.isnan(m["supply_energy_kj_per_km"])
    assert math.isnan(m["valve_power_kw"]["l1"]) and math.isnan(m["valve_power_kw_total"])  # not logged at all
    assert m["tire_load_rms_ratio_worst"] == 0.0 and m["stroke_rms_m_worst"] == 0.0
    bare = engineering_metrics(_record(stroke_m=np.zeros((steps, 2))), None)
    assert math.isnan(bare["tire_load_rms_ratio_worst"]) and math.isnan(bare["supply_power_kw_total"])
    assert math.isnan(bare["valve_current_hf_rms_fraction"]) and bare["stroke_hf_rms_m"] == 0.0
    parked = MetricContext(STATIC_N, 0.01, 2.0e7, speed_m_s=0.0)
    assert math.isnan(engineering_metrics(_record(stroke_m=np.zeros((steps, 2))), parked)["supply_energy_kj_per_km"])


def test_context_from_config_and_scenario():
    from vehicle_dcc.model.scenarios import load_scenario  # noqa: PLC0415
    from vehicle_dcc.params import load_config  # noqa: PLC0415

    config = load_config()
    scenario = load_scenario("bump10")
    ctx = MetricContext.from_config(config, scenario)
    v = config.vehicle
    assert ctx.static_tire_load_n == (v.corner_static_mass_kg + v.unsprung_mass_kg) * v.gravity_m_s2 == 60000.0
    assert ctx.rated_current_a == config.actuator.rated_current_a
    assert ctx.supply_pressure_pa == config.actuator.supply_pressure_pa
    assert ctx.speed_m_s == pytest.approx(10.0 / 3.6)
    assert math.isnan(MetricContext.from_config(config, None).speed_m_s)


@pytest.mark.parametrize("controller", ["dcc", "hps"])
def test_an_inproc_run_has_every_new_metric_finite(controller):
    import dataclasses  # noqa: PLC0415

    from vehicle_dcc.model.scenarios import load_scenario  # noqa: PLC0415
    from vehicle_dcc.params import load_config  # noqa: PLC0415
    from vehicle_dcc.sim.engine import run_inproc  # noqa: PLC0415

    config = load_config()
    scenario = dataclasses.replace(load_scenario("bump10"), duration_s=1.0)
    result = run_inproc(config, scenario, controller)
    m = result.to_json()["metrics"]
    for key in NEW_KEYS:
        value = m[key]
        values = list(value.values()) if isinstance(value, dict) else [value]
        if isinstance(value, dict):
            assert set(value) == set(config.vehicle.geometry.ids), key
        assert all(isinstance(v, float) and math.isfinite(v) for v in values), (key, value)
    # a bump at 10 km/h moves the tire load and the stroke
    assert m["tire_load_rms_ratio_worst"] > 0.0 and m["stroke_max_excursion_m_worst"] > 0.0
    if controller == "hps":  # no valve: no hydraulic power, zero current
        assert m["supply_power_kw_total"] == 0.0 and m["valve_current_hf_rms_fraction"] == 0.0
    else:
        assert m["supply_power_kw_total"] > 0.0
    assert compute_metrics(result.record, MetricContext.from_config(config, scenario)) == result.metrics
