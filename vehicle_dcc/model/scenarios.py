"""Driving scenarios: a speed, a duration and a road, loaded from YAML in config/scenarios/.

A scenario file is a mapping (unknown keys are errors)::

    name: convex10                     # optional; defaults to the file's stem
    description: "..."
    speed_km_h: 10.0                   # or speed_m_s (exactly one of them)
    duration_s: 20.0
    road:
      resolution_m: 0.01               # grid of the sampled road [m] (optional)
      components:                      # summed; see vehicle_dcc.model.road for every type and key
        - {type: triangle, start_m: 5.0, length_m: 1.0, height_m: 0.1}

Road x is measured along the road with the front axle at x = 0 at t = 0 (vehicle_dcc.model.road). A user
adds a scenario by dropping a file into config/scenarios/ or by passing the file's path wherever a
scenario name is accepted.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..errors import ConfigError
from ..params import default_config_dir, load_yaml
from .road import RoadSpec, components_from_list

SCENARIO_KEYS = ("name", "description", "speed_km_h", "speed_m_s", "duration_s", "road")
ROAD_KEYS = ("resolution_m", "components")
SOURCE_PREFIX = "scenario file "   # how load_scenario's Scenario.source names the file it read


@dataclass(frozen=True)
class Scenario:
    """One validated scenario. ``speed_m_s`` is constant over the run."""

    name: str
    description: str
    speed_m_s: float
    duration_s: float
    road: RoadSpec
    source: str = "<built>"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(f"scenario name = {self.name!r}: must be a non-empty string")
        if not (math.isfinite(self.speed_m_s) and 0.0 <= self.speed_m_s <= 50.0):
            raise ConfigError(f"scenario {self.name}: speed_m_s = {self.speed_m_s!r}: must be in [0, 50] m/s")
        if not (math.isfinite(self.duration_s) and 0.0 < self.duration_s <= 3600.0):
            raise ConfigError(f"scenario {self.name}: duration_s = {self.duration_s!r}: must be in (0, 3600] s")

    @property
    def speed_km_h(self) -> float:
        return self.speed_m_s * 3.6


def scenario_dir() -> Path:
    return default_config_dir() / "scenarios"


def list_scenarios() -> list[str]:
    """Names of the built-in scenarios (the YAML files in config/scenarios/)."""
    return sorted(p.stem for p in scenario_dir().glob("*.yaml"))


def _number(doc: dict, key: str, where: str) -> float:
    value = doc[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where}: {key} = {value!r}: expected a finite number")
    return float(value)


def scenario_from_mapping(doc: object, *, default_name: str, where: str) -> Scenario:
    """Validate a parsed scenario document."""
    if not isinstance(doc, dict):
        raise ConfigError(f"{where}: expected a mapping of scenario keys, got {type(doc).__name__}")
    unknown = sorted(set(map(str, doc)) - set(SCENARIO_KEYS))
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(unknown)} (known: {', '.join(SCENARIO_KEYS)})")
    if ("speed_km_h" in doc) == ("speed_m_s" in doc):
        raise ConfigError(f"{where}: give exactly one of speed_km_h and speed_m_s")
    speed = _number(doc, "speed_m_s", where) if "speed_m_s" in doc else _number(doc, "speed_km_h", where) / 3.6
    if "duration_s" not in doc:
        raise ConfigError(f"{where}: duration_s is missing")
    duration = _number(doc, "duration_s", where)
    name = doc.get("name", default_name)
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"{where}: description = {description!r}: expected a string")
    road_doc = doc.get("road", {})
    if not isinstance(road_doc, dict):
        raise ConfigError(f"{where}: road = {road_doc!r}: expected a mapping with components")
    unknown = sorted(set(map(str, road_doc)) - set(ROAD_KEYS))
    if unknown:
        raise ConfigError(f"{where}: road: unknown key(s) {', '.join(unknown)} (known: {', '.join(ROAD_KEYS)})")
    components = components_from_list(road_doc.get("components", []), f"{where}: road.components")
    resolution = _number(road_doc, "resolution_m", f"{where}: road") if "resolution_m" in road_doc else 0.01
    if resolution <= 0.0:
        raise ConfigError(f"{where}: road.resolution_m = {resolution}: must be > 0")
    return Scenario(name=str(name), description=description, speed_m_s=speed, duration_s=duration,
                    road=RoadSpec(components=components, resolution_m=resolution), source=where)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A built-in scenario by name (``convex10``) or a scenario YAML file by path."""
    text_name = str(name_or_path)
    path = Path(text_name)
    if not (text_name.endswith((".yaml", ".yml")) or path.is_file()):
        path = scenario_dir() / f"{text_name}.yaml"
        if not path.is_file():
            raise ConfigError(f"scenario = {text_name!r}: no such built-in scenario (known: "
                              f"{', '.join(list_scenarios())}) and no such file")
    try:
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"scenario file {path}: cannot read it ({err.strerror})") from err
    where = f"{SOURCE_PREFIX}{path}"
    return scenario_from_mapping(load_yaml(text, where=where), default_name=path.stem, where=where)


