"""Stability margins (vehicle_dcc/sim/margins.py): the identified corner law against the law itself, and
the linearised loop against the simulated truck on a stable and on an unstable design."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from vehicle_dcc.cli import main
from vehicle_dcc.params import default_config_dir, load_config
from vehicle_dcc.sim import margins
from vehicle_dcc.sim.engine import RunRecord


def _config(*overlays: str, **sections):
    """The ideal actuator with today's stroke-servo corners, plus ``sections`` (ProjectConfig.replace)."""
    files = [default_config_dir() / name for name in ("ideal_actuator.yaml", "stroke_servo_corners.yaml", *overlays)]
    config = load_config(*files)
    return config.replace(**sections) if sections else config


IDEAL = _config()
# The study's case: today's stroke-servo corner behind a 5 ms first-order spool and one sample of delay.
SPOOL_AND_DELAY = _config(actuator={"spool_model": "first_order", "spool_time_constant_s": 0.005},
                          simulation={"command_delay_samples": 1})
# The shipped (realistic) plant: with the velocity-compensated corners it ships (stable), and with the old
# stroke-servo corners (config/stroke_servo_corners.yaml: they limit-cycle at 22-24 Hz).
REALISTIC = load_config()
REALISTIC_STROKE_SERVO = load_config(default_config_dir() / "stroke_servo_corners.yaml")


@pytest.mark.parametrize("mode", ["dcc", "servo"])
@pytest.mark.parametrize("design", [SPOOL_AND_DELAY, REALISTIC], ids=["stroke-servo", "velocity-compensated"])
def test_the_identified_law_reproduces_the_law_on_a_fresh_random_sequence(design, mode):
    law = margins.identify_law(design, mode, seed=0)
    # A handful of states (filters, impedance, integral, rate estimate), not the search's ceiling.
    assert 2 <= law.order < margins.ARX_MAX_ORDER
    assert law.relative_residual < margins.ARX_RELATIVE_RESIDUAL
    y = margins.random_perturbation(design, 400, seed=7)
    actual = margins.law_response(design, mode, y, stroke_offset_m=law.stroke_offset_m)
    predicted = law.simulate(y)
    assert np.max(np.abs(predicted - actual)) < 1e-6 * np.max(np.abs(actual))


def test_a_stroke_offset_too_small_to_hold_the_branch_is_refused():
    """The velocity-compensated law's rate feed-forward swings its command across zero at the old 2 um offset."""
    y = margins.random_perturbation(REALISTIC, 100, seed=7)
    with pytest.raises(margins.BranchSwitched):
        margins.law_response(REALISTIC, "dcc", y, stroke_offset_m=2.0e-7)


def test_the_law_response_is_linear_in_the_perturbation():
    y = margins.random_perturbation(IDEAL, 200, seed=3)
    once = margins.law_response(IDEAL, "dcc", y)
    assert np.allclose(margins.law_response(IDEAL, "dcc", 3.0 * y), 3.0 * once, rtol=0.0,
                       atol=1e-8 * np.max(np.abs(once)))


def _linear(config, mode):
    loop, _ = margins.loop_transfer(config, mode, branch=1)
    return margins.margins_of_loop(loop, config.simulation.control_period_s)


def _simulated_limit_cycle(config, controller):
    from vehicle_dcc.sim.engine import run_inproc  # noqa: PLC0415

    result = run_inproc(config, margins.flat_step_scenario(3.0), controller)
    return margins.limit_cycle(result.record, config.actuator.rated_current_a, "flat")["limit_cycle"]


@pytest.mark.parametrize("controller", ["dcc", "mpid"])
@pytest.mark.parametrize("design, stable", [(IDEAL, True), (SPOOL_AND_DELAY, False)], ids=["ideal", "spool+delay"])
def test_the_linear_loop_and_the_simulation_agree_on_stability(controller, design, stable):
    linear = _linear(design, margins.MODES[controller])
    assert linear["closed_loop_stable"] is stable
    assert (linear["phase_margin_deg"] > 0.0) is stable
    assert _simulated_limit_cycle(design, controller) is (not stable)


