"""Simulated stability margins of a corner loop: limit-cycle detection and the margin searches.

Short in-process runs (:func:`vehicle_dcc.sim.engine.run_inproc`) on a flat road with a 10 mm step under
wheel l1 and on an ISO 8608 class C road at 50 km/h find the largest extra command delay, valve-gain
factor (``tolerances.flow_gain_factor``, plant only) and force-loop-gain factor (the DCC's, through
:func:`vehicle_dcc.control.force_loop.scale_force_loop_gain`) with no limit cycle (:func:`limit_cycle`),
by an upward scan for the delay (the last extra sample before the first limit cycle), a doubling then bisection in log space for the gains. The
linearised counterpart is vehicle_dcc/sim/margins.py; docs/margins.md has the definitions.
"""
from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from .. import architectures
from ..errors import ConfigError
from ..params import ProjectConfig

CONTROLLERS = architectures.controlled_names()   # dcc, mpid

# Limit-cycle detection (simulated margins)
HF_CURRENT_FRACTION_LIMIT = 0.10    # valve current r.m.s. above 20 Hz over the rated current
HF_STROKE_LIMIT_M = 0.3e-3          # stroke r.m.s. above 20 Hz
DECAY_WINDOW_S = 1.0                # flat road: the current's r.m.s. in the last window vs. the first
NOT_DECAYING_RATIO = 0.5            # ... after the step: a late r.m.s. at least this fraction = not decaying
NOT_DECAYING_FLOOR_FRACTION = 0.02  # ... and above this fraction of the rated current (over sensor noise)
JUDGEMENT_BAND_HZ = 125.0           # the r.m.s. rules (flat decay, rough growth) read the current below this:
                                    # the shipped 4 ms loop's Nyquist frequency; see band_limited_current
GROWTH_RATIO = 3.0                  # rough road: last window's current r.m.s. over an early window's
ROUGH_SETTLE_S = 1.5                # rough road: the road has faded in; windows start here
GROWN_OVER_NOMINAL = 3.0            # rough road: an absolute detector over its limit counts only when its value
                                    # is also this many times the nominal design's own on the same road
LINE_LOWEST_HZ = 2.0                # rough road: the valve current's strongest spectral line above this ...
LINE_SEGMENT_S = 1.0                # ... in a Welch spectrum of this segment length (1 Hz bins, Hann, 50 %) ...
LINE_PROMINENCE = 100.0             # ... counts as a limit cycle when its bin is this many times the median of
LINE_NEIGHBOUR_BINS = (3, 8)        # ... the bins 3..8 away on either side (a resonance with zeta >~ 0.03 of
                                    # road content stays below ~50) ...
LINE_AMPLITUDE_FRACTION = 0.02      # ... and its r.m.s. (3 bins) is over this fraction of the rated current
STEP_TIME_S = 0.5                   # flat road: the 10 mm step rises under l1 here
STEP_HEIGHT_M = 0.010
STEP_RAMP_S = 0.02
SIM_DURATION_S = 6.0
ROUGH_SPEED_KM_H = 50.0
MAX_GAIN_FACTOR = 16.0              # searches stop at +/- 24 dB
GAIN_BISECTIONS = 5                 # factor resolution 2^(4 / 2^5): ~0.75 dB


def flat_step_scenario(duration_s: float = SIM_DURATION_S):
    """The standing truck; a 10 mm step rises under wheel l1 at STEP_TIME_S over STEP_RAMP_S."""
    from ..model.road import Block, RoadSpec  # noqa: PLC0415
    from ..model.scenarios import Scenario  # noqa: PLC0415

    block = Block(start_m=-0.5, length_m=1.0, height_left_m=STEP_HEIGHT_M, height_right_m=0.0,
                  ramp_start_s=STEP_TIME_S, ramp_time_s=STEP_RAMP_S)
    return Scenario(name="margins_flat_step", description="standing truck, 10 mm step under l1",
                    speed_m_s=0.0, duration_s=duration_s, road=RoadSpec(components=(block,), resolution_m=0.01))


