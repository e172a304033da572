"""ISO 2631-1 W_k weighting, weighted RMS and VDV, checked against the standard and closed forms."""
from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_dcc.errors import ConfigError
from vehicle_dcc.sim.comfort import vdv, weighted_rms, weighted_rms_and_vdv, wk_filter, wk_frequency_response

FS = 250.0  # the simulator's 4 ms control period

# ISO 2631-1:1997 Table 3, weighting W_k: nominal one-third-octave band centre [Hz] and factor x 1000,
# as printed (three significant figures). Kept as strings so each entry carries its own precision.
TABLE3_WK = [
    ("0.1", "31.2"), ("0.125", "48.6"), ("0.16", "79.0"), ("0.2", "121"), ("0.25", "182"),
    ("0.315", "263"), ("0.4", "352"), ("0.5", "418"), ("0.63", "459"), ("0.8", "477"), ("1", "482"),
    ("1.25", "484"), ("1.6", "494"), ("2", "531"), ("2.5", "631"), ("3.15", "804"), ("4", "967"),
    ("5", "1039"), ("6.3", "1054"), ("8", "1036"), ("10", "988"), ("12.5", "902"), ("16", "768"),
    ("20", "636"), ("25", "513"), ("31.5", "405"), ("40", "314"), ("50", "246"), ("63", "186"),
    ("80", "132"), ("100", "88.7"), ("125", "54.0"), ("160", "28.5"), ("200", "15.2"), ("250", "7.90"),
    ("315", "3.98"), ("400", "1.95"),
]


