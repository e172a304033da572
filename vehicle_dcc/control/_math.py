"""Scalar helpers shared by the control laws (pure ``math``: a few hundred ns each)."""
from __future__ import annotations

import math


def sig_power(x: float, exponent: float) -> float:
    """|x|^a * sign(x), written so that negative x never reaches a fractional power (no NaN) and 0 -> 0."""
    return math.copysign(abs(x) ** exponent, x) if x != 0.0 else 0.0


def sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def sat(x: float) -> float:
    """Unit saturation: x clipped to [-1, 1] (the boundary-layer replacement of sign)."""
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)


def clamp(x: float, low: float, high: float) -> float:
    return low if x < low else (high if x > high else x)