def rough_scenario(duration_s: float = SIM_DURATION_S):
    """ISO 8608 class C, independent tracks, at 50 km/h."""
    from ..model.road import IsoRandomRoad, RoadSpec  # noqa: PLC0415
    from ..model.scenarios import Scenario  # noqa: PLC0415

    road = IsoRandomRoad(iso_class="C", seed=22, start_m=0.0, fade_in_m=5.0)
    return Scenario(name="margins_rough_c50", description="ISO 8608 class C at 50 km/h",
                    speed_m_s=ROUGH_SPEED_KM_H / 3.6, duration_s=duration_s,
                    road=RoadSpec(components=(road,), resolution_m=0.01))


def window_rms(current: np.ndarray, period_s: float, start_s: float, length_s: float) -> float:
    """Worst corner's r.m.s. of the current (its window mean removed) over [start, start + length)."""
    a, b = int(round(start_s / period_s)), int(round((start_s + length_s) / period_s))
    window = current[a:b]
    if window.shape[0] < 2:
        return math.nan
    window = window - window.mean(axis=0)
    return float(np.max(np.sqrt(np.mean(window * window, axis=0))))


def band_limited_current(current: np.ndarray, period_s: float, band_hz: float = JUDGEMENT_BAND_HZ) -> np.ndarray:
    """The valve current (steps x corners) with everything above ``band_hz`` taken out, for the r.m.s.
    rules of :func:`limit_cycle`; the array itself when the sampling's Nyquist frequency is not above it
    (at 4 ms and slower, so every judgement there is bit for bit what it was before the band).

    Why a fixed band (docs/margins.md "The rules at a shorter control period"): the decay rule's floor (2 %
    of rated) and ratio (0.5) were set at 4 ms, where the standing truck's noise drives about 1.2 % of
    rated. The stroke sensor's noise is white with a fixed r.m.s. per sample (``sensors.stroke_noise_m``,
    50 um), and the corner has no rate sensor: its rate estimate is the backward difference over T through
    a first-order low-pass (pole a = exp(-w_r T), w_r = ``force_loop.rate_filter_rad_s``), whose noise is
    (sigma / T) (1 - a) sqrt(2 / (1 + a)): 17, 29 and 38 mm/s at 4, 2 and 1 ms. The rate feed-forward
    carries it into the valve (the pressure noise adds ~0.4 % of rated at any period), so the standing
    truck's current r.m.s. grows in proportion, to ~2.1 % and ~2.7 % of rated; at 1 ms that alone met
    both the floor and the ratio (the last second's r.m.s. over half the first second's after the step).
    The growth is all above 125 Hz: a difference's noise density at a given frequency scales with
    sigma^2 T w^2, so below 125 Hz the noise current falls with the period instead.

    Every oscillation this loop sustains lies far below 125 Hz (at the margins: ~6-7 Hz with extra delay,
    the ~26 Hz wheel/oil-column mode with a raised force gain, at 4, 2 and 1 ms alike), behind a 5 ms
    spool (-3 dB at 32 Hz). Reading the current in 0-125 Hz (the band a 4 ms loop samples) makes the
    rules' thresholds physical currents, independent of the period. An oscillation above the band is
    still seen by the 20 Hz detectors, which read the whole band.

    A brick-wall cut on the FFT of the whole record, per corner, mirrored at its end first (record then
    its reverse: a periodic signal with no jump where the rough road's record ends away from where it
    began, so no leakage and no ringing into the last window, which the rules read).
    """
    current = np.asarray(current, dtype=np.float64)
    nyquist = 0.5 / period_s
    steps = current.shape[0]
    if not nyquist > band_hz * (1.0 + 1e-9) or steps < 2:
        return current
    mirrored = np.concatenate([current, current[::-1]], axis=0)
    spectrum = np.fft.rfft(mirrored, axis=0)
    spectrum[np.fft.rfftfreq(2 * steps, period_s) > band_hz] = 0.0
    return np.fft.irfft(spectrum, n=2 * steps, axis=0)[:steps]


