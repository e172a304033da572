"""The fault campaign of issue 8: every fault kind against both architectures, measured side by side.

For each architecture (``dcc`` and ``mpid``, the centralized scheme) and each case of
:data:`CASES` this runs one recorded lockstep graph run with the fault injected mid-run
(:func:`vehicle_dcc.ros.orchestrate.run_ros`) and measures:

- whether the run finished (a killed plant cannot: there is no truck left to simulate);
- what every corner did: steps with the valve held at null (fallback) and the FAULT_* bits it
  reported, the watchdog trips and, centralized, the stroke-reference verdicts it counted;
- how long until the fallback engaged: in simulated time (steps from the fault to the first
  fallback step) and, where an event marks both ends, in wall time (one ``time.monotonic``
  clock is shared by every process of the machine);
- how much recorded data survived: messages readable from the bag (recovering a killed
  recorder's file as ``vehicle-dcc bag recover`` does) and how many of the plant's steps
  ``/plant/state`` still holds, against the steps the plant ran;
- the ride-metric degradation against the fault-free run of the same architecture.

A killed plant is reported as not finished; its case shows instead what every controller's
output did after the plant went silent (the last valve command each corner sent, from the bag).

Only public interfaces are used: run_ros, the bag reader and compute_metrics' keys. No rclpy here.
"""
from __future__ import annotations

import json
import math
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .. import topics
from ..architectures import BUS_SCHEMES, BUS_TITLES, for_bus
from ..errors import BagError, ConfigError, GraphError
from ..recording import BagReader, bag_files, bag_topic, recover
from ..signals import (FAULT_FOREIGN_PUBLISHER, FAULT_NONFINITE_INPUT, FAULT_REFERENCE_LOST, FAULT_REFERENCE_REJECTED,
                       FAULT_STALE_INPUT)
from ..sim.engine import recover_record

# The architectures a campaign compares (controller name -> its bus scheme's title): those with a control bus.
ARCHITECTURES = {for_bus(bus).name: BUS_TITLES[bus] for bus in BUS_SCHEMES}
FAULT_NAMES = {FAULT_NONFINITE_INPUT: "nonfinite", FAULT_STALE_INPUT: "stale", FAULT_REFERENCE_LOST: "ref_lost",
               FAULT_REFERENCE_REJECTED: "ref_rejected", FAULT_FOREIGN_PUBLISHER: "foreign"}
METRICS_COMPARED = ("body_accel_rms", "body_accel_ptp", "pitch_ptp_deg", "roll_ptp_deg")


@dataclass(frozen=True)
class FaultCase:
    name: str
    description: str
    spec: str | None                    # fault spec template: {t} fault time, {r} restart delay, {d} +delay
    architectures: tuple[str, ...] = ("dcc", "mpid")
    run_finishes: bool = True


CASES: tuple[FaultCase, ...] = (
    FaultCase("none", "fault-free reference run", None),
    FaultCase("kill_corner", "SIGKILL corner l1's controller, restart it", "kill:l1@{t}+{r}"),
    FaultCase("kill_central", "SIGKILL the central M-PID node, restart it", "kill:mpid@{t}+{r}", ("mpid",)),
    FaultCase("kill_logger", "SIGKILL the recorder, restart it", "kill:logger@{t}+{r}"),
    FaultCase("kill_plant", "SIGKILL the plant (the truck and its sensors)", "kill:plant@{t}", run_finishes=False),
    FaultCase("drop_sensor", "l1's sensors stop arriving", "drop:l1@{t}"),
    FaultCase("freeze_sensor", "l1's sensors freeze (same values, old stamp)", "stale:l1@{t}"),
    FaultCase("nan_sensor", "l1's cap pressure reads NaN", "nan:l1@{t}"),
    FaultCase("inf_sensor", "l1's cap pressure reads +inf", "inf:l1@{t}"),
    FaultCase("delay_corner", "l1's answer held back past the plant's lockstep timeout", "delay:l1@{t}{d}"),
    FaultCase("delay_central", "the central node's references held back past the corners' reference timeout",
              "delay:mpid@{t}{d}", ("mpid",)),
)
CASE_NAMES = tuple(c.name for c in CASES)


