"""Run one scenario with one controller (hps, mpid, dcc, or one a --law-module file registers) and print its metrics.

The in-process engine steps plant and controllers in one loop; the ROS engine runs the same core
classes as a node graph in lockstep and gives bit-identical metrics. --json writes the run's
metrics JSON; --record writes the run's signals (in-process: a .npz archive; ROS: a rosbag2
directory). --duration runs the scenario for that many simulated seconds instead of its own;
--run-dir keeps the ROS run's folder (node logs, parameter and scenario files), else removed.
"""
from __future__ import annotations

import argparse
import json
import sys

from ..architectures import import_user_module
from ..errors import ConfigError
from ..sim.engine import CONTROLLERS, check_controller
from ._runner import (ENGINES, add_namespace_argument, add_run_options, apply_duration, load_run_inputs, recording_gaps,
                      run_one, write_json)

NAME = "simulate"
HELP = "run one scenario with one controller and print its metrics"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--engine", choices=ENGINES, default="inproc", help="where to run (default: inproc)")
    parser.add_argument("--controller", required=True, metavar="NAME",
                        help=f"the architecture to run: {', '.join(CONTROLLERS)}, or one a --law-module file registers")
    parser.add_argument("--law-module", action="append", default=[], metavar="FILE",
                        help="a Python file (or module name) that registers corner/central laws and architectures "
                             "when imported, e.g. examples/custom_law.py (repeatable; docs/laws.md)")
    parser.add_argument("--scenario", required=True, help="built-in scenario name or a scenario YAML path")
    parser.add_argument("--params", action="append", metavar="FILE",
                        help="parameter file layered over the built-in one (repeatable, later wins)")
    parser.add_argument("--json", metavar="FILE", help="write the run's metrics JSON here")
    parser.add_argument("--record", metavar="PATH",
                        help="record the run (in-process: a .npz file; ros: a rosbag2 directory, or one .mcap file)")
    parser.add_argument("--inject-fault", action="append", metavar="SPEC", dest="inject_fault",
                        help="fault to inject (ros engine only), e.g. kill:l1@2.0 (repeatable)")
    add_run_options(parser)
    parser.add_argument("--timing", choices=("lockstep", "realtime"), default="lockstep",
                        help="ros engine: lockstep (deterministic, default) or realtime (the plant steps every "
                             "control period of wall time and reports deadline misses and latency)")
    parser.add_argument("--rt-scheduling", action="store_true",
                        help="ros engine: run the nodes under SCHED_FIFO once the graph is up (corners at "
                             "priority 60, the plant at 50, the M-PID node at 40; the logger stays ordinary); a "
                             "refusal (EPERM) is reported on stderr and in the JSON's \"scheduling\"")
    parser.add_argument("--cpu-affinity", action="append", metavar="KIND=CPUS", default=[],
                        help="ros engine: pin a node kind (plant, corner, mpid) to CPUs once the graph is up, "
                             "e.g. plant=0 or corner=0-1 (repeatable)")
    add_namespace_argument(parser)


def run(args: argparse.Namespace) -> int:
    for entry in args.law_module:
        import_user_module(entry, flag="--law-module")
    check_controller(args.controller)
    config, scenario = load_run_inputs(args.params, args.scenario)
    scenario = apply_duration(scenario, args.duration, config)
    affinity = {}
    for item in args.cpu_affinity:
        kind, sep, cpus = item.partition("=")
        if not sep:
            raise ConfigError(f"--cpu-affinity {item!r}: KIND=CPUS, e.g. corner=1")
        affinity[kind] = cpus
    result = run_one(args.engine, config, scenario, args.controller, record=args.record, faults=args.inject_fault,
                     run_dir=args.run_dir, timing=args.timing, rt_scheduling=args.rt_scheduling,
                     cpu_affinity=affinity, namespace=args.namespace)
    scheduling = result.extra.get("scheduling")
    if scheduling and scheduling["refused"]:
        print(f"warning: real-time scheduling {scheduling['summary']}", file=sys.stderr)
    payload = result.to_json()
    write_json(args.json, payload)
    print(json.dumps(payload, indent=2))
    return recording_gaps([result])