@pytest.mark.parametrize("design, stable", [(REALISTIC, True), (REALISTIC_STROKE_SERVO, False)],
                         ids=["velocity-compensated", "stroke-servo"])
def test_on_the_realistic_plant_the_two_methods_agree_on_the_dcc(design, stable):
    linear = _linear(design, "dcc")
    assert linear["closed_loop_stable"] is stable
    # The loop's own (highest-frequency) crossover, and a delay margin of the phase margin's sign.
    assert linear["crossover_rad_s"] == max(c["rad_s"] for c in linear["gain_crossovers"])
    assert (linear["phase_margin_deg"] > 0.0) is stable
    assert (linear["delay_margin_samples"] > 0.0) is stable
    assert _simulated_limit_cycle(design, "dcc") is (not stable)


def test_the_rough_road_judges_self_sustained_oscillation_not_road_content():
    """The shipped DCC passes > 0.3 mm of road above 20 Hz on the rough road (its wheel/oil mode), yet is no
    limit cycle there; the stroke-servo DCC's 24 Hz line is one."""
    from vehicle_dcc.sim.margin_search import judge  # noqa: PLC0415

    shipped = judge(REALISTIC, "dcc", "rough", duration_s=4.0)
    assert shipped["stroke_hf_rms_m"] > margins.HF_STROKE_LIMIT_M
    assert shipped["limit_cycle"] is False
    old = judge(REALISTIC_STROKE_SERVO, "dcc", "rough", duration_s=4.0, reference=shipped)
    assert old["spectral_line"] is True and old["limit_cycle"] is True


def test_the_linear_delay_margin_predicts_the_simulated_one():
    """The ideal stroke-servo DCC has a fraction of a sample (0.2) of delay margin: the simulation limit-cycles
    with one extra sample and not with none, and the linear model says floor(0.2) = 0 as well."""
    linear = _linear(IDEAL, "dcc")
    assert 0.0 < linear["delay_margin_samples"] < 1.0
    stable = [not _simulated_limit_cycle(IDEAL.replace(simulation={"command_delay_samples": k}), "dcc")
              for k in (0, 1)]
    assert stable == [True, False]
    assert math.floor(linear["delay_margin_samples"]) == 0


def _record(current, stroke, period=0.004):
    steps = current.shape[0]
    return RunRecord(("l1", "r1"), period, {"time_s": np.arange(steps) * period, "current_a": current,
                                            "stroke_m": stroke, "fallback": np.zeros((steps, 2), dtype=bool)})


def test_a_sustained_oscillation_below_20_hz_counts_as_a_limit_cycle_and_a_decaying_one_not():
    rated, period = 0.010, 0.004
    t = np.arange(int(6.0 / period)) * period
    after = np.clip(t - margins.STEP_TIME_S, 0.0, None)
    tone = np.sin(2.0 * math.pi * 8.0 * t) * (t >= margins.STEP_TIME_S)
    zeros = np.zeros((t.size, 2))
    sustained = zeros + 0.05 * rated * tone[:, None]
    decaying = zeros + 0.05 * rated * (tone * np.exp(-after / 0.3))[:, None]
    judged = margins.limit_cycle(_record(sustained, zeros), rated, "flat")
    # 8 Hz is below the 20 Hz detectors' band: only the decay rule sees it.
    assert judged["valve_current_hf_rms_fraction"] < margins.HF_CURRENT_FRACTION_LIMIT
    assert judged["limit_cycle"] is True
    assert margins.limit_cycle(_record(decaying, zeros), rated, "flat")["limit_cycle"] is False


def test_on_the_rough_road_a_narrow_line_is_a_limit_cycle_and_broadband_content_is_not():
    rated, period = 0.010, 0.004
    t = np.arange(int(6.0 / period)) * period
    rng = np.random.default_rng(1)
    broadband = 0.02 * rated * rng.standard_normal((t.size, 2))
    line = broadband + 0.05 * rated * np.sin(2.0 * math.pi * 12.0 * t)[:, None]
    zeros = np.zeros((t.size, 2))
    noisy = margins.limit_cycle(_record(broadband, zeros), rated, "rough")
    assert noisy["limit_cycle"] is False
    tonal = margins.limit_cycle(_record(line, zeros), rated, "rough")
    assert tonal["spectral_line"] is True and tonal["limit_cycle"] is True
    assert tonal["line_frequency_hz"] == pytest.approx(12.0, abs=1.0)