@dataclass
class CampaignSettings:
    scenario: Any                       # vehicle_dcc.model.scenarios.Scenario, already shortened
    fault_time_s: float = 1.5
    restart_after_s: float = 1.0        # simulated seconds from a kill to its restart (reliability.faults)
    step_timeout_s: float = 1.0
    # How long a delay case holds its answer back (wall seconds, the delayed node sleeps); None: the default,
    # twice step_timeout_s. One longer than the rest of the run never ends inside it: the late node then
    # stays out to the end at any load, where a shorter one comes back at a step of the load.
    delay_s: float | None = None
    architectures: tuple[str, ...] = ("dcc", "mpid")
    cases: tuple[str, ...] = CASE_NAMES

    def __post_init__(self) -> None:
        for name in ("fault_time_s", "restart_after_s", "step_timeout_s", "delay_s"):
            value = getattr(self, name)
            if name == "delay_s" and value is None:
                continue
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ConfigError(f"{name} = {value!r}: must be a finite number of seconds > 0")
        if not self.fault_time_s < self.scenario.duration_s:
            raise ConfigError(f"fault_time_s = {self.fault_time_s!r}: must lie inside the run "
                              f"(duration {self.scenario.duration_s} s)")
        for arch in self.architectures:
            if arch not in ARCHITECTURES:
                raise ConfigError(f"architecture {arch!r}: one of {', '.join(ARCHITECTURES)}")
        for case in self.cases:
            if case not in CASE_NAMES:
                raise ConfigError(f"case {case!r}: one of {', '.join(CASE_NAMES)}")


def fault_names(bits: int) -> list[str]:
    return [name for bit, name in FAULT_NAMES.items() if bits & bit]


# --------------------------------------------------------------------------- recorded data

def bag_survival(bag: Path, steps_run: int | None) -> dict[str, Any]:
    """Readable messages of a bag (recovering killed files in place) and the plant steps it still holds."""
    try:
        bag_files(bag)  # raises for a path that is no bag
    except BagError as err:
        return {"files": 0, "error": str(err), "messages": 0, "plant_steps": 0, "steps_run": steps_run}
    recovered = [r.file.name for r in recover(bag)]
    reader = BagReader(bag)
    counts = {t: info.message_count for t, info in reader.topics.items()}
    steps: set[int] = set()
    last_valves: dict[str, dict[str, Any]] = {}
    per_file: list[dict[str, Any]] = []
    for path in bag_files(bag):
        file_reader = BagReader(path)
        valve_topics = {t for t in file_reader.topics if t.endswith("/valve_current")}
        state_topic = bag_topic(file_reader, topics.PLANT_STATE)
        wanted = [t for t in (state_topic, *sorted(valve_topics)) if t in file_reader.topics]
        file_steps: list[int] = []
        if wanted:
            for msg, decoded in BagReader(path, topics=wanted).decoded():
                if msg.topic == state_topic:
                    # PlantState; a previous version's Float64MultiArray holds the step first
                    file_steps.append(int(decoded.step) if hasattr(decoded, "step") else int(decoded.data[0]))
                else:
                    last_valves[msg.topic.split("/")[-2]] = {  # .../corner/<id>/valve_current
                        "step": int(decoded.step), "current_a": float(decoded.current),
                        "fallback": bool(decoded.fallback), "faults": int(decoded.faults)}
        steps.update(file_steps)
        per_file.append({"file": path.name, "messages": file_reader.message_count, "recovered": path.name in recovered,
                         "plant_steps": [min(file_steps), max(file_steps)] if file_steps else None})
    out = {"files": len(per_file), "per_file": per_file, "recovered_files": recovered,
           "messages": sum(counts.values()), "plant_steps": len(steps), "steps_run": steps_run,
           "last_valve": last_valves}
    if steps:
        out["plant_step_range"] = [min(steps), max(steps)]
        out["missing_plant_steps"] = (max(steps) + 1 - len(steps))
    if steps_run:
        out["plant_steps_fraction"] = len(steps) / steps_run
    return out


# --------------------------------------------------------------------------- one case

