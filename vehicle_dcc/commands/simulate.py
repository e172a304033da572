"""Run one scenario with one controller (hps, mpid or dcc) and print its metrics.

The in-process engine steps plant and controllers in one loop; the ROS engine runs the same core
classes as a node graph in lockstep and gives bit-identical metrics. --json writes the run's
metrics JSON; --record writes the run's signals (in-process: a .npz archive; ROS: a rosbag2
directory). --duration runs the scenario for that many simulated seconds instead of its own;
--run-dir keeps the ROS run's folder (node logs, parameter and scenario files), else removed.
"""
from __future__ import annotations

import argparse
import json

from ..engine import CONTROLLERS
from ._runner import (ENGINES, add_namespace_argument, add_run_options, apply_duration, load_run_inputs,
                      recording_gaps, run_one, write_json)

NAME = "simulate"
HELP = "run one scenario with one controller and print its metrics"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--engine", choices=ENGINES, default="inproc", help="where to run (default: inproc)")
    parser.add_argument("--controller", choices=CONTROLLERS, required=True, help="suspension controller")
    parser.add_argument("--scenario", required=True, help="built-in scenario name or a scenario YAML path")
    parser.add_argument("--params", action="append", metavar="FILE",
                        help="parameter file layered over the built-in one (repeatable, later wins)")
    parser.add_argument("--json", metavar="FILE", help="write the run's metrics JSON here")
    parser.add_argument("--record", metavar="PATH",
                        help="record the run (in-process: a .npz file; ros: a rosbag2 directory, or one .mcap file)")
    parser.add_argument("--inject-fault", action="append", metavar="SPEC", dest="inject_fault",
                        help="fault to inject (ros engine only), e.g. kill:l1@2.0 (repeatable)")
    add_run_options(parser)
    add_namespace_argument(parser)


def run(args: argparse.Namespace) -> int:
    config, scenario = load_run_inputs(args.params, args.scenario)
    scenario = apply_duration(scenario, args.duration, config)
    result = run_one(args.engine, config, scenario, args.controller, record=args.record, faults=args.inject_fault,
                     run_dir=args.run_dir, namespace=args.namespace)
    payload = result.to_json()
    write_json(args.json, payload)
    print(json.dumps(payload, indent=2))
    return recording_gaps([result])
