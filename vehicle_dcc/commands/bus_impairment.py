"""Ride metrics of DCC and centralized (M-PID) control when the shared vehicle bus is impaired.

Each case runs both architectures on the ROS 2 graph with a delay (control cycles), a jitter
(extra 0..N cycles) and a loss probability applied by every receiver of a shared-bus control
stream: the M-PID node's IMU input and the servo corners' stroke references. DCC corners take
nothing from the bus for control, so their metrics must equal the ideal-bus run exactly; the
centralized scheme shows how it degrades. The first case of --delays/--jitter/--loss (all 0 by
default) is the reference each row is compared with.
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

from ..architectures import BUS_SCHEMES, for_bus
from ..bus.impairment import BusImpairment
from ..errors import ConfigError

NAME = "bus-impairment"
HELP = "ride metrics of DCC vs centralized control with bus delay, jitter and loss injected"
ARCHITECTURES = {bus: for_bus(bus).name for bus in BUS_SCHEMES}   # bus scheme -> the controller it carries
METRICS = ("body_accel_ptp", "body_accel_rms", "pitch_ptp_deg", "roll_ptp_deg")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="convex10", help="scenario name or YAML (default convex10)")
    parser.add_argument("--duration", type=float, default=8.0, metavar="S",
                        help="simulated seconds per run (default 8.0)")
    parser.add_argument("--params", action="append", metavar="FILE", default=[],
                        help="parameter overlay(s) on the built-in file (e.g. config/dcc_tuned.yaml)")
    parser.add_argument("--delays", type=int, nargs="+", default=[0, 1, 3, 10], metavar="CYCLES",
                        help="bus delays to run, in control cycles (default 0 1 3 10)")
    parser.add_argument("--jitter", type=int, nargs="+", default=[0], metavar="CYCLES",
                        help="jitter values, in cycles (default 0)")
    parser.add_argument("--loss", type=float, nargs="+", default=[0.0], metavar="P",
                        help="loss probabilities in [0, 1) (default 0)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the impairment draws (default 1)")
    parser.add_argument("--json", metavar="FILE", help="write the results JSON here")


def _cases(args) -> list[BusImpairment]:
    cases = []
    for delay, jitter, loss in itertools.product(args.delays, args.jitter, args.loss):
        cases.append(BusImpairment(delay_cycles=delay, jitter_cycles=jitter, loss_prob=loss, seed=args.seed))
    if not cases:
        raise ConfigError("no impairment case to run")
    return cases


def run(args: argparse.Namespace) -> int:
    from ..model.scenarios import load_scenario  # noqa: PLC0415
    from ..params import load_config  # noqa: PLC0415
    from ..ros.orchestrate import run_ros  # noqa: PLC0415

    if not (math.isfinite(args.duration) and 0.0 < args.duration <= 3600.0):
        raise ConfigError(f"--duration {args.duration!r}: must be a finite number in (0, 3600] s")
    config = load_config(*args.params)
    scenario = replace(load_scenario(args.scenario), duration_s=float(args.duration))
    cases = _cases(args)
    rows = []
    for architecture, controller in ARCHITECTURES.items():
        reference = None
        for case in cases:
            print(f"{architecture}: delay {case.delay_cycles}, jitter {case.jitter_cycles}, loss {case.loss_prob:g} ...",
                  file=sys.stderr, flush=True)
            result = run_ros(config, scenario, controller, impairment=case)
            metrics = {k: result.metrics[k] for k in METRICS}
            if reference is None:
                reference = metrics
            rows.append({"architecture": architecture, "delay_cycles": case.delay_cycles,
                         "jitter_cycles": case.jitter_cycles, "loss_prob": case.loss_prob, "metrics": metrics,
                         "change_pct": {k: 100.0 * (metrics[k] - reference[k]) / reference[k] if reference[k] else 0.0
                                        for k in METRICS},
                         "identical_to_first_case": metrics == reference,
                         "faults": len(result.extra["faults"])})
    print(format_table(rows, config.simulation.control_period_s))
    if args.json:
        try:
            Path(args.json).write_text(json.dumps({"scenario": scenario.name, "duration_s": scenario.duration_s,
                                                   "runs": rows}, indent=2) + "\n")
        except OSError as err:
            raise ConfigError(f"--json {args.json!r}: cannot write: {err.strerror}") from err
    return 0


def format_table(rows: list[dict], period_s: float) -> str:
    head = (f"{'architecture':12s} {'delay':>9s} {'jitter':>6s} {'loss':>5s}  {'acc PTP':>8s} {'acc RMS':>8s} "
            f"{'pitch PTP':>9s} {'roll PTP':>8s}  {'RMS vs 1st':>10s}  same as 1st")
    lines = [head, "-" * len(head)]
    for r in rows:
        m = r["metrics"]
        delay = f"{r['delay_cycles']} ({r['delay_cycles'] * period_s * 1e3:.0f} ms)"
        lines.append(f"{r['architecture']:12s} {delay:>9s} {r['jitter_cycles']:6d} {r['loss_prob']:5.2f}  "
                     f"{m['body_accel_ptp']:8.3f} {m['body_accel_rms']:8.3f} {m['pitch_ptp_deg']:9.3f} "
                     f"{m['roll_ptp_deg']:8.3f}  {r['change_pct']['body_accel_rms']:+9.1f}%  "
                     f"{'yes' if r['identical_to_first_case'] else 'no'}")
    return "\n".join(lines)