def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _first_index(mask: np.ndarray, start: int) -> int | None:
    hits = np.nonzero(mask[start:])[0]
    return int(start + hits[0]) if len(hits) else None


def run_case(config, settings: CampaignSettings, architecture: str, case: FaultCase, work_dir: Path,
             baseline: dict | None = None, *, run_graph: Callable[..., Any]) -> dict[str, Any]:
    """One graph run with one fault; the measurements described in the module docstring.

    ``run_graph`` is :func:`vehicle_dcc.ros.run_ros` (or anything with its signature): passed in, so
    this package stays below the ROS side (docs/architecture.md).
    """

    label = f"{architecture}_{case.name}"
    case_dir = work_dir / label
    if case_dir.exists():
        shutil.rmtree(case_dir)
    run_dir, bag = case_dir / "run", case_dir / "bag"
    delay = f"+{settings.delay_s:g}" if settings.delay_s is not None else ""
    spec = case.spec.format(t=f"{settings.fault_time_s:g}", r=f"{settings.restart_after_s:g}", d=delay) \
        if case.spec else None
    period = config.simulation.control_period_s
    out: dict[str, Any] = {"case": case.name, "architecture": architecture, "description": case.description,
                           "fault": spec, "run_dir": str(run_dir)}
    result = None
    try:
        result = run_graph(config, settings.scenario, architecture, record=bag, faults=[spec] if spec else [],
                         step_timeout_s=settings.step_timeout_s, run_dir=run_dir)
    except GraphError as err:
        out["error"] = str(err).splitlines()[0]
    corners = config.vehicle.geometry.ids
    events = result.extra["faults"] if result is not None else (_read_json(run_dir / "events.json") or [])
    out["finished"] = bool(result is not None and result.extra["completed"])
    out["events"] = [{k: e[k] for k in ("kind", "where", "time_s", "step") if k in e} for e in events]
    out["steps"] = result.steps if result is not None else None
    if result is not None and result.extra.get("lockstep"):
        out["longest_answer_wait_s"] = result.extra["lockstep"]["longest_answer_wait_s"]
    stats = {c: _read_json(run_dir / f"corner_stats_{c}.json") or {} for c in corners}

    # When the fault took effect: a kill on the step it landed on (in lockstep its own step: the plant held
    # there for it, ros/nodes/holds.py), any other at its time.
    killed = next((e for e in events if e["kind"] == "killed"), None)
    onset_s = killed["time_s"] if killed else settings.fault_time_s if spec else None
    onset_step = killed["step"] if killed and "step" in killed else \
        int(math.ceil(onset_s / period - 1e-9)) if onset_s is not None else None

    per_corner: dict[str, dict[str, Any]] = {}
    engaged_step = None
    for i, corner in enumerate(corners):
        entry: dict[str, Any] = {"watchdog_trips": stats[corner].get("watchdog_trips", 0)}
        if stats[corner].get("references") is not None:
            entry["references"] = stats[corner]["references"]
        if result is not None:
            fallback = result.record.signals["fallback"][:, i]
            faults = result.record.signals["faults"][:, i]
            entry["fallback_steps"] = int(np.count_nonzero(fallback))
            entry["faults"] = fault_names(int(np.bitwise_or.reduce(faults))) if len(faults) else []
            first = _first_index(fallback, onset_step or 0) if onset_step is not None else _first_index(fallback, 0)
            entry["first_fallback_step"] = first
            if first is not None and (engaged_step is None or first < engaged_step):
                engaged_step = first
        per_corner[corner] = entry
    out["corners"] = per_corner

    engage: dict[str, Any] = {}
    if onset_step is not None and engaged_step is not None:
        engage["sim_s"] = (engaged_step - onset_step) * period
        engage["steps"] = engaged_step - onset_step
    if killed is not None and "wall_monotonic_s" in killed:
        detected = [e for e in events if e["kind"] in ("corner_lost", "timeout") and "wall_monotonic_s" in e]
        trips = [t for c in corners for t in stats[c].get("watchdog_trip_monotonic_s", [])
                 if t >= killed["wall_monotonic_s"]]
        if detected:
            engage["wall_s"] = detected[0]["wall_monotonic_s"] - killed["wall_monotonic_s"]
            engage["by"] = f"plant: {detected[0]['kind']} {detected[0]['where']}"
        elif case.name == "kill_plant" and trips:
            engage["wall_s"] = max(trips) - killed["wall_monotonic_s"]
            engage["by"] = "every corner's sensor watchdog (slowest shown)"
    recovered = next((e for e in events if e["kind"] == "recovered" and e.get("where") != "logger"), None)
    if recovered is not None and onset_s is not None:
        engage["recovered_after_sim_s"] = recovered["time_s"] - onset_s
    out["fallback_engaged"] = engage

    out["recording"] = bag_survival(bag, result.steps if result is not None else None)
    if result is not None:  # the orchestrator's comparison of what was published with the bag, before recovery
        out["recording"]["check"] = result.extra.get("recording")
    logger_stats = _read_json(run_dir / "logger_stats.json")
    if logger_stats:
        out["recording"]["last_logger_received"] = sum(s["received"] for s in logger_stats.values())
        out["recording"]["last_logger_written"] = sum(s["written"] for s in logger_stats.values())
    if result is None:
        # A plant that died leaves the run record of every block it had flushed (engine.recover_record).
        try:
            out["recording"]["plant_record_steps"] = recover_record(run_dir / "result").steps
        except ConfigError:
            out["recording"]["plant_record_steps"] = 0
    if case.name == "kill_plant":
        last = out["recording"].get("last_valve", {})
        out["safe_stop"] = {c: bool(c in last and last[c]["current_a"] == 0.0 and last[c]["fallback"]
                                    and last[c]["faults"] & FAULT_STALE_INPUT) for c in corners}

    if result is not None:
        out["metrics"] = {k: result.metrics[k] for k in METRICS_COMPARED}
        out["metrics"]["stroke_ptp_max_m"] = max(result.metrics["stroke_ptp_m"].values())
        if baseline is not None and baseline.get("metrics"):
            # Relative change; None where the fault-free value is 0 (roll on a symmetric obstacle).
            out["degradation_pct"] = {
                k: 100.0 * (v / baseline["metrics"][k] - 1.0) if baseline["metrics"][k] else None
                for k, v in out["metrics"].items()}
    return out


