"""Scalar helpers shared by the control laws (pure ``math``: a few hundred ns each), and the step-order
check that every compiled law makes on its packed state (:func:`take_step`)."""
from __future__ import annotations

import math

from numba import njit

from ..signals import FAULT_STALE_INPUT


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


@njit(cache=True, inline="always", error_model="numpy")
def take_step(state, has_last, last_step, step):
    """``FAULT_STALE_INPUT`` if ``step`` is not after the last step taken (an old or repeated sample), else 0,
    with ``step`` recorded in ``state[last_step]`` and ``state[has_last]`` set: the compiled corner and the
    central law keep those two slots in their packed state."""
    if state[has_last] > 0.5 and step <= state[last_step]:
        return FAULT_STALE_INPUT
    state[last_step] = step
    state[has_last] = 1.0
    return 0
