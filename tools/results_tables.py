"""The published comparison numbers: run them, pin them, and write every generated table of README.md and docs/.

Run from the repository root:

    .venv/bin/python tools/results_tables.py --run      # fresh in-process runs -> docs/data/results.json
    .venv/bin/python tools/results_tables.py --run-sweep   # the ISO 8608 A-D x 10-60 km/h sweep into it
    .venv/bin/python tools/results_tables.py --write    # the tables between the results markers in the docs
    .venv/bin/python tools/results_tables.py --check    # exit 1 if a table in the docs differs from the JSON

A figure lives in one place: docs/data/results.json holds every number the tables print (and more metrics
per run); the tables are generated from it, and test/control/test_results_pins.py checks both directions:
that fresh runs give the JSON's numbers (relative 1e-9) and that the docs' tables are the JSON's. A change in
behaviour therefore shows as a diff in one file. The margins beside the ratios come from
docs/data/margins.json (``vehicle-dcc margins --json docs/data/margins.json``, and with
``--params config/ideal_actuator.yaml`` into docs/data/margins_ideal.json).

Profiles (every run 20 s, in process; the ROS graph gives the same numbers bit for bit):
- ``realistic``: the built-in defaults, the realistic plant (docs/physics.md "Hardware imperfections");
- ``ideal``: the same controllers on the ideal actuator (config/ideal_actuator.yaml, the paper's assumption);
- ``ideal_stroke_servo``: the ideal actuator with the stroke-servo corners (config/stroke_servo_corners.yaml):
  the numbers of the ideal-actuator releases, which this profile reproduces bit for bit.
The paper's numbers are its experiments (Tables 2 and 3: HPS / M-PID / DCC), quoted, not computed.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS_JSON = ROOT / "docs" / "data" / "results.json"
MARGINS_JSON = {"realistic": ROOT / "docs" / "data" / "margins.json",
                "ideal": ROOT / "docs" / "data" / "margins_ideal.json"}
# Every file that holds a generated block (test/test_docs.py checks that no other file has one).
DOCS = (ROOT / "README.md", ROOT / "docs" / "results.md", ROOT / "docs" / "corner-results.md", ROOT / "docs" / "margins.md",
        ROOT / "docs" / "studies.md", ROOT / "docs" / "bus.md", ROOT / "docs" / "speed.md")

SCENARIOS = ("convex7", "convex10", "unpaved30", "bump10")
CONTROLLERS = ("hps", "mpid", "dcc")
PROFILES = {"realistic": (), "ideal": ("ideal_actuator",), "ideal_stroke_servo": ("ideal_actuator", "stroke_servo_corners")}
PAPER = {  # (HPS, M-PID, DCC) body vertical acceleration, experiments
    "convex7": {"ptp": (2.747, 2.649, 2.435), "rms": (0.452, 0.396, 0.387), "where": "Table 2, 7 km/h"},
    "convex10": {"ptp": (6.94, 6.04, 5.85), "rms": (0.81, 0.77, 0.64), "where": "Table 2, 10 km/h"},
    "unpaved30": {"ptp": (7.17, 6.26, 5.95), "rms": (0.897, 0.816, 0.739), "where": "Table 3"},
}
# The metrics pinned per run (scalars of vehicle_dcc.sim.metrics.compute_metrics), and two per-corner ones.
PINNED = ("body_accel_ptp", "body_accel_rms", "body_accel_wk_rms", "body_accel_vdv", "pitch_ptp_deg", "roll_ptp_deg",
          "heave_ptp_m", "max_abs_current_a", "saturation_fraction", "tire_load_rms_ratio_worst", "stroke_rms_m_worst",
          "stroke_max_excursion_m_worst", "supply_power_kw_total", "valve_power_kw_total", "supply_energy_kj_per_km",
          "valve_current_hf_rms_fraction", "stroke_hf_rms_m")
PINNED_CORNER = ("actuator_force_ptp_n",)
NAMES = {"hps": "HPS", "mpid": "M-PID", "dcc": "DCC"}


def profile_config(profile: str):
    from vehicle_dcc.params import builtin_overlay, load_config  # noqa: PLC0415

    return load_config(*(builtin_overlay(name) for name in PROFILES[profile]))


def run_metrics(profile: str, scenario: str, controller: str) -> dict:
    """The pinned metrics of one in-process run."""
    from vehicle_dcc.model.scenarios import load_scenario  # noqa: PLC0415
    from vehicle_dcc.sim.engine import run_inproc  # noqa: PLC0415

    metrics = run_inproc(profile_config(profile), load_scenario(scenario), controller).metrics
    out = {key: float(metrics[key]) for key in PINNED}
    for key in PINNED_CORNER:
        out[key] = {corner: float(value) for corner, value in metrics[key].items()}
    return out


def sweep_roads():
    from vehicle_dcc.sim.road_families import iso_sweep  # noqa: PLC0415

    return iso_sweep()


def run_sweep_metrics(road, controller: str) -> dict:
    """The pinned metrics of one realistic-plant run on a generated ISO sweep road."""
    from vehicle_dcc.sim.engine import run_inproc  # noqa: PLC0415

    metrics = run_inproc(profile_config("realistic"), road, controller).metrics
    return {key: float(metrics[key]) for key in PINNED}


def run_sweep(progress=None) -> dict:
    out = {}
    for road in sweep_roads():
        for controller in ("hps", "dcc"):
            if progress:
                progress(f"sweep {road.name} {controller}")
            out.setdefault(road.name, {})[controller] = run_sweep_metrics(road, controller)
    return out


def run_all(progress=None) -> dict:
    results = {}
    for profile in PROFILES:
        for scenario in SCENARIOS:
            for controller in CONTROLLERS:
                if progress:
                    progress(f"{profile} {scenario} {controller}")
                results.setdefault(profile, {}).setdefault(scenario, {})[controller] = \
                    run_metrics(profile, scenario, controller)
    return {"what": "tools/results_tables.py --run: 20 s in-process runs of the test scenarios", "profiles":
            {p: [f"config/{o}.yaml" for o in PROFILES[p]] for p in PROFILES}, "metrics": results}


# --- tables -----------------------------------------------------------------------------------------------
def _pct(value: float, base: float) -> str:
    return f"{100.0 * (value / base - 1.0):+.0f} %"


def _pair(m: dict, h: dict | None = None) -> str:
    text = f"{m['body_accel_ptp']:.2f} / {m['body_accel_rms']:.3f}"
    if h is not None:
        text += f" ({_pct(m['body_accel_ptp'], h['body_accel_ptp'])}, {_pct(m['body_accel_rms'], h['body_accel_rms'])})"
    return text


def summary_table(data: dict) -> list[str]:
    real, ideal = data["metrics"]["realistic"], data["metrics"]["ideal"]
    lines = ["| scenario | HPS | M-PID | DCC | ideal actuator: HPS | M-PID | DCC | paper HPS / M-PID / DCC (experiment) |",
             "|---|---|---|---|---|---|---|---|"]
    for name in SCENARIOS:
        r, i = real[name], ideal[name]
        p = PAPER.get(name)
        paper = (f"{' / '.join(map(str, p['ptp']))}; {' / '.join(map(str, p['rms']))}" if p else "no table")
        lines.append(f"| {name} | {_pair(r['hps'])} | {_pair(r['mpid'], r['hps'])} | {_pair(r['dcc'], r['hps'])} | "
                     f"{_pair(i['hps'])} | {_pair(i['mpid'], i['hps'])} | {_pair(i['dcc'], i['hps'])} | {paper} |")
    return lines


# The comparison targets the tables are judged by: (profile, label, value(run metrics of one road), bound, kind,
# roads). kind "max": value <= bound; "band": |value - 1| <= bound. The realism issue's targets on the
# built-in plant, and the controller issue's on the ideal-actuator overlay (which the README must say it
# meets, or by how much it misses). The specification tests (test_realistic_targets, test_control_targets)
# check what each holds; this table only reports the values against the bounds.
OBSTACLES = ("convex7", "convex10", "bump10")
FRONT = ("l1", "r1")


def _ratio(controller: str, metric: str, over: str = "hps"):
    """``controller``'s ``metric`` over ``over``'s, on one road's runs."""
    return lambda r: r[controller][metric] / r[over][metric]