# --------------------------------------------------------------------------- the campaign

def run_campaign(config, settings: CampaignSettings, work_dir: Path,
                 progress: Callable[[str], None] | None = None, *, run_graph: Callable[..., Any]) -> dict[str, Any]:
    """Every selected case on every selected architecture; the fault-free run first as the baseline.

    ``run_graph`` runs one case's graph: :func:`vehicle_dcc.ros.orchestrate.run_ros`.
    """
    work_dir.mkdir(parents=True, exist_ok=True)
    results: list[dict] = []
    for arch in settings.architectures:
        baseline = None
        selected = [c for c in CASES if c.name in settings.cases or c.name == "none"]
        for case in selected:
            if arch not in case.architectures:
                results.append({"case": case.name, "architecture": arch, "applicable": False,
                                "description": case.description})
                continue
            if progress:
                progress(f"{ARCHITECTURES[arch]}: {case.name}")
            entry = run_case(config, settings, arch, case, work_dir, baseline, run_graph=run_graph)
            if case.name == "none":
                baseline = entry
            if case.name == "none" and "none" not in settings.cases:
                entry["baseline_only"] = True
            results.append(entry)
    return {"scenario": settings.scenario.name, "duration_s": settings.scenario.duration_s,
            "fault_time_s": settings.fault_time_s, "restart_after_s": settings.restart_after_s,
            "step_timeout_s": settings.step_timeout_s, "delay_s": settings.delay_s, "cases": results}


def _plural(count: int, one: str, many: str) -> str:
    return f"{count} {one if count == 1 else many}"


