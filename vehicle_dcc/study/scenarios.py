"""The scenarios of a study spec: scenario files and the generated road families, with their row labels.

A spec's ``scenarios`` entry is one of ``file`` (a built-in scenario or a scenario file, optionally
with its own ``duration_s``), ``iso`` (ISO 8608 classes x speeds x seeds, vehicle_dcc.sim.road_families.iso_road)
or ``obstacle`` (types x heights x lengths x speeds, road_families.obstacle_road). Each scenario's row labels
name what it is, so a table can be grouped by ``family`` (the file's name, ``iso_<class>`` or the obstacle type)
and by speed without parsing names.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from ._checks import as_list, fail, mapping, number, resolve_path

SCENARIO_KINDS = ("file", "iso", "obstacle")
ISO_KEYS = ("classes", "speeds_km_h", "seeds", "duration_s")
OBSTACLE_KEYS = ("types", "heights_m", "lengths_m", "speeds_km_h", "duration_s", "start_m")
OBSTACLE_TYPES = ("bump", "triangle", "block")


@dataclass(frozen=True)
class ScenarioCase:
    """A scenario of the study with the labels its rows carry."""

    scenario: Any
    labels: Mapping[str, Any]


def scenario_cases(raw: Any, spec_dir: Path, period_s: float) -> list[ScenarioCase]:
    from ..model.scenarios import load_scenario, with_duration  # noqa: PLC0415
    from ..sim.road_families import iso_road, obstacle_road  # noqa: PLC0415

    entries = as_list(raw, "scenarios") if raw is not None else fail("scenarios", "missing (give at least one)")
    cases: list[ScenarioCase] = []
    for i, entry in enumerate(entries):
        where = f"scenarios[{i}]"
        entry = mapping(entry, where)
        kinds = [k for k in SCENARIO_KINDS if k in entry]
        if len(kinds) != 1:
            fail(where, f"give exactly one of {', '.join(SCENARIO_KINDS)} (got {', '.join(map(str, entry)) or 'none'})")
        kind = kinds[0]
        if kind == "file":
            mapping(entry, where, ("file", "duration_s"))
            text = entry["file"]
            if not isinstance(text, str) or not text.strip():
                fail(f"{where}.file", f"{text!r}: expected a built-in scenario name or a scenario file path")
            name = text if ("/" not in text and not text.endswith((".yaml", ".yml"))) else str(resolve_path(text, spec_dir))
            scenario = load_scenario(name)
            if "duration_s" in entry:
                scenario = with_duration(scenario, number(entry["duration_s"], f"{where}.duration_s"), period_s,
                                         flag=f"{where}.duration_s")
            cases.append(ScenarioCase(scenario, {"scenario": scenario.name, "family": scenario.name,
                                                 "scenario_kind": "file", "speed_km_h": scenario.speed_km_h,
                                                 "duration_s": scenario.duration_s}))
        elif kind == "iso":
            body = mapping(entry["iso"], f"{where}.iso", ISO_KEYS)
            mapping(entry, where, ("iso",))
            classes = as_list(body.get("classes"), f"{where}.iso.classes")
            speeds = [number(v, f"{where}.iso.speeds_km_h", positive=True)
                      for v in as_list(body.get("speeds_km_h"), f"{where}.iso.speeds_km_h")]
            seeds = seeds_of(body.get("seeds"), f"{where}.iso.seeds")
            duration = number(body.get("duration_s", 10.0), f"{where}.iso.duration_s", positive=True)
            for c, v, s in itertools.product(classes, speeds, seeds):
                if not isinstance(c, str):
                    fail(f"{where}.iso.classes", f"{c!r}: an ISO 8608 class letter A to H")
                scenario = iso_road(c.upper(), v, s, duration_s=duration)
                cases.append(ScenarioCase(scenario, {"scenario": scenario.name, "family": f"iso_{c.upper()}",
                                                     "scenario_kind": "iso", "iso_class": c.upper(), "speed_km_h": v,
                                                     "seed": s, "duration_s": duration}))
        else:
            body = mapping(entry["obstacle"], f"{where}.obstacle", OBSTACLE_KEYS)
            mapping(entry, where, ("obstacle",))
            types = as_list(body.get("types"), f"{where}.obstacle.types")
            for t in types:
                if t not in OBSTACLE_TYPES:
                    fail(f"{where}.obstacle.types", f"{t!r}: one of {', '.join(OBSTACLE_TYPES)}")
            heights = [number(v, f"{where}.obstacle.heights_m", positive=True)
                       for v in as_list(body.get("heights_m"), f"{where}.obstacle.heights_m")]
            lengths = [number(v, f"{where}.obstacle.lengths_m", positive=True)
                       for v in as_list(body.get("lengths_m"), f"{where}.obstacle.lengths_m")]
            speeds = [number(v, f"{where}.obstacle.speeds_km_h", positive=True)
                      for v in as_list(body.get("speeds_km_h"), f"{where}.obstacle.speeds_km_h")]
            duration = (number(body["duration_s"], f"{where}.obstacle.duration_s", positive=True)
                        if "duration_s" in body else None)
            start = number(body.get("start_m", 3.0), f"{where}.obstacle.start_m")
            for t, h, length, v in itertools.product(types, heights, lengths, speeds):
                scenario = obstacle_road(t, h, length, v, start_m=start, duration_s=duration)
                cases.append(ScenarioCase(scenario, {"scenario": scenario.name, "family": t, "scenario_kind": "obstacle",
                                                     "obstacle": t, "height_m": h, "length_m": length, "speed_km_h": v,
                                                     "duration_s": scenario.duration_s}))
    return cases


def seeds_of(raw: Any, where: str) -> list[int]:
    if isinstance(raw, Mapping):
        body = mapping(raw, where, ("start", "count"))
        start, count = body.get("start"), body.get("count")
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in (start, count)) or start < 0 or count < 1:
            fail(where, f"{raw!r}: start (a whole number >= 0) and count (>= 1)")
        return list(range(start, start + count))
    seeds = as_list(raw, where)
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            fail(where, f"{s!r}: a seed is a whole number >= 0")
    return seeds
