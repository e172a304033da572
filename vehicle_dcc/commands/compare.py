"""Run HPS, M-PID and DCC on one scenario and print a Table 2-style comparison.

Body vertical acceleration PTP and RMS (with % change against HPS), pitch and roll PTP, and the
actuator force PTP of each front corner. A fourth column, "ideal (DCC target)", is the impedance the
DCC emulates, realised perfectly (vehicle_dcc.sim.engine.run_ideal: the spring K_d/(K_f unit), damper
B_d/(K_f unit) and force integral built into the plant, no servo); it always runs in process, also
with --engine ros. --plots writes figures like the paper's Figures 6, 7 and 11-14 (--format png, svg
or pdf); --json writes {"scenario", "engine", "results": {"hps", "mpid", "dcc", "ideal"}}, every entry
with the same keys ("ideal" has engine "inproc").

A second table (:func:`format_engineering_table`) gives what a suspension engineer reports besides
comfort: road holding (dynamic tire load r.m.s. over the static load, worst corner), working space
(stroke r.m.s. and largest excursion from static, worst corner), hydraulic power (mean supply and
throttled power over all corners, supply energy per km) and the two limit-cycle detectors (valve
current and stroke r.m.s. above 20 Hz). The per-corner values are in --json (vehicle_dcc.sim.metrics).

--record DIR, ros engine: one rosbag2 directory per controller, DIR/hps/, DIR/mpid/, DIR/dcc/ (each
with its metadata.yaml; `report DIR` and `bag info DIR` report each run), and the in-process ideal
run as DIR/ideal.npz. In process: DIR/hps.npz, DIR/mpid.npz, DIR/dcc.npz, DIR/ideal.npz.
--run-dir DIR keeps each ROS run's folder as DIR/<controller>/.
"""
from __future__ import annotations

import argparse

from ..architectures import title
from ..errors import ConfigError
from ..params import plant_profile
from ..report.plots import FORMATS
from ..sim.engine import CONTROLLERS, run_ideal
from ._runner import (ENGINES, Progress, add_namespace_argument, add_run_options, apply_duration, load_run_inputs,
                      output_directory, recording_gaps, run_one, text_table, write_json)

NAME = "compare"
HELP = "run hps, mpid, dcc and the ideal impedance on one scenario and print the paper-style comparison table"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", required=True, help="built-in scenario name or a scenario YAML path")
    parser.add_argument("--engine", choices=ENGINES, default="inproc", help="where to run (default: inproc)")
    parser.add_argument("--params", action="append", metavar="FILE",
                        help="parameter file layered over the built-in one (repeatable, later wins)")
    parser.add_argument("--json", metavar="FILE", help="write the comparison JSON here")
    parser.add_argument("--plots", metavar="DIR", help="write the comparison figures into this directory")
    parser.add_argument("--format", choices=FORMATS, default="png", dest="fmt",
                        help="figure file format (default png)")
    parser.add_argument("--record", metavar="DIR",
                        help="record every run: ros engine DIR/<controller>/ bag directories, in process "
                             "DIR/<controller>.npz")
    add_run_options(parser)
    add_namespace_argument(parser)


def _pct(value: float, base: float) -> str:
    if base == 0.0:
        return ""
    change = 100.0 * (value - base) / base
    return f" ({'-' if change < 0 else '+'}{abs(change):.1f}%)"


def format_table(scenario: str, results: dict) -> str:
    """The comparison table as text: one row per quantity, one column per controller."""
    names = [c for c in (*CONTROLLERS, "ideal") if c in results]
    m = {c: results[c].metrics for c in names}
    base = m.get("hps")
    corners = results[names[0]].record.corners[:2]
    rows = [("body accel PTP [m/s^2]", "body_accel_ptp", True, 1.0, "{:.3f}"),
            ("body accel RMS [m/s^2]", "body_accel_rms", True, 1.0, "{:.3f}"),
            ("body accel W_k RMS [m/s^2]", "body_accel_wk_rms", True, 1.0, "{:.3f}"),
            ("body accel VDV [m/s^1.75]", "body_accel_vdv", False, 1.0, "{:.3f}"),
            ("pitch PTP [deg]", "pitch_ptp_deg", False, 1.0, "{:.3f}"),
            ("roll PTP [deg]", "roll_ptp_deg", False, 1.0, "{:.3f}")]
    header = ["quantity"] + [title(c) for c in names]
    table = []
    for label, key, pct, scale, fmt in rows:
        cells = [label]
        for c in names:
            v = m[c][key] * scale
            cell = fmt.format(v)
            if pct and base is not None and c != "hps":
                cell += _pct(m[c][key], base[key])
            cells.append(cell)
        table.append(cells)
    for corner in corners:
        cells = [f"actuator force PTP {corner} [kN]"]
        for c in names:
            v = m[c]["actuator_force_ptp_n"][corner]
            cell = f"{v / 1e3:.2f}"
            if base is not None and c != "hps":
                cell += _pct(v, base["actuator_force_ptp_n"][corner])
            cells.append(cell)
        table.append(cells)
    return text_table(f"scenario {scenario}", header, table)