def _cell_corners(entry: dict) -> str:
    """What each corner did, in words (no abbreviations to look up): steps at null, watchdog trips,
    references rejected; corners that did none of it are left out."""
    parts = []
    for corner, c in entry.get("corners", {}).items():
        bits = []
        if c.get("fallback_steps"):
            bits.append(_plural(c["fallback_steps"], "step valve at null", "steps valve at null"))
        if c.get("watchdog_trips"):
            bits.append(_plural(c["watchdog_trips"], "watchdog trip", "watchdog trips"))
        refs = c.get("references") or {}
        rejected = sum(v for k, v in refs.items() if k != "accepted")
        if rejected:
            bits.append(_plural(rejected, "reference rejected", "references rejected"))
        if bits:
            parts.append(f"{corner}: {', '.join(bits)}")
    return "; ".join(parts) if parts else "all normal"


def _cell_engaged(entry: dict) -> str:
    e = entry.get("fallback_engaged", {})
    text = []
    if "sim_s" in e:
        text.append(f"{e['sim_s'] * 1000:.0f} ms sim")
    if "wall_s" in e:
        text.append(f"{e['wall_s']:.2f} s wall")
    if "recovered_after_sim_s" in e:
        text.append(f"back after {e['recovered_after_sim_s']:.2f} s")
    return "; ".join(text) if text else "-"


def _cell_data(entry: dict) -> str:
    r = entry.get("recording", {})
    if not r.get("files"):
        return "no bag"
    text = f"{r['messages']} msgs, {r['files']} file(s)"
    if r.get("steps_run"):
        text += f", {r['plant_steps']}/{r['steps_run']} steps"
    else:
        text += f", {r['plant_steps']} steps"
    if r.get("recovered_files"):
        text += f" ({len(r['recovered_files'])} recovered)"
    return text


def _cell_degradation(entry: dict) -> str:
    d = entry.get("degradation_pct")
    if entry.get("case") == "none":
        m = entry.get("metrics", {})
        return f"rms {m.get('body_accel_rms', math.nan):.4f} m/s², pitch {m.get('pitch_ptp_deg', math.nan):.3f}°"
    if not d:
        return "-"
    m = entry.get("metrics", {})
    roll = f"roll {d['roll_ptp_deg']:+.1f}%" if d.get("roll_ptp_deg") is not None else \
        f"roll {m.get('roll_ptp_deg', math.nan):.3f}° (0 fault-free)"
    return f"rms {d['body_accel_rms']:+.1f}%, pitch {d['pitch_ptp_deg']:+.1f}%, {roll}"


def campaign_table(campaign: dict) -> str:
    """Markdown table, one row per case, DCC and centralized side by side."""
    by_case: dict[str, dict[str, dict]] = {}
    for entry in campaign["cases"]:
        by_case.setdefault(entry["case"], {})[entry["architecture"]] = entry
    archs = [a for a in ARCHITECTURES if any(a in v for v in by_case.values())]
    header = ["case"]
    for a in archs:
        name = ARCHITECTURES[a]
        header += [f"{name} finished", f"{name} what the corners did", f"{name} fallback engaged after",
                   f"{name} recorded data", f"{name} ride metrics vs fault-free"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for case in CASE_NAMES:
        if case not in by_case:
            continue
        row = [case]
        for a in archs:
            e = by_case[case].get(a)
            if e is None:
                row += [""] * 5
            elif e.get("applicable") is False:
                row += ["n/a (no such node)", "", "", "", ""]
            else:
                finished = "yes" if e["finished"] else "no"
                if "safe_stop" in e:
                    safe = sum(e["safe_stop"].values())
                    finished += f"; {safe}/{len(e['safe_stop'])} valves at null after the plant stopped"
                row += [finished, _cell_corners(e), _cell_engaged(e), _cell_data(e), _cell_degradation(e)]
        lines.append("| " + " | ".join(row) + " |")
    legend = ("What the corners did: steps the plant's record shows with the valve held at null (the safe "
              "fallback), trips of the corner's sensor watchdog, and stroke references the corner refused "
              "(forged, replayed or stale). Fallback engaged after: from the fault to the first fallback step "
              "(simulated time) and from the kill to its detection (wall clock).")
    return "\n".join(lines) + "\n\n" + legend + "\n"


__all__ = ["ARCHITECTURES", "CASES", "CASE_NAMES", "CampaignSettings", "FaultCase", "bag_survival",
           "campaign_table", "run_campaign", "run_case"]
