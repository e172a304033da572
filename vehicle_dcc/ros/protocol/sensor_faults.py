"""Sensor faults the plant applies to the samples it publishes (nan, inf, stale, drop), each from its time on."""
from __future__ import annotations

import math
from dataclasses import replace

from ...reliability.faults import SENSOR_KINDS
from ...signals import CornerMeasurement


class SensorFaults:
    """Applies nan/inf/stale/drop sensor faults to the measurements the plant publishes.

    State: per corner, the sample a ``stale`` fault froze (its values and its step's stamp)."""

    def __init__(self, specs, corners: tuple[str, ...]) -> None:
        self.specs = [s for s in specs if s.kind in SENSOR_KINDS]
        self.corners = corners
        self._frozen: dict[str, tuple[CornerMeasurement, int]] = {}

    def apply(self, corner: str, m: CornerMeasurement, time_s: float) -> tuple[CornerMeasurement | None, int]:
        """(measurement to publish or None to drop, step whose stamp it carries)."""
        for spec in self.specs:
            if spec.target != corner or time_s < spec.time_s:
                continue
            if spec.kind == "drop":
                return None, m.step
            if spec.kind == "nan":
                return replace(m, cap_pressure_pa=math.nan), m.step
            if spec.kind == "inf":
                return replace(m, cap_pressure_pa=math.inf), m.step
            if spec.kind == "stale":
                frozen, frozen_step = self._frozen.setdefault(corner, (m, m.step))
                return replace(frozen, step=m.step), frozen_step
        return m, m.step