# (label, metric key, scale to the shown unit, format): worst corner or total over the corners
ENGINEERING_ROWS = (
    ("tire load RMS / static, worst [-]", "tire_load_rms_ratio_worst", 1.0, "{:.4f}"),
    ("stroke RMS, worst [mm]", "stroke_rms_m_worst", 1e3, "{:.2f}"),
    ("stroke max excursion, worst [mm]", "stroke_max_excursion_m_worst", 1e3, "{:.2f}"),
    ("supply power, total [kW]", "supply_power_kw_total", 1.0, "{:.3f}"),
    ("throttled valve power, total [kW]", "valve_power_kw_total", 1.0, "{:.3f}"),
    ("supply energy [kJ/km]", "supply_energy_kj_per_km", 1.0, "{:.1f}"),
    ("valve current >20 Hz RMS, worst [% rated]", "valve_current_hf_rms_fraction", 100.0, "{:.3f}"),
    ("stroke >20 Hz RMS, worst [um]", "stroke_hf_rms_m", 1e6, "{:.3f}"),
)


def format_engineering_table(scenario: str, metrics: dict) -> str:
    """Road holding, working space, power and limit cycles as text: ``metrics`` maps a column label
    (a controller name, or any label) to its metrics dict; NaN (not computable) prints as "n/a"."""
    names = list(metrics)
    header = ["quantity"] + [title(c) for c in names]
    table = []
    for label, key, scale, fmt in ENGINEERING_ROWS:
        cells = [label]
        for c in names:
            value = metrics[c].get(key, float("nan"))
            cells.append("n/a" if value != value else fmt.format(value * scale))
        table.append(cells)
    return text_table(f"scenario {scenario}: road holding, working space, power, limit cycles", header, table)


def run(args: argparse.Namespace) -> int:
    config, scenario = load_run_inputs(args.params, args.scenario)
    scenario = apply_duration(scenario, args.duration, config)
    if args.run_dir and args.engine != "ros":
        raise ConfigError(f"--run-dir {args.run_dir!r}: only the ros engine has run folders (node logs, files)")
    record_dir = output_directory(args.record, "--record") if args.record else None
    run_root = output_directory(args.run_dir, "--run-dir") if args.run_dir else None
    if record_dir is not None and args.engine == "ros":
        taken = [str(record_dir / c) for c in CONTROLLERS if (record_dir / c).exists()]
        if taken:  # a bag directory that exists would get this run as its next file: two runs in one bag
            raise ConfigError(f"--record {args.record!r}: {', '.join(taken)} already exist(s); record into a new "
                              "directory")
    progress = Progress(len(CONTROLLERS) + 1)
    results = {}
    for controller in CONTROLLERS:
        record = None
        if record_dir is not None:
            record = str(record_dir / controller) if args.engine == "ros" else str(record_dir / f"{controller}.npz")
        results[controller] = run_one(args.engine, config, scenario, controller, record=record, progress=progress,
                                      run_dir=str(run_root / controller) if run_root else None,
                                      namespace=args.namespace)
    callback = progress.start(f"inproc ideal {scenario.name}")
    results["ideal"] = run_ideal(config, scenario, progress=callback)
    progress.finish(results["ideal"])
    if record_dir is not None:
        path = record_dir / "ideal.npz"
        try:
            results["ideal"].record.save_npz(path)
        except OSError as err:
            raise ConfigError(f"--record {args.record!r}: cannot write {path.name}: {err.strerror}") from err
    print(format_table(scenario.name, results))
    print()
    print(format_engineering_table(scenario.name, {c: r.metrics for c, r in results.items()}))
    write_json(args.json, {"scenario": scenario.name, "engine": args.engine, "plant_profile": plant_profile(config),
                           "results": {c: r.to_json() for c, r in results.items()}})
    if args.plots:
        from ..report.plots import write_comparison_plots  # noqa: PLC0415

        records = {c: r.record for c, r in results.items()}
        for path in write_comparison_plots(records, output_directory(args.plots, "--plots"), scenario.name,
                                           fmt=args.fmt):
            print(f"wrote {path}")
    return recording_gaps(results.values())
