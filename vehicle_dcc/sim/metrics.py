"""The comparison metrics of a run, computed from its :class:`~vehicle_dcc.sim.engine.RunRecord`.

Body acceleration is the vertical acceleration at the centre of mass (where the paper's IMU
sits); PTP is max - min over the whole run, RMS is sqrt(mean(a^2)) (the paper's Table 2/3
quantities). Pure functions of the record: the same record gives the same numbers, bit for bit.
Ride comfort as ISO 2631-1 rates it (W_k-weighted RMS and VDV of the same signal) comes from
:mod:`vehicle_dcc.sim.comfort`.

What a suspension engineer reports besides comfort (issue 22 item 3), from the record and a
:class:`MetricContext` (the constants the record does not hold: static tire load, rated current,
supply pressure, speed):

- road holding: ``tire_load_rms_ratio`` {corner: r.m.s.(F_tire - F_static) / F_static} with
  F_static = (m_s + m_u) g, and ``tire_load_rms_ratio_worst``;
- suspension working space: ``stroke_rms_m`` {corner} and ``stroke_max_excursion_m`` {corner}
  (max |stroke|; the stroke is logged as the deviation from static), each with a ``*_worst``;
- hydraulic power: ``supply_power_kw`` {corner} = mean(supply_flow_m3_s * P_s),
  ``valve_power_kw`` {corner} = mean(valve_power_w) (throttled across the metering edges), each
  with a ``*_total`` over the corners, and ``supply_energy_kj_per_km`` = supply energy over the
  distance driven (= total mean supply power [W] / speed [m/s]);
- limit cycles: ``valve_current_hf_rms_fraction`` and ``stroke_hf_rms_m``
  (:func:`limit_cycle_metrics`).

NaN marks a value the record cannot give: a record without the hydraulic arrays (a bag of a
version before they were logged: its rows carry NaN there) has NaN power figures; no context
(``compute_metrics(record)``) gives NaN for every figure that needs one of its constants; a
standing vehicle (speed 0) has NaN energy per km. With no valve (HPS, the ideal corner) the plant
logs zero flow and power, so the hydraulic figures are 0.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError
from .comfort import weighted_rms_and_vdv

LIMIT_CYCLE_CUTOFF_HZ = 20.0  # the limit-cycle detectors' band: everything above this
LIMIT_CYCLE_FILTER_ORDER = 4  # Butterworth order of the high-pass (applied twice: zero phase)


@dataclass(frozen=True)
class MetricContext:
    """The constants compute_metrics needs that a run record does not hold, in SI units.

    ``static_tire_load_n`` = (m_s + m_u) g per corner, ``rated_current_a`` the valve's rated current,
    ``supply_pressure_pa`` P_s, ``speed_m_s`` the scenario's constant speed (NaN when unknown: an old
    bag that names no scenario).
    """

    static_tire_load_n: float
    rated_current_a: float
    supply_pressure_pa: float
    speed_m_s: float

    @classmethod
    def from_config(cls, config, scenario) -> "MetricContext":
        """From a ProjectConfig and a Scenario (``scenario=None``: speed unknown, NaN)."""
        v, a = config.vehicle, config.actuator
        return cls(static_tire_load_n=(v.corner_static_mass_kg + v.unsprung_mass_kg) * v.gravity_m_s2,
                   rated_current_a=a.rated_current_a, supply_pressure_pa=a.supply_pressure_pa,
                   speed_m_s=float(scenario.speed_m_s) if scenario is not None else math.nan)


def _ptp(values: np.ndarray) -> float:
    return float(np.max(values) - np.min(values))


def _per_corner_ptp(record, key: str) -> dict[str, float]:
    data = record.signals[key]
    return {corner: _ptp(data[:, i]) for i, corner in enumerate(record.corners)}


def _comfort(accel: np.ndarray, control_period_s: float) -> tuple[float, float]:
    """(W_k RMS, VDV) of the body acceleration; NaN for both where they cannot be computed."""
    try:
        fs = 1.0 / control_period_s
        return weighted_rms_and_vdv(accel, fs)
    except (ConfigError, ZeroDivisionError):
        return math.nan, math.nan


def _high_pass_sos(control_period_s: float) -> np.ndarray | None:
    """The 4th-order Butterworth high-pass at LIMIT_CYCLE_CUTOFF_HZ; None if 1/period is too low for it."""
    if not (math.isfinite(control_period_s) and control_period_s > 0.0):
        return None
    design = _high_pass_design(1.0 / control_period_s)
    return None if design is None else design.copy()


@functools.lru_cache(maxsize=16)
def _high_pass_design(fs: float) -> np.ndarray | None:
    """:func:`_high_pass_sos` at the sample rate ``fs`` (cached; callers get copies, which scipy's sosfilt
    needs writable): scipy.signal.butter cost as much as filtering a 20 s record both ways, once per run."""
    if not LIMIT_CYCLE_CUTOFF_HZ < 0.5 * fs:
        return None
    # scipy.signal is imported where it is used: it costs ~0.8 s of CPU, which every node process that
    # imports this package (the plant, for RunRecorder) would otherwise pay at start-up for nothing.
    from scipy.signal import butter  # noqa: PLC0415

    return butter(LIMIT_CYCLE_FILTER_ORDER, LIMIT_CYCLE_CUTOFF_HZ, btype="highpass", fs=fs, output="sos")


def _padlen(sos: np.ndarray, fs: float) -> int:
    """Odd-extension length: three cut-off periods (the start transient settles), at least scipy's default."""
    return max(3 * (2 * sos.shape[0] + 1), math.ceil(3.0 * fs / LIMIT_CYCLE_CUTOFF_HZ))


