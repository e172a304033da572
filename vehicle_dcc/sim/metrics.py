"""The comparison metrics of a run, computed from its :class:`~vehicle_dcc.sim.engine.RunRecord`.

Body acceleration is the vertical acceleration at the centre of mass (where the paper's IMU
sits); PTP is max - min over the whole run, RMS is sqrt(mean(a^2)) (the paper's Table 2/3
quantities). Pure functions of the record: the same record gives the same numbers, bit for bit.
Ride comfort as ISO 2631-1 rates it (W_k-weighted RMS and VDV of the same signal) comes from
:mod:`vehicle_dcc.sim.comfort`.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ConfigError
from .comfort import vdv, weighted_rms


def _ptp(values: np.ndarray) -> float:
    return float(np.max(values) - np.min(values))


def _per_corner_ptp(record, key: str) -> dict[str, float]:
    data = record.signals[key]
    return {corner: _ptp(data[:, i]) for i, corner in enumerate(record.corners)}


def _comfort(accel: np.ndarray, control_period_s: float) -> tuple[float, float]:
    """(W_k RMS, VDV) of the body acceleration; NaN for both where they cannot be computed."""
    try:
        fs = 1.0 / control_period_s
        return weighted_rms(accel, fs), vdv(accel, fs)
    except (ConfigError, ZeroDivisionError):
        return math.nan, math.nan


def compute_metrics(record) -> dict[str, Any]:
    """The metrics dict of issue 4 item 5, plus valve usage (max |current|, saturation fraction).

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
    }
