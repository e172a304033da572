"""The plant's sensor faults (plant_sim.SensorFaults): nan, inf, stale and drop, each from its time on,
on its own corner only; the specs as --inject-fault parses them."""
from __future__ import annotations

import math

import pytest

from vehicle_dcc.reliability.faults import parse_faults
from vehicle_dcc.ros.nodes.plant_sim import SensorFaults
from vehicle_dcc.signals import CornerMeasurement

CORNERS = ("l1", "r1", "l2", "r2", "l3", "r3")
PERIOD_S = 0.004


def sample(step: int, corner_index: int = 0) -> CornerMeasurement:
    return CornerMeasurement(step, 6.0e6 + step + corner_index, 2.0e6 - step, 1e-4 * step, 1e-3 * corner_index)


def run(specs: list[str], steps: int = 10) -> dict[str, list]:
    """What each corner's sample became at steps 0..steps-1: (measurement or None, stamped step)."""
    faults = SensorFaults(parse_faults(specs, 3), CORNERS)
    return {c: [faults.apply(c, sample(k, i), k * PERIOD_S) for k in range(steps)] for i, c in enumerate(CORNERS)}


def untouched(out, corner: str) -> bool:
    i = CORNERS.index(corner)
    return all(got == (sample(k, i), k) for k, got in enumerate(out[corner]))


def test_drop_publishes_nothing_of_its_corner_from_its_time_on():
    out = run(["drop:r2@0.012"])  # 0.012 s is step 3
    r2 = CORNERS.index("r2")
    assert out["r2"][:3] == [(sample(k, r2), k) for k in range(3)]
    assert all(m is None and k == step for step, (m, k) in enumerate(out["r2"]) if step >= 3)
    assert all(untouched(out, c) for c in CORNERS if c != "r2")


@pytest.mark.parametrize("kind, value", [("nan", math.nan), ("inf", math.inf)])
def test_nan_and_inf_replace_the_cap_pressure_only(kind, value):
    out = run([f"{kind}:l1@0.02"])  # step 5
    for step, (m, k) in enumerate(out["l1"]):
        assert k == step
        if step < 5:
            assert m == sample(step)
        else:
            assert (math.isnan(m.cap_pressure_pa) if kind == "nan" else m.cap_pressure_pa == value)
            assert (m.step, m.rod_pressure_pa, m.stroke_m, m.stroke_rate_m_s) == \
                (step, sample(step).rod_pressure_pa, sample(step).stroke_m, sample(step).stroke_rate_m_s)
    assert all(untouched(out, c) for c in CORNERS if c != "l1")


def test_stale_freezes_values_and_stamp_at_its_first_step_but_keeps_counting_steps():
    out = run(["stale:l3@0.008"])  # step 2
    l3 = CORNERS.index("l3")
    frozen = sample(2, l3)
    for step, (m, k) in enumerate(out["l3"]):
        if step < 2:
            assert (m, k) == (sample(step, l3), step)
        else:
            assert k == 2 and m.step == step
            assert (m.cap_pressure_pa, m.rod_pressure_pa, m.stroke_m, m.stroke_rate_m_s) == \
                (frozen.cap_pressure_pa, frozen.rod_pressure_pa, frozen.stroke_m, frozen.stroke_rate_m_s)
    assert all(untouched(out, c) for c in CORNERS if c != "l3")


def test_kill_and_delay_specs_are_no_sensor_faults_and_two_corners_fault_independently():
    faults = SensorFaults(parse_faults(["kill:l1@0", "delay:mpid@0", "drop:l1@0.004", "nan:r1@0.008"], 3), CORNERS)
    assert [s.kind for s in faults.specs] == ["drop", "nan"]
    assert faults.apply("l1", sample(0), 0.0) == (sample(0), 0)        # kill is the orchestrator's
    assert faults.apply("l1", sample(1), PERIOD_S)[0] is None
    assert faults.apply("r1", sample(1, 1), PERIOD_S) == (sample(1, 1), 1)
    assert math.isnan(faults.apply("r1", sample(2, 1), 2 * PERIOD_S)[0].cap_pressure_pa)