def _unit(printed: str) -> float:
    """One unit in the last printed digit of a tabulated value."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return 10.0 ** (-decimals)


@pytest.mark.parametrize("freq, factor", TABLE3_WK, ids=[f for f, _ in TABLE3_WK])
def test_analog_response_matches_table3(freq, factor):
    """Table 3 tabulates the Annex A formula at the nominal band centres to three significant
    figures, so the exact analog |W_k| must agree with each entry to within the table's own
    precision: one unit in the last printed digit (<= 0.83 % or 0.07 dB anywhere in the table,
    at the 121 entry; far inside a +-1 dB allowance). A full unit rather than half of one because
    a few entries (1.25 Hz: 484, 16 Hz: 768) sit 0.55-0.70 units from the formula, i.e. the table
    was rounded from slightly different intermediate values. Measured worst case: 0.70 units
    (16 Hz) and 0.024 dB (80 Hz) over 0.1-400 Hz."""
    h = wk_frequency_response(float(freq)) * 1000.0
    assert abs(h - float(factor)) <= _unit(factor) + 1e-9, f"{freq} Hz: {h:.3f} vs table {factor}"


def test_analog_response_is_vectorised_and_has_the_standard_shape():
    f = np.array([0.5, 1.0, 80.0])
    assert wk_frequency_response(f).shape == (3,)
    # plateau near (f5/f6)^2 ~ 0.5 between 1 and 2 Hz, peak near 6.3 Hz just above 1, falling beyond
    assert wk_frequency_response(0.0) == 0.0
    assert max(wk_frequency_response(np.linspace(0.5, 80.0, 2000))) == pytest.approx(1.0545, abs=1e-3)


def _steady_amplitude(freq: float, fs: float = FS, seconds: float = 60.0, tail_periods: int = 10) -> float:
    """Amplitude of the weighted output for a unit sine, fitted by least squares over the last
    tail_periods whole periods (after the filters' start transient has died away)."""
    t = np.arange(int(round(seconds * fs))) / fs
    y = wk_filter(np.sin(2.0 * np.pi * freq * t), fs)
    n = int(round(tail_periods * fs / freq))
    tt, yy = t[-n:], y[-n:]
    basis = np.column_stack([np.sin(2.0 * np.pi * freq * tt), np.cos(2.0 * np.pi * freq * tt)])
    coef, *_ = np.linalg.lstsq(basis, yy, rcond=None)
    return float(np.hypot(*coef))


def _warp_db(freq: float, fs: float = FS, f_prewarp: float = 12.5) -> float:
    """How far the bilinear transform, pre-warped at the a-v transition's 12.5 Hz, bends that
    section's 1/f slope at freq above the corner (in dB): tan(pi f/fs)/tan(pi f3/fs) against f/f3.
    Below the corner the section is flat and there is no slope to bend: 0."""
    if freq <= f_prewarp:
        return 0.0
    ratio = (math.tan(math.pi * freq / fs) / math.tan(math.pi * f_prewarp / fs)) / (freq / f_prewarp)
    return abs(20.0 * math.log10(ratio))


@pytest.mark.parametrize("freq", [0.5, 1.0, 2.0, 4.0, 6.3, 8.0, 12.5, 16.0, 20.0, 30.0])
def test_discrete_filter_gain_matches_the_analog_response(freq):
    """Steady-state gain of the 250 Hz filter for a sine against the exact analog |W_k|.

    Tolerance: 0.05 dB, plus above 12.5 Hz the bilinear frequency warping of the transition's
    slope. Each corner is exact by pre-warping, and below 12.5 Hz every corner is so far under
    Nyquist that warping is negligible (0.05 dB covers it); above, the transition's 1/f slope is
    seen at a warped frequency, 0.05 dB at 16 Hz, 0.11 dB at 20 Hz and 0.35 dB at 30 Hz. Measured
    errors: <= 0.012 dB up to 12.5 Hz, -0.03 dB at 16 Hz, -0.09 dB at 20 Hz, -0.32 dB at 30 Hz."""
    measured = _steady_amplitude(freq)
    expected = wk_frequency_response(freq)
    error_db = 20.0 * math.log10(measured / expected)
    assert abs(error_db) <= 0.05 + _warp_db(freq), f"{freq} Hz: {error_db:+.4f} dB"


def test_discrete_filter_is_within_a_tenth_of_a_db_over_the_core_comfort_band():
    """Over 0.5-16 Hz, where W_k weights most, the 250 Hz realisation is within 0.1 dB of the analog."""
    for freq in (0.5, 0.8, 1.25, 2.5, 3.15, 5.0, 10.0, 16.0):
        err = 20.0 * math.log10(_steady_amplitude(freq) / wk_frequency_response(freq))
        assert abs(err) < 0.1, f"{freq} Hz: {err:+.4f} dB"


def _sine(freq: float, amplitude: float, seconds: float, fs: float = FS) -> np.ndarray:
    t = np.arange(int(round(seconds * fs))) / fs
    return amplitude * np.sin(2.0 * np.pi * freq * t)


def test_vdv_of_a_sine_matches_the_closed_form():
    """For a_w = A_w sin(wt), the integral of a_w^4 over whole periods is A_w^4 * 3T/8. The filter is
    causal, so the weighted output over [0, T1] is the same in a T1 and a T2 record: VDV(T2)^4 -
    VDV(T1)^4 is the integral over [T1, T2] alone, free of the start transient once T1 is long.
    A_w = A * |W_k(4 Hz)| = A * 0.967 from Table 3 (rounding 0.05 %), the 250 Hz filter is within
    0.06 % of the analog at 4 Hz, and a 4 Hz sine's a^4 rectangle sum over whole periods is exact,
    so 0.2 % on the fourth root is ample."""
    amplitude, t1, t2 = 1.5, 20.0, 80.0  # 4 Hz: 80 and 320 whole periods, 62.5 samples each
    dose4 = vdv(_sine(4.0, amplitude, t2), FS) ** 4 - vdv(_sine(4.0, amplitude, t1), FS) ** 4
    a_w = amplitude * 0.967
    assert dose4 ** 0.25 == pytest.approx(a_w * (3.0 * (t2 - t1) / 8.0) ** 0.25, rel=2e-3)


def test_vdv_scales_linearly_and_with_the_fourth_root_of_duration():
    a = _sine(6.3, 1.0, 40.0)
    assert vdv(3.0 * a, FS) == pytest.approx(3.0 * vdv(a, FS), rel=1e-12)
    long = vdv(_sine(6.3, 1.0, 640.0), FS)
    assert long / vdv(_sine(6.3, 1.0, 40.0), FS) == pytest.approx(16.0 ** 0.25, rel=5e-3)


def test_weighted_rms_of_a_4hz_sine():
    """a_w of A sin(2 pi 4 t) is A/sqrt(2) * |W_k(4)| = A/sqrt(2) * 0.967 (Table 3). Over 120 s the
    start transient (a couple of seconds of a decaying response) moves the mean square by well under
    0.5 %; table rounding and the discrete filter add < 0.1 %."""
    amplitude = 2.0
    assert weighted_rms(_sine(4.0, amplitude, 120.0), FS) == pytest.approx(amplitude / math.sqrt(2.0) * 0.967,
                                                                          rel=5e-3)


def test_weighting_removes_a_constant_offset():
    """The 0.4 Hz high-pass: a constant (e.g. an uncompensated 1 g) decays to nothing after weighting."""
    y = wk_filter(np.full(int(60 * FS), 9.81), FS)
    assert abs(y[-1]) < 1e-6 and np.sqrt(np.mean(y[-int(10 * FS):] ** 2)) < 1e-6


def test_short_input_still_gives_a_number():
    assert math.isfinite(weighted_rms([0.5], FS)) and math.isfinite(vdv([0.5, -0.5, 0.2], FS))


@pytest.mark.parametrize("fs, needle", [(0.0, "0.0"), (-250.0, "-250.0"), (float("nan"), "nan"),
                                        (float("inf"), "inf"), ("fast", "fast"), (20.0, "20.0")])
@pytest.mark.parametrize("func", [wk_filter, weighted_rms, vdv, weighted_rms_and_vdv])
def test_bad_sample_rate_is_a_config_error_naming_it(func, fs, needle):
    with pytest.raises(ConfigError, match=needle):
        func(np.ones(100), fs)


@pytest.mark.parametrize("func", [wk_filter, weighted_rms, vdv, weighted_rms_and_vdv])
def test_bad_signal_is_a_config_error_naming_it(func):
    with pytest.raises(ConfigError, match="empty"):
        func(np.array([]), FS)
    with pytest.raises(ConfigError, match=r"nan at sample 3"):
        func(np.array([0.0, 1.0, 2.0, np.nan, 4.0]), FS)
    with pytest.raises(ConfigError, match=r"inf at sample 1"):
        func([0.0, -np.inf], FS)
    with pytest.raises(ConfigError, match="shape"):
        func(np.ones((3, 2)), FS)


def test_one_filtering_gives_both_figures_exactly():
    accel = _sine(4.0, 1.0, 10.0) + 0.3 * _sine(11.0, 1.0, 10.0)
    assert weighted_rms_and_vdv(accel, FS) == (weighted_rms(accel, FS), vdv(accel, FS))


def test_bad_frequency_is_a_config_error_naming_it():
    with pytest.raises(ConfigError, match="-1.0"):
        wk_frequency_response(-1.0)


def test_metrics_carry_the_comfort_values():
    """compute_metrics adds W_k RMS and VDV of the body acceleration at 1/control_period_s."""
    from vehicle_dcc.sim.engine import RunRecorder  # noqa: PLC0415
    from vehicle_dcc.sim.metrics import compute_metrics  # noqa: PLC0415

    recorder = RunRecorder(("l1", "r1", "l2", "r2"), 0.004)
    accel = _sine(4.0, 1.0, 60.0)
    for k, a in enumerate(accel):
        recorder.add({"time_s": k * 0.004, "heave_m": 0.0, "pitch_rad": 0.0, "roll_rad": 0.0,
                      "body_accel_m_s2": float(a), "actuator_force_n": np.zeros(4), "tire_force_n": np.zeros(4),
                      "stroke_m": np.zeros(4)}, None)
    m = compute_metrics(recorder.finish())
    assert m["body_accel_wk_rms"] == pytest.approx(0.967 / math.sqrt(2.0), rel=1e-2)
    assert m["body_accel_vdv"] == pytest.approx(0.967 * (3.0 * 60.0 / 8.0) ** 0.25, rel=1e-2)
    assert m["body_accel_rms"] == pytest.approx(1.0 / math.sqrt(2.0), rel=1e-3)