def _high_pass_rms_worst(data: np.ndarray, sos: np.ndarray | None, fs: float) -> float:
    """max over corners (columns) of the r.m.s. of the zero-phase high-passed signal; NaN if not computable."""
    data = np.asarray(data, dtype=np.float64)
    if data.ndim == 1:
        data = data[:, None]
    if sos is None or data.size == 0 or not np.all(np.isfinite(data)):
        return math.nan
    padlen = _padlen(sos, fs)
    if data.shape[0] <= padlen:
        return math.nan
    from scipy.signal import sosfiltfilt  # noqa: PLC0415  (see _high_pass_sos)

    high = sosfiltfilt(sos, data, axis=0, padtype="odd", padlen=padlen)
    return float(np.max(np.sqrt(np.mean(high * high, axis=0))))


def limit_cycle_metrics(record, rated_current_a: float) -> dict[str, float]:
    """Two limit-cycle detectors: the valve current's and the stroke's r.m.s. above 20 Hz, worst corner.

    - ``valve_current_hf_rms_fraction`` [-]: r.m.s. of ``current_a`` above 20 Hz over ``rated_current_a``;
    - ``stroke_hf_rms_m`` [m]: r.m.s. of ``stroke_m`` above 20 Hz.

    Both are the largest value over the corners. "Above 20 Hz" is a zero-phase high-pass: a 4th-order
    Butterworth (scipy.signal.butter, second-order sections) run forward and backward with
    ``sosfiltfilt``, sampled at 1/``record.control_period_s``. Chosen over an FFT band r.m.s. because
    a record is not periodic: the stroke carries centimetres of road-driven motion at 1-2 Hz, and an
    FFT's leakage from that (falling only as 1/f) would bleed into the band and swamp a micrometre
    chatter, where the filter (squared magnitude, 8th-order roll-off: (2/20)^8 = 1e-8 at 2 Hz) does
    not; running it both ways leaves no phase lag, and the odd extension at each end (three cut-off
    periods long, so the filter's start transient settles before the record begins) keeps the edge
    effect to a few samples: 8 cm of 2 Hz stroke over 10 s reads 0.4 um. The squared Butterworth
    magnitude is 1/(1 + (20 Hz/f)^8): 0.996 at 40 Hz, 0.5 at 20 Hz itself (a tone at the edge counts half).

    NaN (never an error: a run's metrics always come out) when the value cannot be computed: the
    record holds no more samples than the odd extension (max(15, ceil(3 * fs / 20 Hz)) steps: 38 at
    the shipped 4 ms period), its sample rate puts 20 Hz at or above Nyquist (control period >= 25 ms),
    or the signal holds a non-finite sample (legacy bags fill missing fields with NaN). A non-positive or non-finite
    ``rated_current_a`` is a :class:`~vehicle_dcc.errors.ConfigError` naming the value. With no
    valve (HPS, the ideal corner) the current is recorded as zeros and the current detector gives 0.
    """
    rated = float(rated_current_a)
    if not (math.isfinite(rated) and rated > 0.0):
        raise ConfigError(f"rated_current_a = {rated_current_a!r}: the rated current must be a positive finite "
                          "current [A]")
    return _limit_cycles(record, rated)


def _limit_cycles(record, rated: float) -> dict[str, float]:
    """limit_cycle_metrics without the check (``rated`` NaN: the current fraction is NaN)."""
    period = float(record.control_period_s)
    sos = _high_pass_sos(period)
    fs = 1.0 / period if sos is not None else math.nan
    return {
        "valve_current_hf_rms_fraction": _high_pass_rms_worst(record.signals["current_a"], sos, fs) / rated,
        "stroke_hf_rms_m": _high_pass_rms_worst(record.signals["stroke_m"], sos, fs),
    }


def _per_corner(record, values: np.ndarray) -> dict[str, float]:
    return {corner: float(values[i]) for i, corner in enumerate(record.corners)}


def _worst(values: np.ndarray) -> float:
    """The largest per-corner value; NaN if any corner is NaN (np.max propagates it)."""
    return float(np.max(values)) if values.size else math.nan