def source_path(scenario: Scenario) -> Path | None:
    """The file ``scenario`` was loaded from (its ``source`` names it), or None for one built in code."""
    if not scenario.source.startswith(SOURCE_PREFIX):
        return None
    return Path(scenario.source.removeprefix(SOURCE_PREFIX))


def scenario_to_mapping(scenario: Scenario) -> dict:
    """A scenario as the YAML document ``load_scenario`` reads back into an equal Scenario."""
    from .road import COMPONENT_TYPES  # noqa: PLC0415

    kinds = {cls: kind for kind, cls in COMPONENT_TYPES.items()}
    components = [{"type": kinds[type(c)], **dataclasses.asdict(c)} for c in scenario.road.components]
    return {"name": scenario.name, "description": scenario.description, "speed_m_s": scenario.speed_m_s,
            "duration_s": scenario.duration_s,
            "road": {"resolution_m": scenario.road.resolution_m, "components": components}}


def scenario_yaml(scenario: Scenario) -> str:
    """The whole scenario as YAML text (what a bag stores, so the run is described without any file)."""
    return yaml.safe_dump(scenario_to_mapping(scenario), sort_keys=False)


def with_duration(scenario: Scenario, duration_s: float, control_period_s: float, *,
                  flag: str = "--duration") -> Scenario:
    """``scenario`` run for ``duration_s`` instead of its own duration (``--duration`` of simulate/compare).

    The duration must be finite, at least one control period and at most 3600 s (the Scenario limit).
    Longer than the scenario's own duration is allowed: the road is held level beyond its obstacles
    (vehicle_dcc.model.road), so the truck simply drives on. The one road that ends is a random ISO 8608
    stretch (start_m + length_m): a duration that takes the front axle past its end would turn the
    rest of the run into a flat road without saying so, so it is refused, naming the longest one.
    """
    if isinstance(duration_s, bool) or not isinstance(duration_s, (int, float)) or not math.isfinite(duration_s):
        raise ConfigError(f"{flag} {duration_s!r}: expected a finite number of seconds")
    duration_s = float(duration_s)
    if duration_s < control_period_s:
        raise ConfigError(f"{flag} {duration_s:g}: must be at least one control period ({control_period_s:g} s)")
    if duration_s > 3600.0:
        raise ConfigError(f"{flag} {duration_s:g}: at most 3600 s")
    speed = scenario.speed_m_s
    for component in scenario.road.components:
        if getattr(component, "kind", "") != "iso8608" or speed <= 0.0:
            continue
        end_m = component.start_m + component.length_m
        longest = end_m / speed
        if speed * duration_s > end_m and speed * scenario.duration_s <= end_m:
            raise ConfigError(f"{flag} {duration_s:g}: at {speed:g} m/s the front axle leaves scenario "
                              f"{scenario.name}'s random road (it ends at {end_m:g} m) after {longest:g} s; "
                              f"give at most {longest:g} s")
    return dataclasses.replace(scenario, duration_s=duration_s)


__all__ = ["Scenario", "list_scenarios", "load_scenario", "scenario_from_mapping", "scenario_to_mapping",
           "scenario_yaml", "source_path", "with_duration"]