def spectral_line(current: np.ndarray, period_s: float, start_s: float, rated_current_a: float) -> dict[str, float]:
    """The strongest narrow line of the valve current after ``start_s`` over every corner: its
    frequency [Hz], prominence (its Welch bin over the median of the bins LINE_NEIGHBOUR_BINS away on
    both sides) and r.m.s. over the rated current (the bin and its two neighbours)."""
    from scipy.signal import welch  # noqa: PLC0415

    a = int(round(start_s / period_s))
    window = np.asarray(current[a:], dtype=np.float64)
    best = {"line_frequency_hz": math.nan, "line_prominence": 0.0, "line_rms_fraction": 0.0}
    segment = int(round(LINE_SEGMENT_S / period_s))
    if window.shape[0] < 2 * segment or not np.all(np.isfinite(window)):
        return best
    near, far = LINE_NEIGHBOUR_BINS
    for j in range(window.shape[1]):
        freq, power = welch(window[:, j] - window[:, j].mean(), fs=1.0 / period_s, nperseg=segment, window="hann")
        band = np.nonzero(freq >= LINE_LOWEST_HZ)[0]
        band = band[(band >= far) & (band < freq.size - far)]
        if band.size == 0:
            continue
        k = int(band[np.argmax(power[band])])
        neighbours = np.concatenate([power[k - far:k - near + 1], power[k + near:k + far + 1]])
        floor = float(np.median(neighbours))
        prominence = float(power[k] / floor) if floor > 0.0 else (math.inf if power[k] > 0.0 else 0.0)
        rms = float(math.sqrt(np.sum(power[k - 1:k + 2]) * (freq[1] - freq[0]))) / rated_current_a
        if prominence > best["line_prominence"]:
            best = {"line_frequency_hz": float(freq[k]), "line_prominence": prominence, "line_rms_fraction": rms}
    return best