def _front_force_ratio(r: dict) -> float:
    return (max(r["dcc"]["actuator_force_ptp_n"][c] for c in FRONT)
            / max(r["mpid"]["actuator_force_ptp_n"][c] for c in FRONT))


TARGETS = (
    ("realistic", "DCC PTP / HPS ≤ 0.65", _ratio("dcc", "body_accel_ptp"), 0.65, "max", SCENARIOS),
    ("realistic", "DCC RMS / HPS ≤ 0.70", _ratio("dcc", "body_accel_rms"), 0.70, "max", SCENARIOS),
    ("realistic", "M-PID PTP / HPS ≤ 1.10", _ratio("mpid", "body_accel_ptp"), 1.10, "max", SCENARIOS),
    ("realistic", "M-PID RMS / HPS ≤ 1.10", _ratio("mpid", "body_accel_rms"), 1.10, "max", SCENARIOS),
    ("realistic", "M-PID pitch PTP / HPS < 1", _ratio("mpid", "pitch_ptp_deg"), 1.0, "below", OBSTACLES),
    ("ideal", "DCC PTP / HPS ≤ 0.70", _ratio("dcc", "body_accel_ptp"), 0.70, "max", SCENARIOS),
    ("ideal", "DCC RMS / HPS ≤ 0.70", _ratio("dcc", "body_accel_rms"), 0.70, "max", SCENARIOS),
    ("ideal", "M-PID PTP / HPS within ±10 %", _ratio("mpid", "body_accel_ptp"), 0.10, "band", SCENARIOS),
    ("ideal", "M-PID RMS / HPS within ±10 %", _ratio("mpid", "body_accel_rms"), 0.10, "band", SCENARIOS),
    ("ideal", "M-PID pitch PTP / HPS ≤ 0.90", _ratio("mpid", "pitch_ptp_deg"), 0.90, "max", OBSTACLES),
    ("ideal", "DCC / M-PID front actuator-force PTP < 1", _front_force_ratio, 1.0, "below", SCENARIOS),
)


def _target_cell(value: float, bound: float, kind: str) -> str:
    """The value, bold with its distance past the bound when it misses ("below" is strict: at the bound misses)."""
    by = abs(value - 1.0) - bound if kind == "band" else value - bound
    missed = by >= 0.0 if kind == "below" else by > 0.0
    return f"**{value:.2f}** (by {by:.2f})" if missed else f"{value:.2f}"


def targets_table(data: dict) -> list[str]:
    """Each comparison target per road: the value, and by how much it misses when it does (bold)."""
    lines = ["| plant | target | " + " | ".join(SCENARIOS) + " |", "|---|---|" + "---|" * len(SCENARIOS)]
    names = {"realistic": "realistic", "ideal": "ideal actuator"}
    for profile, label, value, bound, kind, roads in TARGETS:
        runs = data["metrics"][profile]
        cells = [_target_cell(value(runs[s]), bound, kind) if s in roads else "–" for s in SCENARIOS]
        lines.append(f"| {names[profile]} | {label} | " + " | ".join(cells) + " |")
    return lines


