"""Corner naming and geometry for any axle count: the one place that knows corner ids and positions.

Corners are named ``l1 r1 l2 r2 ...``: side (left/right) then axle number counted from the front.
Positions follow REP 103 body axes (x forward, y left, z up) with the origin at the sprung mass's
centre of gravity, so the front axle has x > 0 and left wheels have y > 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

MIN_AXLES = 2
MAX_AXLES = 6


def corner_ids(axles: int) -> tuple[str, ...]:
    """Corner ids in the canonical order l1, r1, l2, r2, ... for ``axles`` axles."""
    if not isinstance(axles, int) or isinstance(axles, bool) or not MIN_AXLES <= axles <= MAX_AXLES:
        raise ConfigError(f"axles = {axles!r}: must be a whole number from {MIN_AXLES} to {MAX_AXLES}")
    return tuple(f"{side}{axle}" for axle in range(1, axles + 1) for side in ("l", "r"))


def corner_index(corner: str, axles: int) -> int:
    """Position of ``corner`` in the canonical order; a clear error for an id this vehicle lacks."""
    ids = corner_ids(axles)
    if corner not in ids:
        raise ConfigError(f"corner = {corner!r}: not a corner of a {axles}-axle vehicle (one of {', '.join(ids)})")
    return ids.index(corner)


@dataclass(frozen=True)
class CornerGeometry:
    """Longitudinal and lateral position of every corner, in canonical corner order."""

    ids: tuple[str, ...]
    x_m: np.ndarray  # [m] forward of the centre of gravity
    y_m: np.ndarray  # [m] left of the centre line

    @classmethod
    def from_axles(cls, axle_positions_m: tuple[float, ...], track_width_m: float) -> "CornerGeometry":
        ids = corner_ids(len(axle_positions_m))
        x = np.repeat(np.asarray(axle_positions_m, dtype=float), 2)
        y = np.tile(np.array([track_width_m / 2.0, -track_width_m / 2.0]), len(axle_positions_m))
        x.setflags(write=False)
        y.setflags(write=False)
        return cls(ids=ids, x_m=x, y_m=y)

    @property
    def count(self) -> int:
        return len(self.ids)

    def body_to_corner(self) -> np.ndarray:
        """T (2N x 3): corner heights z_si = Z + x_i*theta + y_i*phi for q = (Z, theta, phi).

        theta is pitch positive nose-up and phi roll positive left side up, which is what makes the
        paper's moment equations (eq. 1) equal T^T F (see docs/interpretation.md).
        """
        return np.column_stack([np.ones(self.count), self.x_m, self.y_m])