def _corner_signal(record, key: str) -> np.ndarray:
    """(steps, corners) float array of ``key``; all NaN where the record does not log it."""
    data = record.signals.get(key)
    if data is None:
        return np.full((record.steps, len(record.corners)), math.nan)
    return np.asarray(data, dtype=np.float64)


def engineering_metrics(record, context: MetricContext | None) -> dict[str, Any]:
    """Road holding, working space, hydraulic power and the limit-cycle detectors (module docstring).

    Units: ratios [-], strokes [m], powers [kW], energy [kJ/km]. ``context=None`` gives NaN for every
    figure that needs one of its constants (tire-load ratio, supply power and energy, current fraction).
    """
    nan = math.nan
    tire = _corner_signal(record, "tire_force_n")
    stroke = _corner_signal(record, "stroke_m")
    flow = _corner_signal(record, "supply_flow_m3_s")
    throttled = _corner_signal(record, "valve_power_w")
    static = context.static_tire_load_n if context is not None else nan
    pressure = context.supply_pressure_pa if context is not None else nan
    speed = context.speed_m_s if context is not None else nan

    dynamic = tire - static
    tire_ratio = np.sqrt(np.mean(dynamic * dynamic, axis=0)) / static
    stroke_rms = np.sqrt(np.mean(stroke * stroke, axis=0))
    stroke_max = np.max(np.abs(stroke), axis=0)
    supply_kw = np.mean(flow * pressure, axis=0) / 1e3
    valve_kw = np.mean(throttled, axis=0) / 1e3
    supply_total_kw = float(np.sum(supply_kw))
    # E / d = (P_mean * T) / (v * T) = P_mean / v: W / (m/s) = J/m = kJ/km
    energy = supply_total_kw * 1e3 / speed if (math.isfinite(speed) and speed > 0.0) else nan
    cycles = limit_cycle_metrics(record, context.rated_current_a) if context is not None else \
        _limit_cycles(record, nan)
    return {
        "tire_load_rms_ratio": _per_corner(record, tire_ratio),
        "tire_load_rms_ratio_worst": _worst(tire_ratio),
        "stroke_rms_m": _per_corner(record, stroke_rms),
        "stroke_rms_m_worst": _worst(stroke_rms),
        "stroke_max_excursion_m": _per_corner(record, stroke_max),
        "stroke_max_excursion_m_worst": _worst(stroke_max),
        "supply_power_kw": _per_corner(record, supply_kw),
        "supply_power_kw_total": supply_total_kw,
        "valve_power_kw": _per_corner(record, valve_kw),
        "valve_power_kw_total": float(np.sum(valve_kw)),
        "supply_energy_kj_per_km": energy,
        **cycles,
    }


def compute_metrics(record, context: MetricContext | None = None) -> dict[str, Any]:
    """The metrics dict of issue 4 item 5, plus valve usage (max |current|, saturation fraction), plus
    :func:`engineering_metrics` (road holding, working space, power, limit cycles) with ``context``.

    Every engine passes ``MetricContext.from_config(config, scenario)``; without it the figures that
    need its constants are NaN.

    ``body_accel_wk_rms`` [m/s^2] and ``body_accel_vdv`` [m/s^1.75] are the ISO 2631-1 W_k-weighted
    r.m.s. and vibration dose value of ``body_accel_m_s2`` sampled at 1/control_period_s. The
    weighting starts from rest at the first sample and runs causally, so any record of one sample
    or more gives a finite number; but for a record shorter than the weighting's settling time
    (about 2 s, set by its 0.4 Hz high-pass) that number partly reflects the filter's start
    transient rather than steady ride, and the VDV (a dose, not an average) grows with duration.
    Both are NaN if the signal holds a non-finite sample or the sample rate is too low for W_k
    (below 25 Hz), where the other metrics would carry NaN or the weighting is undefined.
    """
    s = record.signals
    accel = s["body_accel_m_s2"]
    current = s["current_a"]
    wk_rms, wk_vdv = _comfort(accel, record.control_period_s)
    return {
        "body_accel_ptp": _ptp(accel),
        "body_accel_rms": float(np.sqrt(np.mean(accel * accel))),
        "body_accel_wk_rms": wk_rms,
        "body_accel_vdv": wk_vdv,
        "pitch_ptp_deg": math.degrees(_ptp(s["pitch_rad"])),
        "roll_ptp_deg": math.degrees(_ptp(s["roll_rad"])),
        "heave_ptp_m": _ptp(s["heave_m"]),
        "actuator_force_ptp_n": _per_corner_ptp(record, "actuator_force_n"),
        "tire_force_ptp_n": _per_corner_ptp(record, "tire_force_n"),
        "stroke_ptp_m": _per_corner_ptp(record, "stroke_m"),
        "max_abs_current_a": float(np.max(np.abs(current))),
        "saturation_fraction": float(np.mean(s["saturated"])),
        "fallback_steps": int(np.count_nonzero(np.any(s["fallback"], axis=1))),
        **engineering_metrics(record, context),
    }
