"""Run HPS, M-PID and DCC on one scenario and print a Table 2-style comparison.

Body vertical acceleration PTP and RMS (with % change against HPS), pitch and roll PTP, and the
actuator force PTP of each front corner. A fourth column, "ideal (DCC target)", is the impedance the
DCC emulates, realised perfectly (vehicle_dcc.engine.run_ideal: the spring K_d/(K_f unit), damper
B_d/(K_f unit) and force integral built into the plant, no servo); it always runs in process, also
with --engine ros. --plots writes PNG figures like the paper's Figures 6, 7 and 11-14; --json writes
{"scenario", "engine", "results": {"hps", "mpid", "dcc", "ideal"}}, every entry with the same keys
("ideal" has engine "inproc").
"""
from __future__ import annotations

import argparse

from ..engine import CONTROLLERS, run_ideal
from ..errors import ConfigError
from ._runner import (ENGINES, add_namespace_argument, load_run_inputs, output_directory, progress_printer,
                      recording_gaps, run_one, text_table, write_json)

NAME = "compare"
HELP = "run hps, mpid, dcc and the ideal impedance on one scenario and print the paper-style comparison table"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", required=True, help="built-in scenario name or a scenario YAML path")
    parser.add_argument("--engine", choices=ENGINES, default="inproc", help="where to run (default: inproc)")
    parser.add_argument("--params", action="append", metavar="FILE",
                        help="parameter file layered over the built-in one (repeatable, later wins)")
    parser.add_argument("--json", metavar="FILE", help="write the comparison JSON here")
    parser.add_argument("--plots", metavar="DIR", help="write comparison PNG figures into this directory")
    parser.add_argument("--record", metavar="DIR", help="record every run into this directory")
    add_namespace_argument(parser)


COLUMN_TITLES = {"hps": "HPS", "mpid": "M-PID", "dcc": "DCC", "ideal": "ideal (DCC target)"}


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
    header = ["quantity"] + [COLUMN_TITLES[c] for c in names]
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


def run(args: argparse.Namespace) -> int:
    config, scenario = load_run_inputs(args.params, args.scenario)
    record_dir = output_directory(args.record, "--record") if args.record else None
    suffix = ".npz" if args.engine == "inproc" else ".mcap"
    results = {}
    for controller in CONTROLLERS:
        record = str(record_dir / f"{scenario.name}_{controller}{suffix}") if record_dir else None
        results[controller] = run_one(args.engine, config, scenario, controller, record=record,
                                      namespace=args.namespace)
    results["ideal"] = run_ideal(config, scenario, progress=progress_printer(f"inproc ideal {scenario.name}"))
    if record_dir is not None:
        path = record_dir / f"{scenario.name}_ideal.npz"
        try:
            results["ideal"].record.save_npz(path)
        except OSError as err:
            raise ConfigError(f"--record {args.record!r}: cannot write {path.name}: {err.strerror}") from err
    print(format_table(scenario.name, results))
    write_json(args.json, {"scenario": scenario.name, "engine": args.engine,
                           "results": {c: r.to_json() for c, r in results.items()}})
    if args.plots:
        from ..plots import write_comparison_plots  # noqa: PLC0415

        records = {c: r.record for c, r in results.items()}
        for path in write_comparison_plots(records, args.plots, scenario.name):
            print(f"wrote {path}")
    return recording_gaps(results.values())
