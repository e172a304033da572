"""Ride comfort as ISO 2631-1:1997 measures it: the W_k frequency weighting, weighted RMS and VDV.

This module owns the vertical (z-axis, seated) weighting W_k of ISO 2631-1:1997 Annex A: its exact
analog magnitude (:func:`wk_frequency_response`), its discrete realisation at a given sample rate
(:func:`wk_filter`), and the two single-number ratings computed from the weighted acceleration
a_w(t): the weighted r.m.s. a_w = sqrt(mean(a_w^2)) [m/s^2] (:func:`weighted_rms`) and the
vibration dose value VDV = (integral of a_w(t)^4 dt)^(1/4) [m/s^1.75] (:func:`vdv`).

W_k is the product of four analog sections (p = j*2*pi*f, w_i = 2*pi*f_i):

* band-limiting high-pass  H_h = p^2 / (p^2 + p*w1/Q1 + w1^2),            f1 = 0.4 Hz, Q1 = 1/sqrt(2)
* band-limiting low-pass   H_l = w2^2 / (p^2 + p*w2/Q2 + w2^2),           f2 = 100 Hz, Q2 = 1/sqrt(2)
* acceleration-velocity transition
                           H_t = (1 + p/w3) / (1 + p/(Q4*w4) + p^2/w4^2),  f3 = f4 = 12.5 Hz, Q4 = 0.63
* upward step              H_s = (1 + p/(Q5*w5) + p^2/w5^2) / (1 + p/(Q6*w6) + p^2/w6^2) * (w5/w6)^2,
                                                                f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91

with overall gain K = 1. Pure numpy/scipy; no ROS. See docs/comfort.md for the measured accuracy.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from ..errors import ConfigError

# ISO 2631-1:1997 Table A.2 (the same numbers as ISO 8041), weighting W_k.
F1_HZ, Q1 = 0.4, 1.0 / math.sqrt(2.0)      # band-limiting high-pass (2nd-order Butterworth)
F2_HZ, Q2 = 100.0, 1.0 / math.sqrt(2.0)    # band-limiting low-pass (2nd-order Butterworth)
F3_HZ, F4_HZ, Q4 = 12.5, 12.5, 0.63        # acceleration-velocity transition
F5_HZ, Q5, F6_HZ, Q6 = 2.37, 0.91, 3.35, 0.91  # upward step
K = 1.0


def _w(f_hz: float) -> float:
    return 2.0 * math.pi * f_hz


def _analog_sections() -> list[tuple[list[float], list[float]]]:
    """The four analog sections as (numerator, denominator) polynomials in s, highest power first."""
    w1, w2, w3, w4, w5, w6 = (_w(f) for f in (F1_HZ, F2_HZ, F3_HZ, F4_HZ, F5_HZ, F6_HZ))
    return [
        ([1.0, 0.0, 0.0], [1.0, w1 / Q1, w1 * w1]),
        ([0.0, 0.0, w2 * w2], [1.0, w2 / Q2, w2 * w2]),
        ([0.0, 1.0 / w3, 1.0], [1.0 / (w4 * w4), 1.0 / (Q4 * w4), 1.0]),
        ([(w5 / w6) ** 2 / (w5 * w5), (w5 / w6) ** 2 / (Q5 * w5), (w5 / w6) ** 2],
         [1.0 / (w6 * w6), 1.0 / (Q6 * w6), 1.0]),
    ]


def wk_frequency_response(f_hz) -> np.ndarray | float:
    """|W_k(j*2*pi*f)| of the analog weighting, exactly as Annex A defines it (dimensionless).

    Accepts a scalar or an array of frequencies in Hz (>= 0); returns the same shape.
    """
    f = np.asarray(f_hz, dtype=float)
    if not np.all(np.isfinite(f)) or np.any(f < 0.0):
        raise ConfigError(f"wk_frequency_response: frequencies must be finite and >= 0 Hz, got {f_hz!r}")
    s = 2j * np.pi * f
    h = np.full(f.shape, K, dtype=complex)
    for num, den in _analog_sections():
        h = h * np.polyval(num, s) / np.polyval(den, s)
    mag = np.abs(h)
    return float(mag) if mag.ndim == 0 else mag


def _check_rate(sample_rate_hz) -> float:
    try:
        fs = float(sample_rate_hz)
    except (TypeError, ValueError):
        raise ConfigError(f"sample rate must be a positive number of Hz, got {sample_rate_hz!r}") from None
    if not math.isfinite(fs) or fs <= 0.0:
        raise ConfigError(f"sample rate must be a positive finite number of Hz, got {sample_rate_hz!r}")
    return fs


def _check_signal(accel) -> np.ndarray:
    try:
        a = np.asarray(accel, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"acceleration must be a 1-D array of numbers, got {accel!r}") from None
    if a.ndim != 1:
        raise ConfigError(f"acceleration must be a 1-D array, got shape {a.shape}")
    if a.size == 0:
        raise ConfigError("acceleration must not be empty, got an array of 0 samples")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise ConfigError(f"acceleration must be finite, got {float(a[bad[0]])!r} at sample {int(bad[0])}"
                          f" ({bad.size} non-finite sample(s))")
    return a


def _prewarp(f_hz: float, fs: float) -> float:
    """The analog angular frequency that the bilinear transform at fs maps onto f_hz exactly."""
    return 2.0 * fs * math.tan(math.pi * f_hz / fs)


def wk_sos(sample_rate_hz: float) -> np.ndarray:
    """The discrete W_k at sample_rate_hz as second-order sections (scipy ``sos`` layout).

    A new copy of the design (:func:`_wk_sos_design`, kept per sample rate: the design costs more than
    filtering a 20 s run's record with it, and every run's metrics want it twice).

    Four rows (high-pass, low-pass, transition, step), three when fs <= 200 Hz (see below).

    Each analog section goes through the bilinear transform s = 2*fs*(z - 1)/(z + 1) after its own
    corner frequencies have been pre-warped (w -> 2*fs*tan(w/(2*fs))), so each corner lands on
    the right frequency; the upward step pre-warps f5 (zeros) and f6 (poles) separately and keeps
    the analog gain (w5/w6)^2, so its low-frequency plateau stays exact.

    The 100 Hz low-pass at the simulator's 250 Hz (Nyquist 125 Hz): the standard's band limit sits
    at 0.8 of Nyquist, where no digital filter can follow the analog curve (the bilinear transform
    folds the analog axis 100 Hz..infinity into 100..125 Hz and puts a zero at Nyquist). We keep
    the section, pre-warped so that its -3 dB point is exactly at 100 Hz, because it is part of
    W_k's definition and the result then has a clean zero at Nyquist instead of a finite gain.
    What we accept: the whole digital chain is within 0.05 dB of the analog W_k up to 16 Hz,
    -0.32 dB at 30 Hz, -0.96 dB at 50 Hz, -2.65 dB at 80 Hz and -7.7 dB at 100 Hz (measured;
    see docs/comfort.md). That high-end error comes mostly from the frequency warping of the
    acceleration-velocity transition's 1/f slope, not from the low-pass: dropping the low-pass
    changes it by less than 0.05 dB below 50 Hz and by 0.3 dB at 80 Hz, so it would buy nothing
    where W_k matters (W_k is already -7.4 dB at 30 Hz and -17.6 dB at 80 Hz, and a vehicle
    body has little energy there). Sampling faster is the only true fix (the standard's band runs
    to 80 Hz, which wants fs of 1 kHz or more). If f2 is at or above Nyquist (fs <= 200 Hz) the
    low-pass cannot be realised at all and is left out: the sampled signal has no content above
    Nyquist for it to remove, and the rest of the chain is unchanged.
    """
    return _wk_sos_design(_check_rate(sample_rate_hz)).copy()


@functools.lru_cache(maxsize=16)
def _wk_sos_design(fs: float) -> np.ndarray:
    """The design of :func:`wk_sos` at the checked rate ``fs`` (cached; callers get copies)."""
    nyquist = fs / 2.0
    if max(F1_HZ, F3_HZ, F4_HZ, F5_HZ, F6_HZ) >= nyquist:
        raise ConfigError(f"sample rate {fs!r} Hz is too low for W_k: its corners up to"
                          f" {max(F3_HZ, F4_HZ)} Hz must lie below Nyquist ({nyquist} Hz)")
    w1, w3, w4, w5, w6 = (_prewarp(f, fs) for f in (F1_HZ, F3_HZ, F4_HZ, F5_HZ, F6_HZ))
    g = (_w(F5_HZ) / _w(F6_HZ)) ** 2
    sections = [([1.0, 0.0, 0.0], [1.0, w1 / Q1, w1 * w1])]
    if F2_HZ < nyquist:
        w2 = _prewarp(F2_HZ, fs)
        sections.append(([0.0, 0.0, w2 * w2], [1.0, w2 / Q2, w2 * w2]))
    sections += [([0.0, 1.0 / w3, 1.0], [1.0 / (w4 * w4), 1.0 / (Q4 * w4), 1.0]),
                 ([g / (w5 * w5), g / (Q5 * w5), g], [1.0 / (w6 * w6), 1.0 / (Q6 * w6), 1.0])]
    from scipy import signal  # noqa: PLC0415  (imported where used: sim.metrics._high_pass_sos says why)

    rows = []
    for num, den in sections:
        b, a = signal.bilinear(num, den, fs=fs)  # both 3 long: every section is biquadratic
        rows.append(np.concatenate([b / a[0], a / a[0]]))
    sos = np.array(rows)
    sos[0, :3] *= K
    return sos


def wk_filter(accel, sample_rate_hz: float) -> np.ndarray:
    """The W_k-weighted acceleration a_w(t) [same unit as accel], causal, from rest.

    The filter starts from zero state (as an instrument switched on at the first sample), so the
    first ~2 s carry the 0.4 Hz high-pass's start transient if accel does not start at 0.
    """
    from scipy import signal  # noqa: PLC0415

    a = _check_signal(accel)
    return signal.sosfilt(wk_sos(sample_rate_hz), a)


def _rms(aw: np.ndarray) -> float:
    return float(np.sqrt(np.mean(aw * aw)))


def _vdv(aw: np.ndarray, fs: float) -> float:
    return float((np.sum(aw ** 4) / fs) ** 0.25)


def weighted_rms(accel, sample_rate_hz: float) -> float:
    """ISO 2631-1 weighted r.m.s. acceleration a_w = sqrt(mean(a_w(t)^2)) [m/s^2 for m/s^2 input]."""
    return _rms(wk_filter(accel, sample_rate_hz))


def vdv(accel, sample_rate_hz: float) -> float:
    """ISO 2631-1 vibration dose value (integral of a_w(t)^4 dt)^(1/4) [m/s^1.75 for m/s^2 input].

    The integral is the rectangle sum sum(a_w^4) / fs over the record's duration.
    """
    fs = _check_rate(sample_rate_hz)
    return _vdv(wk_filter(accel, fs), fs)


def weighted_rms_and_vdv(accel, sample_rate_hz: float) -> tuple[float, float]:
    """(:func:`weighted_rms`, :func:`vdv`) from one W_k filtering of ``accel`` (a run's metrics want both)."""
    fs = _check_rate(sample_rate_hz)
    aw = wk_filter(accel, fs)
    return _rms(aw), _vdv(aw, fs)