def engineering_table(data: dict, profile: str = "realistic") -> list[str]:
    rows = data["metrics"][profile]
    lines = ["| scenario | controller | W_k RMS [m/s²] | pitch PTP [°] | tire load RMS / static (worst) | stroke RMS / max [mm] "
             "| supply power [kW] | energy [kJ/km] | valve HF / rated | stroke HF [mm] | valve saturated |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name in SCENARIOS:
        for c in CONTROLLERS:
            m = rows[name][c]
            lines.append(
                f"| {name} | {NAMES[c]} | {m['body_accel_wk_rms']:.3f} | {m['pitch_ptp_deg']:.3f} | "
                f"{m['tire_load_rms_ratio_worst']:.3f} | {1e3 * m['stroke_rms_m_worst']:.1f} / "
                f"{1e3 * m['stroke_max_excursion_m_worst']:.1f} | {m['supply_power_kw_total']:.2f} | "
                f"{m['supply_energy_kj_per_km']:.0f} | "
                + ("–" if c == "hps" else f"{m['valve_current_hf_rms_fraction']:.3f}") + " | "
                f"{1e3 * m['stroke_hf_rms_m']:.3f} | " + ("–" if c == "hps" else f"{m['saturation_fraction']:.3f}") + " |")
    return lines


def anchor_table(data: dict) -> list[str]:
    rows = data["metrics"]["ideal_stroke_servo"]
    lines = ["| scenario | HPS | M-PID | DCC |", "|---|---|---|---|"]
    for name in SCENARIOS:
        r = rows[name]
        lines.append(f"| {name} | {_pair(r['hps'])} | {_pair(r['mpid'], r['hps'])} | {_pair(r['dcc'], r['hps'])} |")
    return lines


def _sweep_grid(data: dict, cell) -> list[str]:
    """A class x speed table of the ISO sweep, ``cell(dcc_metrics, hps_metrics)`` in each place."""
    sweep = data.get("sweep", {})
    if not sweep:
        return ["(no sweep in docs/data/results.json: tools/results_tables.py --run-sweep)"]
    from vehicle_dcc.sim.road_families import ISO_CLASSES, SPEEDS_KM_H  # noqa: PLC0415

    lines = ["| class | " + " | ".join(f"{v:g} km/h" for v in SPEEDS_KM_H) + " |", "|---|" + "---|" * len(SPEEDS_KM_H)]
    for iso in ISO_CLASSES:
        cells = []
        for v in SPEEDS_KM_H:
            name = next(n for n in sweep if n.startswith(f"iso_{iso}_{v:g}kmh_"))
            cells.append(cell(sweep[name]["dcc"], sweep[name]["hps"]))
        lines.append(f"| {iso} | " + " | ".join(cells) + " |")
    return lines


def sweep_table(data: dict) -> list[str]:
    """The ISO 8608 sweep (realistic plant): DCC / HPS of PTP, RMS and W_k RMS per class and speed."""
    def cell(d: dict, h: dict) -> str:
        ratios = [d[k] / h[k] for k in ("body_accel_ptp", "body_accel_rms", "body_accel_wk_rms")]
        text = " / ".join(f"{r:.2f}" for r in ratios)
        return f"**{text}**" if max(ratios) >= 1.0 else text

    return _sweep_grid(data, cell)


def sweep_detector_table(data: dict) -> list[str]:
    """The ISO sweep's DCC limit-cycle detectors per class and speed: valve current above 20 Hz over rated and
    stroke above 20 Hz [mm] (bold over the realism issue's thresholds, vehicle_dcc.sim.margin_search's), with
    the HPS's own stroke above 20 Hz on that road: what the road puts there through the wheel, which a
    self-sustained oscillation would not need."""
    from vehicle_dcc.sim.margin_search import HF_CURRENT_FRACTION_LIMIT, HF_STROKE_LIMIT_M  # noqa: PLC0415

    def cell(d: dict, h: dict) -> str:
        current, stroke = d["valve_current_hf_rms_fraction"], d["stroke_hf_rms_m"]
        c = f"{current:.3f}" if current <= HF_CURRENT_FRACTION_LIMIT else f"**{current:.3f}**"
        x = f"{1e3 * stroke:.2f}" if stroke <= HF_STROKE_LIMIT_M else f"**{1e3 * stroke:.2f}**"
        return f"{c} / {x} (HPS {1e3 * h['stroke_hf_rms_m']:.2f})"

    return _sweep_grid(data, cell)


def _margin_cell(value, fmt: str) -> str:
    return "–" if value is None or (isinstance(value, float) and not math.isfinite(value)) else fmt.format(value)


def margins_table(margins: dict[str, dict]) -> list[str]:
    lines = ["| plant | controller | linear GM [dB] | linear PM [°] | linear delay margin [samples] | "
             "simulated delay margin [extra samples] | simulated valve-gain margin [dB] | simulated force-gain margin [dB] |",
             "|---|---|---|---|---|---|---|---|"]
    for profile, report in margins.items():
        for c in ("dcc", "mpid"):
            entry = report.get("controllers", {}).get(c)
            if entry is None:
                continue
            lin, sim = entry.get("linear", {}), entry.get("simulated", {})
            lines.append(f"| {profile} | {NAMES[c]} | {_margin_cell(lin.get('gain_margin_db'), '{:.1f}')} | "
                         f"{_margin_cell(lin.get('phase_margin_deg'), '{:.0f}')} | "
                         f"{_margin_cell(lin.get('delay_margin_samples'), '{:.2f}')} | "
                         f"{_margin_cell(sim.get('delay_margin_samples'), '{}')} | "
                         f"{_margin_cell(sim.get('valve_gain_margin_db'), '{:.1f}')} | "
                         f"{_margin_cell(sim.get('force_gain_margin_db'), '{:.1f}')} |")
    return lines



def readme_table(data: dict, margins: dict[str, dict]) -> list[str]:
    """The README's one table: the realistic plant's HPS / M-PID / DCC on the four test roads, each controller's
    stability margins beside its ride, and the paper's experimental changes against HPS below (quoted)."""
    real = data["metrics"]["realistic"]
    report = margins.get("realistic", {}).get("controllers", {})
    lines = ["| realistic plant | " + " | ".join(SCENARIOS) + " | linear GM [dB] / PM [°] | simulated margins: delay "
             "[extra samples], valve gain [dB], force gain [dB] |", "|---|" + "---|" * (len(SCENARIOS) + 2)]

    def change(value: float, base: float) -> str:
        return f"{100.0 * (value / base - 1.0):+.0f} %"

    def margin_cells(controller: str) -> str:
        entry = report.get(controller)
        if entry is None:
            return "– | –"
        lin, sim = entry.get("linear", {}), entry.get("simulated", {})
        return (f"{_margin_cell(lin.get('gain_margin_db'), '{:.1f}')} / {_margin_cell(lin.get('phase_margin_deg'), '{:.0f}')}"
                f" | {_margin_cell(sim.get('delay_margin_samples'), '{}')}, "
                f"{_margin_cell(sim.get('valve_gain_margin_db'), '{:.1f}')}, "
                f"{_margin_cell(sim.get('force_gain_margin_db'), '{:.1f}')}")

    lines.append("| HPS: PTP / RMS [m/s²] | " + " | ".join(
        f"{real[s]['hps']['body_accel_ptp']:.2f} / {real[s]['hps']['body_accel_rms']:.3f}" for s in SCENARIOS) + " | – | – |")
    for c in ("mpid", "dcc"):
        cells = [f"{change(real[s][c]['body_accel_ptp'], real[s]['hps']['body_accel_ptp'])} / "
                 f"{change(real[s][c]['body_accel_rms'], real[s]['hps']['body_accel_rms'])}" for s in SCENARIOS]
        lines.append(f"| {NAMES[c]}: PTP / RMS against HPS | " + " | ".join(cells) + f" | {margin_cells(c)} |")
    for i, c in ((1, "mpid"), (2, "dcc")):
        cells = []
        for s in SCENARIOS:
            paper = PAPER.get(s)
            cells.append(f"{change(paper['ptp'][i], paper['ptp'][0])} / {change(paper['rms'][i], paper['rms'][0])}"
                         if paper else "no table")
        lines.append(f"| paper's experiment, {NAMES[c]} | " + " | ".join(cells) + " | – | – |")
    return lines

DATA = ROOT / "docs" / "data"
ABLATION_NAMES = {"design": "the shipped loop", "no_force_lowpass": "no force low-pass (w_F = 0)",
                  "alpha_0": "no rate feed-forward (alpha = 0)", "alpha_1": "full rate feed-forward (alpha = 1)",
                  "no_lead": "no lead (as shipped)", "study_lead": "lead 8.2 ms, N 3.18",
                  "no_gain_estimate": "no valve-gain estimate (datasheet gain)",
                  "stroke_servo": "the stroke-servo cascade"}


def ablation_table(ablation: dict) -> list[str]:
    """docs/data/ablation.json (tools/design/ablate_force_loop.py): each variant's worst and best road."""
    lines = ["| plant | variant | PTP / HPS (4 roads) | RMS / HPS (4 roads) | valve HF / rated, worst | saturated, worst |",
             "|---|---|---|---|---|---|"]
    for plant, data in ablation.get("plants", {}).items():
        for name, roads in data["variants"].items():
            ptp = [r["ptp_ratio"] for r in roads.values()]
            rms = [r["rms_ratio"] for r in roads.values()]
            lines.append(f"| {plant} | {ABLATION_NAMES.get(name, name)} | {min(ptp):.2f}–{max(ptp):.2f} | "
                         f"{min(rms):.2f}–{max(rms):.2f} | {max(r['valve_current_hf_rms_fraction'] for r in roads.values()):.3f} | "
                         f"{max(r['saturation_fraction'] for r in roads.values()):.3f} |")
    return lines


def period_table(period: dict) -> list[str]:
    """docs/data/corner_period.json (tools/design/corner_period.py): the shipped DCC at 4, 2 and 1 ms."""
    periods = list(period.get("periods", {}))
    if not periods:
        return ["(no docs/data/corner_period.json)"]
    roads = list(period["periods"][periods[0]])
    lines = ["| road | " + " | ".join(f"{p}: PTP / RMS / W_k vs HPS, valve HF" for p in periods) + " |",
             "|---|" + "---|" * len(periods)]
    for road in roads:
        cells = []
        for p in periods:
            r = period["periods"][p][road]
            cells.append(f"{r['ptp_ratio']:.2f} / {r['rms_ratio']:.2f} / {r['wk_rms_ratio']:.2f}, "
                         f"{r['valve_current_hf_rms_fraction']:.3f}")
        lines.append(f"| {road} | " + " | ".join(cells) + " |")
    return lines


SWEEP_RATIOS = ("ptp_ratio", "rms_ratio", "wk_rms_ratio")


def _below_and_worst(roads: dict) -> tuple[int, dict[str, str]]:
    """How many of ``roads`` (name -> corner_period.json's ratios) the DCC is below HPS on in all of PTP, RMS and
    W_k RMS, and per ratio the road with the worst one."""
    below = sum(all(r[k] < 1.0 for k in SWEEP_RATIOS) for r in roads.values())
    return below, {k: max(roads, key=lambda n: roads[n][k]) for k in SWEEP_RATIOS}


def period_sweep_table(period: dict) -> list[str]:
    """docs/data/corner_period.json's ``sweep``: the shipped DCC on the whole ISO A-D x 10-60 km/h sweep at each
    corner period: how many roads it is below HPS on in all of PTP, RMS and W_k RMS, its worst ratio of each,
    and how many roads break either limit-cycle detector (margin_search's thresholds)."""
    from vehicle_dcc.sim.margin_search import HF_CURRENT_FRACTION_LIMIT, HF_STROKE_LIMIT_M  # noqa: PLC0415

    sweeps = period.get("sweep", {})
    if not sweeps:
        return ["(no sweep in docs/data/corner_period.json: tools/design/corner_period.py)"]
    lines = ["| corner period | roads below HPS in PTP, RMS and W_k | worst PTP / HPS | worst RMS / HPS | worst W_k / HPS "
             "| roads over a detector: valve HF, stroke HF (worst stroke HF [mm], HPS's there) |",
             "|---|---|---|---|---|---|"]
    for name, roads in sweeps.items():
        below, worst_road = _below_and_worst(roads)
        worst = []
        for k, road in worst_road.items():
            iso, speed = road.split("_")[1:3]            # iso_C_60kmh_s5017
            worst.append(f"{roads[road][k]:.2f} ({iso} at {speed.removesuffix('kmh')} km/h)")
        valve = sum(r["valve_current_hf_rms_fraction"] > HF_CURRENT_FRACTION_LIMIT for r in roads.values())
        stroke = sum(r["stroke_hf_rms_m"] > HF_STROKE_LIMIT_M for r in roads.values())
        top = max(roads.values(), key=lambda r: r["stroke_hf_rms_m"])
        lines.append(f"| {name} | {below} of {len(roads)} | " + " | ".join(worst) + f" | {valve}, {stroke} "
                     f"({1e3 * top['stroke_hf_rms_m']:.2f}, HPS {1e3 * top['hps_stroke_hf_rms_m']:.2f}) |")
    return lines


def _ms(samples, period_ms: float, fmt: str) -> str:
    """``samples`` of delay and what they are in milliseconds at this period, or a dash."""
    if samples is None:
        return "–"
    return f"{fmt.format(samples)} ({samples * period_ms:.1f} ms)"


def _period_margins_row(label: str, entry: dict) -> str:
    lin, sim = entry["linear"], entry["simulated"]
    period_ms = entry["control_period_s"] * 1e3
    # The crossover whose delay margin is the loop's (the smallest over every gain crossover).
    worst = min(lin.get("gain_crossovers") or [{"rad_s": None, "delay_margin_samples": math.inf}],
                key=lambda c: c["delay_margin_samples"])
    return (f"| {label} | {_margin_cell(lin.get('gain_margin_db'), '{:.1f}')} | "
            f"{_margin_cell(lin.get('phase_margin_deg'), '{:.0f}')} at {_margin_cell(lin.get('crossover_rad_s'), '{:.0f}')} | "
            f"{_ms(lin.get('delay_margin_samples'), period_ms, '{:.2f}')} at {_margin_cell(worst['rad_s'], '{:.0f}')} | "
            f"{_ms(sim.get('delay_margin_samples'), period_ms, '{}')} | "
            f"{_margin_cell(sim.get('valve_gain_margin_db'), '{:.1f}')} | "
            f"{_margin_cell(sim.get('force_gain_margin_db'), '{:.1f}')} |")


DESIGNED_1MS_LABEL = "1 ms, designed for it (`config/dcc_corner_1ms.yaml`)"


def period_margins_table(period: dict) -> list[str]:
    """docs/data/corner_period.json's ``margins``: the shipped DCC's linear and simulated margins at each period
    (docs/margins.md; the worse valve branch and the worse road, as `vehicle-dcc margins`), and those of the
    corner designed for a 1 ms loop (``designed_1ms``)."""
    margins = period.get("margins", {})
    if not margins:
        return ["(no margins in docs/data/corner_period.json)"]
    lines = ["| corner period | linear GM [dB] | linear PM [°] at crossover [rad/s] | "
             "linear delay margin [samples (ms)] at crossover [rad/s] | simulated delay margin [extra samples (ms)] | "
             "simulated valve-gain margin [dB] | simulated force-gain margin [dB] |", "|---|---|---|---|---|---|---|"]
    for p in sorted(margins, key=lambda p: -float(p.split()[0])):   # the shipped 4 ms first
        lines.append(_period_margins_row(p, margins[p]))
    if "designed_1ms" in period:
        lines.append(_period_margins_row(DESIGNED_1MS_LABEL, period["designed_1ms"]["margins"]))
    return lines


def period_designed_table(period: dict, spread_4ms: dict) -> list[str]:
    """The corner designed for a 1 ms loop against the shipped one at 4 and at 1 ms (docs/data/corner_period.json,
    ``designed_1ms``; the 4 ms spread from docs/data/spread.json): the four test roads' DCC / HPS PTP and RMS (bold
    over the realism issue's 0.65 and 0.70), the ISO sweep, the detectors' worst and the spread campaign."""
    designed = period.get("designed_1ms")
    if not designed or "sweep" not in period:
        return ["(no designed_1ms in docs/data/corner_period.json: tools/design/corner_period.py)"]
    test_roads = [n for n in SCENARIOS if n in designed["roads"]]

    def ride(r: dict) -> str:
        ptp = f"{r['ptp_ratio']:.2f}" if r["ptp_ratio"] <= 0.65 else f"**{r['ptp_ratio']:.2f}**"
        rms = f"{r['rms_ratio']:.2f}" if r["rms_ratio"] <= 0.70 else f"**{r['rms_ratio']:.2f}**"
        return f"{ptp} / {rms}"

    def sweep(roads: dict) -> str:
        below, worst_road = _below_and_worst(roads)
        worst = " / ".join(f"{roads[road][k]:.2f}" for k, road in worst_road.items())
        return f"{below} of {len(roads)}; {worst}" if below == len(roads) else f"**{below} of {len(roads)}**; {worst}"

    def detectors(roads: dict) -> str:
        return (f"{max(r['valve_current_hf_rms_fraction'] for r in roads.values()):.3f}, "
                f"{100 * max(r['saturation_fraction'] for r in roads.values()):.1f} %")

    def spread(s: dict) -> str:
        if not s:
            return "–"
        return (f"{s['limit_cycles']} of {s['draws']}; {s['ptp_ratio']['median']:.2f} / {s['rms_ratio']['median']:.2f}, "
                f"{s['ptp_ratio']['worst']:.2f} / {s['rms_ratio']['worst']:.2f}")

    lines = ["| corner | " + " | ".join(f"{road}: PTP / RMS vs HPS" for road in test_roads)
             + " | ISO sweep: roads below HPS in PTP, RMS and W_k; worst PTP / RMS / W_k | valve HF, saturated "
             "(worst road of both) | spread, 100 draws: limit cycles; median, worst PTP / RMS |",
             "|---|" + "---|" * (len(test_roads) + 3)]
    rows = (("4 ms, shipped (the built-in default)", period["periods"]["4 ms"], period["sweep"]["4 ms"], spread_4ms),
            ("1 ms, the shipped gains", period["periods"]["1 ms"], period["sweep"]["1 ms"], {}),
            (DESIGNED_1MS_LABEL, designed["roads"], designed["sweep"], designed["spread"]))
    for label, roads, sweep_roads, spread_summary in rows:
        every = {**{n: roads[n] for n in test_roads}, **sweep_roads}
        lines.append(f"| {label} | " + " | ".join(ride(roads[n]) for n in test_roads) + f" | {sweep(sweep_roads)} | "
                     f"{detectors(every)} | {spread(spread_summary)} |")
    return lines


def period_current_table(period: dict) -> list[str]:
    """docs/data/corner_period.json's ``flat_road_current``: the nominal DCC's valve current on the margins' flat
    step as the decay rule reads it, over the whole band the period samples and below the judgement band."""
    current = period.get("flat_road_current", {})
    if not current:
        return ["(no flat_road_current in docs/data/corner_period.json)"]
    band = f"0–{next(iter(current.values()))['judgement_band_hz']:g} Hz"
    lines = [f"| corner period | band | standing truck [% rated] | 1 s after the step [% rated] | last 1 s [% rated] | "
             "last / after the step | decay rule: limit cycle |", "|---|---|---|---|---|---|---|"]
    for p in sorted(current, key=lambda p: -float(p.split()[0])):   # the shipped 4 ms first
        entry = current[p]
        for key, name in (("all", "all"), ("in_band", band)):
            r = entry[key]
            lines.append(f"| {p} | {name} | {100 * r['standing_rms_fraction']:.2f} | {100 * r['after_step_rms_fraction']:.2f} | "
                         f"{100 * r['last_second_rms_fraction']:.2f} | {r['late_over_early']:.2f} | "
                         f"{'yes' if r['decay_rule_limit_cycle'] else 'no'} |")
    return lines


def bands_table(bands: dict) -> list[str]:
    """docs/data/high_speed_bands.json (tools/design/high_speed_bands.py): DCC / HPS body-acceleration RMS per band."""
    periods = sorted(bands.get("periods", {}), key=lambda p: -float(p.split()[0]))  # the shipped 4 ms first
    if not periods:
        return ["(no docs/data/high_speed_bands.json)"]
    heads = [f"{lo:g}–{hi:g} Hz" for lo, hi in bands["bands_hz"]]
    lines = ["| road | period | PTP / RMS vs HPS | " + " | ".join(heads) + " |", "|---|---|---|" + "---|" * len(heads)]
    for road in bands["periods"][periods[0]]:
        for p in periods:
            r = bands["periods"][p].get(road)
            if r is None:
                continue
            lines.append(f"| {road} | {p} | {r['ptp_ratio']:.2f} / {r['rms_ratio']:.2f} | "
                         + " | ".join(f"{x:.2f}" for x in r["band_rms_ratio"]) + " |")
        # what each ratio is of: a band the road hardly excites has a large ratio of two small numbers
        hps = bands["periods"][periods[0]][road]["band_rms_hps_m_s2"]
        lines.append(f"| {road} | HPS band RMS [m/s²] ({periods[0]}) | | " + " | ".join(f"{x:.3f}" for x in hps) + " |")
    return lines


def bus_load_table() -> list[str]:
    """The CAN load per 4 ms cycle of each architecture, 2-6 axles (vehicle_dcc.bus.can.bus_load: computed
    from the CAN database's frames, worst-case bit stuffing, 500 kbit/s; no run involved)."""
    from vehicle_dcc.bus.can import bus_load, max_axles_within  # noqa: PLC0415

    axles = range(2, 7)
    lines = ["| control traffic per 4 ms cycle | " + " | ".join(f"{n} axles" for n in axles) + " |",
             "|---|" + "---|" * len(axles)]
    for architecture, name in (("dcc", "DCC"), ("centralized", "centralized (M-PID)")):
        loads = [bus_load(architecture, n) for n in axles]
        lines.append(f"| {name}: CAN frames, worst-case load | "
                     + " | ".join(f"{b.control_frames}, {b.control_load_pct:.1f} %" for b in loads) + " |")
    fits = ", ".join(f"{max_axles_within(limit)} at {limit:g} %" for limit in (50.0, 80.0, 100.0))
    lines.append(f"| centralized: most axles within a load limit | {fits} | | | | |")
    return lines


def spread_table(spread: dict) -> list[str]:
    """docs/data/spread.json (vehicle-dcc spread): the parameter-spread campaign's summary."""
    if not spread:
        return ["(no docs/data/spread.json)"]
    return ["| draws | with a limit cycle | over a detector's absolute threshold | DCC/HPS PTP median / worst | "
            "RMS median / worst | valve HF worst | stroke HF worst [mm] | saturated worst |",
            "|---|---|---|---|---|---|---|---|",
            f"| {spread['draws']} | {spread['limit_cycles']} | {spread['over_detector']} | "
            f"{spread['ptp_ratio']['median']:.2f} / "
            f"{spread['ptp_ratio']['worst']:.2f} | {spread['rms_ratio']['median']:.2f} / {spread['rms_ratio']['worst']:.2f} | "
            f"{spread['valve_current_hf_rms_fraction']['worst']:.3f} | {1e3 * spread['stroke_hf_rms_m']['worst']:.3f} | "
            f"{spread['saturation_fraction']['worst']:.3f} |"]


def study_bench_table(bench: dict) -> list[str]:
    """docs/data/study_bench.json (bench/bench_study.py): the study engine's throughput, overhead and memory."""
    if not bench:
        return ["(no docs/data/study_bench.json: run bench/bench_study.py)"]
    one, two = bench["throughput"]["one_worker"], bench["throughput"]["two_workers"]
    m = bench["memory"]
    load = "–".join(f"{x:.1f}" for x in (min(bench["load_average_before"] + bench["load_average_after"]),
                                         max(bench["load_average_before"] + bench["load_average_after"])))
    # the chunking (runs per Dask task), in the JSON since the engine sends several runs per task
    tasks = (f"; {one['tasks']} and {two['tasks']} Dask tasks, {one['runs_per_task']:.1f} and "
             f"{two['runs_per_task']:.1f} runs per task ({one['runs_per_task_setting']})" if "tasks" in one else "")
    memory_tasks = (f", {m['tasks']} Dask tasks of {m['runs_per_task']:.1f} runs" if "tasks" in m else "")
    # the machine's own ceiling for the ratio (the same runs in plain processes, no Dask), since the bench has it
    c = bench["throughput"].get("ceiling")
    ceiling = (f"; without Dask, the same runs in 2 plain processes against 1: {c['ratio']:.2f}x, the ceiling on "
               f"this machine (Dask's ratio is {bench['throughput']['ratio_of_ceiling']:.2f} of it; a run's CPU time "
               f"{100 * bench['throughput']['run_cpu_growth']['plain']:+.0f} % with both processes busy, "
               f"{100 * bench['throughput']['run_cpu_growth']['dask']:+.0f} % on 2 Dask workers)" if c else "")
    workers = f"workers {1e3 * one['worker_cpu_beside_runs_s_per_run']:.1f} ms beside the run"
    if "cpu_overhead_fraction_steady" in one:
        cpu = (f"{100 * one['cpu_overhead_fraction_steady']:.1f} % ({workers}, driver "
               f"{1e3 * one['driver_cpu_s_per_run_steady']:.1f} ms; over the whole study, its start and end included, "
               f"{100 * one['cpu_overhead_fraction']:.1f} % and driver {1e3 * one['driver_cpu_s_per_run']:.1f} ms);")
    else:
        cpu = (f"{100 * one['cpu_overhead_fraction']:.1f} % ({workers}, driver {1e3 * one['driver_cpu_s_per_run']:.1f} "
               "ms);")
    return ["| what | measured | target |", "|---|---|---|",
            f"| throughput, {one['runs']} DCC runs of a 10 s ISO C road (mean run {1e3 * one['mean_run_time_s']:.0f} ms "
            f"on 1 worker, {1e3 * two['mean_run_time_s']:.0f} ms on 2{tasks}) | 1 worker {one['runs_per_s']:.2f} runs/s, "
            f"2 workers {two['runs_per_s']:.2f} runs/s: {bench['throughput']['ratio']:.2f}x (load average {load} on "
            f"{bench['cores']} cores; the runs got {one['cores_obtained']:.2f} and {two['cores_obtained']:.2f} cores' "
            f"worth of CPU){ceiling} | >= {bench['throughput']['target_ratio']:g}x |",
            f"| engine overhead per run (1 worker, steady state) | wall: {100 * one['overhead_fraction']:.1f} % of the "
            f"run ({1e3 * (one['wall_per_run_per_worker_s'] - one['mean_run_time_s']):.1f} ms); CPU: {cpu} the "
            f"study's fixed cost {one['fixed_cost_s']:.2f} s | <= {100 * bench['overhead_target_fraction']:g} % |",
            f"| driver memory, {m['runs']} runs of 0.2 s on 2 workers ({m['runs_per_s']:.1f} runs/s, driver "
            f"{1e3 * m['driver_cpu_s_per_run']:.1f} ms CPU per run{memory_tasks}) | RSS {m['rss_mib_at_10_percent']:.0f} MiB at 10 % "
            f"of the rows, {m['rss_mib_at_50_percent']:.0f} at 50 %, {m['rss_mib_at_last_row']:.0f} at the last "
            f"({m['rss_mib_growth_10_to_100_percent']:+.1f} MiB from 10 %), {m['rss_mib_after_compaction']:.0f} after "
            f"the final compaction; table {m['table_bytes'] / 1e6:.1f} MB | flat |",
            f"| measured | {bench['date']}, commit {bench['commit']}, `{bench['command']}` | |"]


def engine_bench_table(bench: dict) -> list[str]:
    """docs/data/engine_bench.json (bench/bench_engine.py): in-process speed per profile, the bare plant kernel
    measured in the same run, CPU time of the process, best of the repeats."""
    if not bench:
        return ["(no docs/data/engine_bench.json: run bench/bench_engine.py --json docs/data/engine_bench.json)"]
    targets = bench["targets"]["rtf_cpu"]
    machine = bench["machine"]
    loads = machine["load_average_before"] + machine["load_average_after"]
    lines = ["| profile | bare plant kernel: zero currents / the DCC's currents | DCC (of the kernel: zero currents / "
             "the DCC's currents) | M-PID | HPS |", "|---|---|---|---|---|"]
    for profile, p in bench["profiles"].items():
        dcc = p["dcc"]
        lines.append(f"| {profile} | {p['kernel']['rtf_cpu']:.0f}x / {p['kernel_dcc_currents']['rtf_cpu']:.0f}x | "
                     f"{dcc['rtf_cpu']:.0f}x ({dcc['over_kernel']:.2f} / {dcc['over_dcc_kernel']:.2f}) | "
                     f"{p['mpid']['rtf_cpu']:.0f}x | {p['hps']['rtf_cpu']:.0f}x |")
    # Before the compiled laws: the studies issue's own measurement (quoted, like the paper's numbers), on the
    # plant of then (the ideal actuator, the laws in Python), so the "after" to read it against is that row.
    lines.append("| before (the studies issue's figures: ideal actuator, laws in Python) | 392x | 101-103x | 67-68x "
                 "| 195-207x |")
    lines.append(f"| target | | >= {targets['dcc']:g}x (>= {bench['targets']['dcc_over_kernel']:g}) | "
                 f">= {targets['mpid']:g}x | >= {targets['hps']:g}x |")
    lines.append(f"| measured | {bench['date']}, commit {bench['commit']}, {bench['scenario']} "
                 f"{bench['profiles'][next(iter(bench['profiles']))]['sim_time_s']:g} s, best of {bench['repeat']}, "
                 f"load average {min(loads):.1f}-{max(loads):.1f} on {machine['cpus']} cores | | | |")
    return lines


def _load(name: str) -> dict:
    path = DATA / name
    return json.loads(path.read_text()) if path.is_file() else {}


def load_margins() -> dict[str, dict]:
    return {p: json.loads(path.read_text()) for p, path in MARGINS_JSON.items() if path.is_file()}


def blocks(data: dict, margins: dict[str, dict]) -> dict[str, list[str]]:
    period = _load("corner_period.json")
    return {"readme": readme_table(data, margins), "summary": summary_table(data), "targets": targets_table(data), "engineering": engineering_table(data),
            "anchor": anchor_table(data), "margins": margins_table(margins), "sweep": sweep_table(data),
            "sweep_detectors": sweep_detector_table(data), "ablation": ablation_table(_load("ablation.json")),
            "period": period_table(period), "period_sweep": period_sweep_table(period),
            "period_designed": period_designed_table(period, _load("spread.json")), "period_margins": period_margins_table(period),
            "period_current": period_current_table(period), "bands": bands_table(_load("high_speed_bands.json")),
            "spread": spread_table(_load("spread.json")), "study_bench": study_bench_table(_load("study_bench.json")),
            "bus_load": bus_load_table(), "engine_bench": engine_bench_table(_load("engine_bench.json"))}


def replace_blocks(text: str, generated: dict[str, list[str]]) -> str:
    """``text`` with every ``<!-- results:NAME -->`` ... ``<!-- /results:NAME -->`` block regenerated."""
    out, pos = [], 0
    while True:
        start = text.find("<!-- results:", pos)
        if start < 0:
            out.append(text[pos:])
            return "".join(out)
        head_end = text.index("-->", start) + 3
        name = text[start + len("<!-- results:"):head_end - 3].strip()
        end_marker = f"<!-- /results:{name} -->"
        end = text.index(end_marker, head_end)
        if name not in generated:
            raise SystemExit(f"unknown results block {name!r}")
        out.append(text[pos:head_end] + "\n" + "\n".join(generated[name]) + "\n")
        pos = end


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", action="store_true", help="fresh runs into docs/data/results.json")
    parser.add_argument("--run-sweep", action="store_true", help="fresh ISO sweep runs into the JSON's sweep part")
    parser.add_argument("--write", action="store_true", help="regenerate the tables in README.md and docs/ (the files in DOCS)")
    parser.add_argument("--check", action="store_true", help="exit 1 if a table in the docs differs from the JSON")
    args = parser.parse_args(argv)
    if args.run:
        data = run_all(progress=lambda text: print(f"\r{text:60s}", end="", file=sys.stderr, flush=True))
        print(file=sys.stderr)
        RESULTS_JSON.parent.mkdir(parents=True, exist_ok=True)
        if RESULTS_JSON.is_file():   # --run-sweep's part is kept (test_results_pins checks both against fresh runs)
            data["sweep"] = json.loads(RESULTS_JSON.read_text()).get("sweep", {})
        RESULTS_JSON.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
        print(f"wrote {RESULTS_JSON.relative_to(ROOT)}")
    if args.run_sweep:
        data = json.loads(RESULTS_JSON.read_text())
        data["sweep"] = run_sweep(progress=lambda text: print(f"\r{text:60s}", end="", file=sys.stderr, flush=True))
        print(file=sys.stderr)
        RESULTS_JSON.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
        print(f"wrote the sweep into {RESULTS_JSON.relative_to(ROOT)}")
    data = json.loads(RESULTS_JSON.read_text())
    generated = blocks(data, load_margins())
    stale = []
    for path in DOCS:
        text = path.read_text()
        new = replace_blocks(text, generated)
        if new != text:
            if args.write:
                path.write_text(new)
                print(f"wrote the tables of {path.relative_to(ROOT)}")
            else:
                stale.append(str(path.relative_to(ROOT)))
    if args.check and stale:
        print("out of date (run tools/results_tables.py --write): " + ", ".join(stale), file=sys.stderr)
        return 1
    if not (args.run or args.run_sweep or args.write or args.check):
        for name, lines in generated.items():
            print(f"### {name}\n\n" + "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
