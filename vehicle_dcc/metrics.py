"""The comparison metrics of a run, computed from its :class:`~vehicle_dcc.engine.RunRecord`.

Body acceleration is the vertical acceleration at the centre of mass (where the paper's IMU
sits); PTP is max - min over the whole run, RMS is sqrt(mean(a^2)) (the paper's Table 2/3
quantities). Pure functions of the record: the same record gives the same numbers, bit for bit.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np


def _ptp(values: np.ndarray) -> float:
    return float(np.max(values) - np.min(values))


def _per_corner_ptp(record, key: str) -> dict[str, float]:
    data = record.signals[key]
    return {corner: _ptp(data[:, i]) for i, corner in enumerate(record.corners)}


def compute_metrics(record) -> dict[str, Any]:
    """The metrics dict of issue 4 item 5, plus valve usage (max |current|, saturation fraction)."""
    s = record.signals
    accel = s["body_accel_m_s2"]
    current = s["current_a"]
    return {
        "body_accel_ptp": _ptp(accel),
        "body_accel_rms": float(np.sqrt(np.mean(accel * accel))),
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
