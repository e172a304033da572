"""Generated road families: ISO 8608 class x speed x seed, and obstacle type x height x length x speed.

This module owns the scenarios built in code rather than read from config/scenarios/: the corner design's
road set (vehicle_dcc.sim.corner_design), the ISO A-D sweep of the control-quality tests and the
parameter-spread campaign. Each scenario says in its name what it is (``iso_C_50kmh_s1001``,
``bump_0.10x1.0m_20kmh``), so a row of a result table is self-describing.

Seeds: the test scenarios' random roads use seeds 1 and 30 (config/scenarios/), the ideal-impedance
design roads 2026 and 2027 (vehicle_dcc.sim.impedance_design). The families here take their seeds from
the caller, and each user keeps its own range (``DESIGN_SEEDS``, ``SWEEP_SEEDS``) so that nothing a design
is chosen on is also what it is judged on.
"""
from __future__ import annotations

from typing import Any

from ..model.scenarios import Scenario, scenario_from_mapping

ISO_CLASSES = ("A", "B", "C", "D")
SPEEDS_KM_H = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0)
DESIGN_SEEDS = range(1000, 1100)   # the corner design's roads
SWEEP_SEEDS = range(5000, 5100)    # the control-quality sweep (tests) and the spread campaign
FADE_IN_M = 2.0                    # the random road grows in over its first metres (no start transient)


def iso_road(iso_class: str, speed_km_h: float, seed: int, *, duration_s: float = 10.0) -> Scenario:
    """An ISO 8608 random road of ``iso_class``, independent tracks, driven at ``speed_km_h``."""
    name = f"iso_{iso_class}_{speed_km_h:g}kmh_s{seed}"
    doc: dict[str, Any] = {
        "description": f"generated: ISO 8608 class {iso_class}, independent tracks, {speed_km_h:g} km/h, "
                       f"seed {seed}, {duration_s:g} s",
        "speed_km_h": float(speed_km_h), "duration_s": float(duration_s),
        "road": {"resolution_m": 0.01, "components": [
            {"type": "iso8608", "iso_class": iso_class, "seed": int(seed), "start_m": 0.0,
             "fade_in_m": FADE_IN_M}]},
    }
    return scenario_from_mapping(doc, default_name=name, where=f"generated road {name}")


def obstacle_road(kind: str, height_m: float, length_m: float, speed_km_h: float, *,
                  start_m: float = 3.0, duration_s: float | None = None) -> Scenario:
    """A ``kind`` obstacle ("bump", "triangle" or "block") under both tracks on flat road.

    The run lasts until the rear axle has crossed and 3 s more (or ``duration_s``).
    """
    speed_m_s = speed_km_h / 3.6
    if duration_s is None:
        duration_s = (start_m + length_m + 6.0) / speed_m_s + 3.0
    name = f"{kind}_{height_m:.2f}x{length_m:g}m_{speed_km_h:g}kmh"
    doc = {
        "description": f"generated: a {height_m:g} m x {length_m:g} m {kind} under both tracks at {start_m:g} m, "
                       f"{speed_km_h:g} km/h",
        "speed_km_h": float(speed_km_h), "duration_s": float(duration_s),
        "road": {"resolution_m": 0.01, "components": [
            {"type": kind, "start_m": float(start_m), "length_m": float(length_m), "height_m": float(height_m)}]},
    }
    return scenario_from_mapping(doc, default_name=name, where=f"generated road {name}")


def iso_sweep(seeds=SWEEP_SEEDS, *, classes=ISO_CLASSES, speeds_km_h=SPEEDS_KM_H, duration_s: float = 10.0):
    """Every ISO class at every speed, each with its own seed from ``seeds`` (in order)."""
    seeds = iter(seeds)
    return [iso_road(c, v, next(seeds), duration_s=duration_s) for c in classes for v in speeds_km_h]


__all__ = ["DESIGN_SEEDS", "ISO_CLASSES", "SPEEDS_KM_H", "SWEEP_SEEDS", "iso_road", "iso_sweep", "obstacle_road"]
