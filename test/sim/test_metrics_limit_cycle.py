"""limit_cycle_metrics: r.m.s. above 20 Hz of the valve current and the stroke, on synthetic records."""
from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_dcc.errors import ConfigError
from vehicle_dcc.sim.engine import RunRecord
from vehicle_dcc.sim.metrics import limit_cycle_metrics

PERIOD_S = 0.004  # the shipped control period: 250 Hz, Nyquist 125 Hz
CORNERS = ("FL", "FR")


def _record(current: np.ndarray, stroke: np.ndarray, period_s: float = PERIOD_S) -> RunRecord:
    steps = current.shape[0]
    return RunRecord(CORNERS, period_s, {"time_s": np.arange(steps) * period_s,
                                         "current_a": current, "stroke_m": stroke})


def _sine(freq_hz: float, amplitude: float, steps: int, period_s: float = PERIOD_S) -> np.ndarray:
    return amplitude * np.sin(2.0 * math.pi * freq_hz * np.arange(steps) * period_s)


def test_a_40_hz_sine_gives_its_rms_worst_corner_and_a_2_hz_one_nothing():
    steps = 2500  # 10 s
    rated = 0.010
    # FL: a big 2 Hz current and stroke (road motion); FR: the same plus a small 40 Hz chatter.
    low_i, low_x = _sine(2.0, 0.008, steps), _sine(2.0, 0.05, steps)
    current = np.column_stack([low_i, low_i + _sine(40.0, 0.001, steps)])
    stroke = np.column_stack([low_x + _sine(40.0, 2e-5, steps), low_x])
    m = limit_cycle_metrics(_record(current, stroke), rated)
    # a sine of amplitude a has r.m.s. a/sqrt(2); the filter passes 40 Hz at |H|^2 = 1/(1 + 2^-8)
    assert m["valve_current_hf_rms_fraction"] == pytest.approx(0.001 / math.sqrt(2.0) / rated, rel=1e-2)
    assert m["stroke_hf_rms_m"] == pytest.approx(2e-5 / math.sqrt(2.0), rel=1e-2)


def test_low_frequency_and_constant_signals_give_about_zero():
    steps = 2500
    current = np.column_stack([_sine(2.0, 0.010, steps), np.full(steps, 0.004)])
    stroke = np.column_stack([_sine(2.0, 0.08, steps) + 0.01, np.linspace(-0.02, 0.02, steps)])
    m = limit_cycle_metrics(_record(current, stroke), 0.010)
    assert m["valve_current_hf_rms_fraction"] < 1e-4   # 2 Hz at full rated current: < 0.01 % of rated
    assert m["stroke_hf_rms_m"] < 1e-6                 # 8 cm of 2 Hz stroke: under a micrometre


def test_zero_current_gives_zero():
    steps = 500
    m = limit_cycle_metrics(_record(np.zeros((steps, 2)), _sine(60.0, 1e-3, steps)[:, None] * np.ones(2)), 0.01)
    assert m["valve_current_hf_rms_fraction"] == 0.0
    assert m["stroke_hf_rms_m"] == pytest.approx(1e-3 / math.sqrt(2.0), rel=1e-2)


def test_too_short_slow_or_nan_records_give_nan():
    # the odd extension is ceil(3 * 250 Hz / 20 Hz) = 38 samples; the record must be longer
    short = limit_cycle_metrics(_record(np.ones((38, 2)), np.ones((38, 2))), 0.01)
    assert math.isnan(short["valve_current_hf_rms_fraction"]) and math.isnan(short["stroke_hf_rms_m"])
    long_enough = limit_cycle_metrics(_record(np.ones((39, 2)), np.ones((39, 2))), 0.01)
    assert long_enough["stroke_hf_rms_m"] == pytest.approx(0.0, abs=1e-12)
    slow = limit_cycle_metrics(_record(np.ones((100, 2)), np.ones((100, 2)), period_s=0.025), 0.01)
    assert math.isnan(slow["stroke_hf_rms_m"])
    stroke = np.zeros((100, 2))
    stroke[3, 1] = math.nan
    gap = limit_cycle_metrics(_record(np.zeros((100, 2)), stroke), 0.01)
    assert math.isnan(gap["stroke_hf_rms_m"]) and gap["valve_current_hf_rms_fraction"] == 0.0


@pytest.mark.parametrize("rated", [0.0, -0.01, math.nan])
def test_a_bad_rated_current_is_one_clear_error(rated):
    with pytest.raises(ConfigError, match="rated_current_a"):
        limit_cycle_metrics(_record(np.zeros((100, 2)), np.zeros((100, 2))), rated)
