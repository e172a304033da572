"""Measure each corner loop's stability margins two ways: the linearised loop and the simulated truck.

Linear: a quarter-car corner linearised about rest (spool, chambers, valve flow gains at the static
pressures, viscous friction), sampled with a zero-order hold and the command delay, closed through
the corner law identified from its own code (vehicle_dcc.control.CornerController); gain margin,
phase margin, crossover and delay margin of L = -C P with python-control, and whether the closed
loop is stable. Simulated: 6 s in-process runs on a flat road with a 10 mm step and on an ISO 8608
class C road at 50 km/h; the largest extra command delay, valve-gain factor and (DCC) force-loop-gain
factor with no limit cycle. Definitions and conventions: docs/margins.md.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import architectures
from ..errors import ConfigError
from ._runner import text_table, write_json

NAME = "margins"
HELP = "stability margins of the DCC and M-PID corner loops (linearised and simulated)"
CONTROLLERS = architectures.controlled_names()   # dcc, mpid


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", action="append", metavar="FILE",
                        help="parameter file layered over the built-in one (repeatable, later wins)")
    parser.add_argument("--controllers", default="dcc,mpid", metavar="LIST",
                        help="comma-separated controllers to measure, of dcc, mpid (default: dcc,mpid)")
    parser.add_argument("--linear-only", action="store_true", help="only the linearised margins (no simulation)")
    parser.add_argument("--json", metavar="FILE", help="write every figure as JSON here")


def parse_controllers(text: str) -> tuple[str, ...]:
    names = tuple(name.strip() for name in str(text).split(","))
    bad = [name for name in names if name not in CONTROLLERS]
    if not names or bad:
        raise ConfigError(f"--controllers {text!r}: {', '.join(repr(b) for b in bad) or 'empty'} is not one of "
                          f"{', '.join(CONTROLLERS)}")
    return tuple(dict.fromkeys(names))


def _fmt(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def format_table(report: dict) -> str:
    header = ["controller", "GM [dB]", "PM [deg]", "crossover [rad/s]", "delay margin [samples]", "stable",
              "sim delay [samples]", "sim valve gain [dB]", "sim force gain [dB]"]
    rows = []
    for name, entry in report["controllers"].items():
        lin = entry["linear"]
        sim = entry.get("simulated", {})
        rows.append([name, _fmt(lin["gain_margin_db"], ".2f"), _fmt(lin["phase_margin_deg"], ".1f"),
                     _fmt(lin["crossover_rad_s"], ".1f"), _fmt(lin["delay_margin_samples"], ".2f"),
                     "yes" if lin["closed_loop_stable"] else "NO",
                     _fmt(sim.get("delay_margin_samples"), "d") if sim else "n/a",
                     _fmt(sim.get("valve_gain_margin_db"), ".1f") if sim else "n/a",
                     _fmt(sim.get("force_gain_margin_db"), ".1f") if sim and name == "dcc" else "n/a"])
    return text_table("corner loop margins (linear: quarter-car, loop broken at the valve current)", header, rows)


def run(args: argparse.Namespace) -> int:
    from ..params import load_config  # noqa: PLC0415
    from ..sim.margins import margins_report  # noqa: PLC0415

    controllers = parse_controllers(args.controllers)
    if args.json and not Path(args.json).resolve().parent.is_dir():
        raise ConfigError(f"--json {args.json!r}: its directory does not exist")
    config = load_config(*(args.params or []))
    interactive = sys.stderr.isatty()

    def progress(text: str) -> None:
        if interactive:
            print(f"\rmargins: {text:<70.70}", end="", file=sys.stderr, flush=True)

    try:
        report = margins_report(config, controllers, linear_only=args.linear_only, progress=progress)
    finally:
        if interactive:
            print("\r" + " " * 80 + "\r", end="", file=sys.stderr, flush=True)
    report["params"] = list(args.params or [])
    print(format_table(report))
    write_json(args.json, report)
    return 0