def limit_cycle(record, rated_current_a: float, road: str, reference: dict[str, Any] | None = None) -> dict[str, Any]:
    """Whether a run's record shows a limit cycle (a self-sustained oscillation; docs/margins.md), and
    the numbers it is judged on.

    Either road: a non-finite current or a fallback is one.
    - Flat road (``road="flat"``; only the step and sensor noise excite it): either detector of
      :func:`vehicle_dcc.sim.metrics.limit_cycle_metrics` over its limit (current above 20 Hz > 10 %
      rated, stroke above 20 Hz > 0.3 mm), or an oscillation that does not die out: the current's r.m.s.
      over the last DECAY_WINDOW_S is at least NOT_DECAYING_RATIO of its r.m.s. over the DECAY_WINDOW_S
      after the step, and above NOT_DECAYING_FLOOR_FRACTION of the rated current. Both r.m.s. values are
      of the current below JUDGEMENT_BAND_HZ (:func:`band_limited_current`: at a control period under
      4 ms the sensor noise's extra current lies above it, and met the floor and ratio on its own).
    - Rough road: the road's own content above 20 Hz, driven through the lightly damped wheel/oil
      mode, can put the stroke detector over 0.3 mm on a design that is fine, so a detector over its
      limit counts only when its value is also GROWN_OVER_NOMINAL x that of ``reference`` (the nominal
      design's own result on this road; without one it does not count). A limit cycle is also a narrow
      line in the valve current (:func:`spectral_line`: prominence >= LINE_PROMINENCE, r.m.s. >=
      LINE_AMPLITUDE_FRACTION of rated), or growth: the last window's r.m.s. over GROWTH_RATIO x that of
      the window starting at ROUGH_SETTLE_S (both below JUDGEMENT_BAND_HZ, as on the flat road).
    """
    from .metrics import limit_cycle_metrics  # noqa: PLC0415

    signals = record.signals
    current = signals["current_a"]
    period = record.control_period_s
    out: dict[str, Any] = dict(limit_cycle_metrics(record, rated_current_a))
    end = record.steps * period
    banded = band_limited_current(current, period)   # the r.m.s. rules' current: 0-JUDGEMENT_BAND_HZ
    late = window_rms(banded, period, end - DECAY_WINDOW_S, DECAY_WINDOW_S)
    broken = (not np.all(np.isfinite(current)) or bool(np.any(signals["fallback"])))
    hf = out["valve_current_hf_rms_fraction"]
    stroke = out["stroke_hf_rms_m"]
    over = not (hf <= HF_CURRENT_FRACTION_LIMIT) or not (stroke <= HF_STROKE_LIMIT_M)
    if road == "flat":
        early = window_rms(banded, period, STEP_TIME_S, DECAY_WINDOW_S)
        out["late_over_early_current_rms"] = late / early if early > 0.0 else math.inf
        oscillating = over or (late >= NOT_DECAYING_RATIO * early
                               and late > NOT_DECAYING_FLOOR_FRACTION * rated_current_a)
    else:
        early = window_rms(banded, period, ROUGH_SETTLE_S, DECAY_WINDOW_S)
        out["late_over_early_current_rms"] = late / early if early > 0.0 else math.inf
        out.update(spectral_line(current, period, ROUGH_SETTLE_S, rated_current_a))
        grown = False
        if over and reference is not None:
            grown = (not (hf <= GROWN_OVER_NOMINAL * reference["valve_current_hf_rms_fraction"])
                     and not (hf <= HF_CURRENT_FRACTION_LIMIT)) or \
                    (not (stroke <= GROWN_OVER_NOMINAL * reference["stroke_hf_rms_m"])
                     and not (stroke <= HF_STROKE_LIMIT_M))
        line = (out["line_prominence"] >= LINE_PROMINENCE
                and out["line_rms_fraction"] >= LINE_AMPLITUDE_FRACTION)
        out["hf_detector_grown_over_nominal"] = bool(grown)
        out["spectral_line"] = bool(line)
        oscillating = late > GROWTH_RATIO * early or line or grown
    out["limit_cycle"] = bool(broken or oscillating)
    return out


def scale_force_gain(config: ProjectConfig, factor: float) -> ProjectConfig:
    """The DCC's force-loop gain times ``factor`` (control.force_loop.scale_force_loop_gain: K_f and K_I
    of the impedance rule for the stroke-servo cascade, the crossover for the velocity-compensated loop)."""
    from ..control.force_loop import scale_force_loop_gain  # noqa: PLC0415

    return scale_force_loop_gain(config, factor)


def judge(config: ProjectConfig, controller: str, road: str, duration_s: float = SIM_DURATION_S,
          reference: dict[str, Any] | None = None) -> dict[str, Any]:
    """One run of ``controller`` on ``road`` ("flat" | "rough") judged by :func:`limit_cycle`
    (``reference``: the nominal design's judgement on that road)."""
    from .engine import run_inproc  # noqa: PLC0415

    scenario = flat_step_scenario(duration_s) if road == "flat" else rough_scenario(duration_s)
    try:
        result = run_inproc(config, scenario, controller)
    except (ValueError, FloatingPointError, OverflowError) as err:
        return {"limit_cycle": True, "error": str(err)}
    return limit_cycle(result.record, config.actuator.rated_current_a, road, reference)


def _largest_delay(stable: Callable[[int], bool], high: int) -> int | None:
    """Largest k in [0, high] with stable(j) for every j <= k, by scanning up from 0 (at most high + 1 runs;
    a bisection trusted monotonicity, and a slow oscillation at a large delay can pass the rough road's
    criterion); None if stable(0) is False."""
    if not stable(0):
        return None
    k = 0
    while k < high and stable(k + 1):
        k += 1
    return k