def test_the_command_writes_the_linear_margins_and_refuses_a_bad_controller(tmp_path, capsys):
    out = tmp_path / "m.json"
    params = [str(default_config_dir() / name) for name in ("ideal_actuator.yaml", "stroke_servo_corners.yaml")]
    argv = ["margins", "--controllers", "mpid", "--linear-only", "--json", str(out)]
    for p in params:
        argv += ["--params", p]
    assert main(argv) == 0
    report = json.loads(out.read_text())
    linear = report["controllers"]["mpid"]["linear"]
    assert set(linear) >= {"gain_margin_db", "phase_margin_deg", "delay_margin_samples", "crossover_rad_s",
                           "closed_loop_stable"}
    assert linear["closed_loop_stable"] is True
    assert report["plant"]["name"] == "ideal_actuator"            # params.plant_profile
    assert report["plant"]["parameters"]["actuator.spool_model"] == "none"
    assert report["plant"]["dcc_corner_loop"] == "stroke_servo"
    capsys.readouterr()
    assert main(["margins", "--controllers", "dcc,hps"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'hps'" in err[0]


# A faster corner loop (docs/margins.md "The rules at a shorter control period"): the shipped design at 1 ms.
REALISTIC_1MS = REALISTIC.at_control_period(0.001)


def test_the_rules_read_the_current_below_the_judgement_band_and_all_of_it_at_4_ms_and_slower():
    from vehicle_dcc.sim.margin_search import JUDGEMENT_BAND_HZ, band_limited_current  # noqa: PLC0415

    rng = np.random.default_rng(5)
    for period in (0.004, 0.008):
        current = rng.standard_normal((1500, 2))
        assert band_limited_current(current, period) is current   # untouched: 4 ms judgements stay bit for bit
    period = 0.001
    t = np.arange(6000) * period
    low, high = np.sin(2.0 * math.pi * 50.0 * t), np.sin(2.0 * math.pi * 300.0 * t)
    banded = band_limited_current(np.column_stack([low + high, high]), period)
    assert 50.0 < JUDGEMENT_BAND_HZ < 300.0
    # The 300 Hz tone goes, the 50 Hz one stays, but for a few samples at each end, where the mirrored record
    # has a kink: of the 300 Hz tone's 0.71 r.m.s. about 1 % is left in the last second, which the rules read.
    inner = slice(100, t.size - 100)
    assert np.max(np.abs(banded[inner, 0] - low[inner])) < 0.01 and np.max(np.abs(banded[inner, 1])) < 0.01
    assert np.sqrt(np.mean(banded[-1000:] ** 2, axis=0)) == pytest.approx([math.sqrt(0.5), 0.0], abs=0.02)


def test_at_1_ms_noise_above_the_band_is_no_limit_cycle_and_a_sustained_tone_still_is():
    """Synthetic 1 ms records: 3 % of rated of noise at 150-500 Hz (where a faster loop's extra sensor noise
    lies) on top of an 8 Hz tone that decays after the step, or does not."""
    rated, period = 0.010, 0.001
    t = np.arange(int(6.0 / period)) * period
    spectrum = np.fft.rfft(np.random.default_rng(2).standard_normal((t.size, 2)), axis=0)
    spectrum[np.fft.rfftfreq(t.size, period) < 150.0] = 0.0
    noise = np.fft.irfft(spectrum, n=t.size, axis=0)
    noise *= 0.03 * rated / np.sqrt(np.mean(noise * noise, axis=0))
    after = np.clip(t - margins.STEP_TIME_S, 0.0, None)
    tone = (0.05 * rated * np.sin(2.0 * math.pi * 8.0 * t) * (t >= margins.STEP_TIME_S))[:, None]
    zeros = np.zeros((t.size, 2))
    decaying = margins.limit_cycle(_record(noise + tone * np.exp(-after / 0.3)[:, None], zeros, period), rated, "flat")
    assert decaying["valve_current_hf_rms_fraction"] < margins.HF_CURRENT_FRACTION_LIMIT
    assert decaying["limit_cycle"] is False
    assert margins.limit_cycle(_record(noise + tone, zeros, period), rated, "flat")["limit_cycle"] is True


def _flat_record(config):
    from vehicle_dcc.sim.engine import run_inproc  # noqa: PLC0415

    return run_inproc(config, margins.flat_step_scenario(), "dcc").record


def test_at_1_ms_the_shipped_dcc_is_no_limit_cycle_and_too_much_delay_or_force_gain_is():
    from vehicle_dcc.sim.margin_search import (NOT_DECAYING_FLOOR_FRACTION, NOT_DECAYING_RATIO,  # noqa: PLC0415
                                               scale_force_gain, window_rms)

    rated = REALISTIC_1MS.actuator.rated_current_a
    record = _flat_record(REALISTIC_1MS)
    current, end = record.signals["current_a"], record.steps * 0.001
    # Over the whole band the noise-driven current meets the decay rule's floor and ratio: the case it misread.
    late, early = window_rms(current, 0.001, end - 1.0, 1.0), window_rms(current, 0.001, margins.STEP_TIME_S, 1.0)
    assert late > NOT_DECAYING_FLOOR_FRACTION * rated and late >= NOT_DECAYING_RATIO * early
    assert margins.limit_cycle(record, rated, "flat")["limit_cycle"] is False
    # 12 extra samples (12 ms) sustain a ~7 Hz oscillation, below the 20 Hz detectors: only the decay rule sees it.
    delayed = margins.limit_cycle(_flat_record(REALISTIC_1MS.replace(simulation={"command_delay_samples": 13})),
                                  rated, "flat")
    assert delayed["valve_current_hf_rms_fraction"] < margins.HF_CURRENT_FRACTION_LIMIT
    assert delayed["limit_cycle"] is True
    # The force-loop gain at +6.5 dB sustains the ~26 Hz wheel/oil-column mode.
    forced = margins.limit_cycle(_flat_record(scale_force_gain(REALISTIC_1MS, 10.0 ** (6.5 / 20.0))), rated, "flat")
    assert forced["limit_cycle"] is True


ROOT = default_config_dir().parent


def test_the_period_bench_measures_the_4_ms_margins_the_margins_command_publishes():
    """docs/data/corner_period.json (tools/design/corner_period.py) and docs/data/margins.json (vehicle-dcc margins) are
    two runs of the same measurement at 4 ms."""
    period = json.loads((ROOT / "docs" / "data" / "corner_period.json").read_text())["margins"]["4 ms"]
    published = json.loads((ROOT / "docs" / "data" / "margins.json").read_text())["controllers"]["dcc"]
    for part in ("linear", "simulated"):
        for key in ("gain_margin_db", "phase_margin_deg", "delay_margin_samples", "valve_gain_margin_db",
                    "force_gain_margin_db"):
            if key in published[part]:
                assert period[part][key] == pytest.approx(published[part][key], rel=1e-9), (part, key)


@pytest.mark.control_quality
def test_fresh_1_ms_flat_road_margins_give_the_published_ones():
    """The 1 ms row of docs/corner-results.md's margins table, flat road (the worse road there): the delay scan
    goes past the old limit of 10 samples."""
    from vehicle_dcc.sim.margin_search import simulated_margins  # noqa: PLC0415

    fresh = simulated_margins(REALISTIC_1MS, "dcc", roads=("flat",))["roads"]["flat"]
    pinned = json.loads((ROOT / "docs" / "data" / "corner_period.json").read_text())["margins"]["1 ms"]
    pinned = pinned["simulated"]["roads"]["flat"]
    assert fresh["delay_margin_samples"] > 9
    for key in ("delay_margin_samples", "valve_gain_margin_db", "force_gain_margin_db", "nominal_limit_cycle"):
        assert fresh[key] == pinned[key], key
