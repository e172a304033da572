"""Fault campaign: kill and restart every node kind, drop, freeze and corrupt a sensor, delay
answers past the lockstep timeout, for DCC and the centralized M-PID scheme side by side.

Each case is one recorded lockstep run on the ROS 2 graph with the fault injected at
--fault-time. The table says whether the run finished, what every corner did (steps held at
null, watchdog trips, rejected references), how long until the fallback engaged, how much of the
recording survived and how the ride metrics degraded against the fault-free run. --json writes
every measurement. A run takes ~10-20 s of wall time per case.
"""
from __future__ import annotations

import argparse
import math
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

from ..errors import ConfigError
from ._runner import write_json

NAME = "faults"
HELP = "run the fault campaign (every node kind killed, sensors corrupted, answers delayed) and print a table"


def seconds(text: str) -> float:
    """An argparse type: a finite number of seconds > 0 (``nan``, ``inf`` and ``-1`` are refused by name)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number of seconds > 0")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ..reliability.campaign import ARCHITECTURES, CASE_NAMES  # noqa: PLC0415

    parser.add_argument("--scenario", default="convex10", help="built-in scenario name or YAML path (default convex10)")
    parser.add_argument("--duration", type=seconds, default=4.0,
                        help="simulated seconds of each run (default 4.0: the obstacle under every axle)")
    parser.add_argument("--fault-time", type=seconds, default=1.5, dest="fault_time",
                        help="simulated time of the fault (default 1.5 s, before the front axle reaches the bump)")
    parser.add_argument("--restart-after", type=seconds, default=1.0, dest="restart_after",
                        help="simulated seconds before a killed node is started again (default 1.0)")
    parser.add_argument("--step-timeout", type=seconds, default=1.0, dest="step_timeout",
                        help="the plant's lockstep timeout per answer (default 1.0 s wall)")
    parser.add_argument("--architectures", nargs="+", choices=tuple(ARCHITECTURES), default=list(ARCHITECTURES),
                        help="dcc and/or mpid (centralized); default both")
    parser.add_argument("--cases", nargs="+", choices=CASE_NAMES, default=list(CASE_NAMES),
                        help="which cases (default all; the fault-free run always runs as the baseline)")
    parser.add_argument("--params", action="append", metavar="FILE", help="parameter file over the built-in one")
    parser.add_argument("--work-dir", type=Path, default=None, help="where runs and bags go (default: a temp dir)")
    parser.add_argument("--json", metavar="FILE", help="write every measurement as JSON here")
    parser.add_argument("--markdown", metavar="FILE", help="also write the table here")


def run(args: argparse.Namespace) -> int:
    from ..model.scenarios import load_scenario  # noqa: PLC0415
    from ..params import load_config  # noqa: PLC0415
    from ..reliability.campaign import CampaignSettings, campaign_table, run_campaign  # noqa: PLC0415
    from ..ros.orchestrate import run_ros  # noqa: PLC0415 - the ROS side only when a campaign runs

    config = load_config(*(args.params or []))
    scenario = load_scenario(args.scenario)
    if args.duration > 3600.0:
        raise ConfigError(f"--duration {args.duration!r}: at most 3600 s")
    scenario = replace(scenario, duration_s=args.duration)
    settings = CampaignSettings(scenario=scenario, fault_time_s=args.fault_time, restart_after_s=args.restart_after,
                                step_timeout_s=args.step_timeout, architectures=tuple(args.architectures),
                                cases=tuple(args.cases))
    work_dir = args.work_dir or Path(tempfile.mkdtemp(prefix="vehicle_dcc_faults_"))
    campaign = run_campaign(config, settings, work_dir, run_graph=run_ros,
                            progress=lambda text: print(f"faults: {text}", file=sys.stderr, flush=True))
    campaign["work_dir"] = str(work_dir)
    table = campaign_table(campaign)
    print(f"fault campaign: {scenario.name}, {args.duration:g} s, fault at {args.fault_time:g} s, "
          f"restart after {args.restart_after:g} s, lockstep timeout {args.step_timeout:g} s; runs in {work_dir}\n")
    print(table)
    write_json(args.json, campaign)
    if args.markdown:
        try:
            Path(args.markdown).write_text(table)
        except OSError as err:
            raise ConfigError(f"--markdown {args.markdown!r}: cannot write: {err.strerror}") from err
    return 0