def _largest_factor_db(stable: Callable[[float], bool]) -> float:
    """Largest factor (in dB) with stable(factor), by doubling/halving then bisection in log space,
    clipped at +/- 20 log10(MAX_GAIN_FACTOR)."""
    limit = math.log2(MAX_GAIN_FACTOR)
    if stable(1.0):
        lo, hi = 0.0, None
        e = 1.0
        while e <= limit:
            if stable(2.0 ** e):
                lo = e
                e += 1.0
            else:
                hi = e
                break
        if hi is None:
            return 20.0 * math.log10(2.0 ** lo)
    else:
        hi, lo = 0.0, None
        e = -1.0
        while e >= -limit:
            if stable(2.0 ** e):
                lo = e
                break
            hi = e
            e -= 1.0
        if lo is None:
            return 20.0 * math.log10(2.0 ** -limit)
    for _ in range(GAIN_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if stable(2.0 ** mid):
            lo = mid
        else:
            hi = mid
    return 20.0 * math.log10(2.0 ** lo)


def simulated_margins(config: ProjectConfig, controller: str, *, duration_s: float = SIM_DURATION_S,
                      roads: tuple[str, ...] = ("flat", "rough"),
                      progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The simulated margins of ``controller``: the worst over ``roads`` in the top-level keys, each
    road's own under ``roads``. Delay margin in extra samples (None: the nominal design limit-cycles),
    gain margins in dB (negative: only a reduced gain is free of limit cycles)."""
    if controller not in CONTROLLERS:
        raise ConfigError(f"controller = {controller!r}: margins are measured for {', '.join(CONTROLLERS)}")
    from ..params import parameter_specs  # noqa: PLC0415

    base_delay = int(config.simulation.command_delay_samples)
    # The scan stops at the parameter's own bound (40 samples: 160 ms at 4 ms, 40 ms at 1 ms).
    max_extra = int(parameter_specs()["simulation.command_delay_samples"].high) - base_delay
    per_road: dict[str, dict[str, Any]] = {}
    runs = [0]

    def tell(text: str) -> None:
        if progress is not None:
            progress(f"{controller}: {text} (run {runs[0]})")

    for road in roads:
        runs[0] += 1
        tell(f"{road} road, nominal")
        nominal = judge(config, controller, road, duration_s)
        # The nominal run is the rough road's reference for the absolute detectors (None: it limit-cycles).
        reference = None if nominal["limit_cycle"] else nominal

        def check(cfg: ProjectConfig, what: str) -> bool:
            runs[0] += 1
            tell(f"{road} road, {what}")
            return not judge(cfg, controller, road, duration_s, reference)["limit_cycle"]

        entry: dict[str, Any] = {}
        entry["nominal_limit_cycle"] = bool(nominal["limit_cycle"])
        entry["nominal"] = {k: v for k, v in nominal.items() if isinstance(v, (bool, int, float, str))}
        entry["delay_margin_samples"] = _largest_delay(
            lambda k: check(config.replace(simulation={"command_delay_samples": base_delay + k}), f"delay +{k}"),
            max_extra)
        flow = float(config.tolerances.flow_gain_factor)
        entry["valve_gain_margin_db"] = _largest_factor_db(
            lambda f: check(config.replace(tolerances={"flow_gain_factor": flow * f}), f"valve gain x{f:.3g}"))
        if controller == "dcc":
            entry["force_gain_margin_db"] = _largest_factor_db(
                lambda f: check(scale_force_gain(config, f), f"force gain x{f:.3g}"))
        per_road[road] = entry
    out: dict[str, Any] = {}
    for key in ("delay_margin_samples", "valve_gain_margin_db", "force_gain_margin_db"):
        values = [e.get(key) for e in per_road.values() if key in e]
        if values:
            out[key] = None if any(v is None for v in values) else min(values)
    out["nominal_limit_cycle"] = any(e["nominal_limit_cycle"] for e in per_road.values())
    out["runs"] = runs[0]
    out["duration_s"] = duration_s
    out["roads"] = per_road
    return out


__all__ = ["band_limited_current", "flat_step_scenario", "judge", "limit_cycle", "rough_scenario", "scale_force_gain",
           "simulated_margins", "spectral_line", "window_rms"]
