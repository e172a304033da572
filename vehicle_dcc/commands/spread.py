"""Run the parameter-spread campaign: seeded draws of the hardware's and the truck's tolerances (bulk
modulus, flow gain and masses +/- 30 %, tire stiffness +/- 20 %, friction and sensor noise x 0.5 to x 2),
each driven with the DCC and the HPS; reports the limit cycles and the median and worst DCC/HPS ratios
(vehicle_dcc.sim.spread).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import ConfigError
from ._executor import add_executor_arguments, check_executor_arguments, executor_for
from ._runner import write_json

NAME = "spread"
HELP = "parameter-spread campaign: seeded tolerance draws, limit cycles and DCC/HPS ratios"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", action="append", metavar="FILE",
                        help="parameter file layered over the built-in one (repeatable, later wins)")
    parser.add_argument("--draws", type=int, default=100, help="number of seeded draws (default 100)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the draws (default 1)")
    parser.add_argument("--json", metavar="FILE", help="write the summary and every draw as JSON here")
    add_executor_arguments(parser)   # the runs go through the study engine (vehicle_dcc.study.runner)


def run(args: argparse.Namespace) -> int:
    from ..params import load_config  # noqa: PLC0415
    from ..sim.spread import campaign  # noqa: PLC0415

    if args.draws < 1:
        raise ConfigError(f"--draws {args.draws}: must be >= 1")
    if args.json and not Path(args.json).resolve().parent.is_dir():
        raise ConfigError(f"--json {args.json!r}: its directory does not exist")
    check_executor_arguments(args)
    config = load_config(*(args.params or []))
    interactive = sys.stderr.isatty()

    def progress(done: int, total: int) -> None:
        if interactive:
            print(f"\rspread: {done}/{total} runs", end="", file=sys.stderr, flush=True)
        elif done % 40 == 0 or done == total:
            print(f"spread: {done}/{total} runs", file=sys.stderr, flush=True)

    with executor_for(args) as executor:
        result = campaign(config, args.draws, seed=args.seed, progress=progress, run_many=executor.run_many)
    if interactive:
        print(file=sys.stderr)
    print(f"spread: {result['draws']} draws, {result['limit_cycles']} with a limit cycle ({result['over_detector']} "
          f"over a detector's absolute threshold); DCC/HPS PTP median "
          f"{result['ptp_ratio']['median']:.3f} worst {result['ptp_ratio']['worst']:.3f}, RMS median "
          f"{result['rms_ratio']['median']:.3f} worst {result['rms_ratio']['worst']:.3f}; valve HF worst "
          f"{result['valve_current_hf_rms_fraction']['worst']:.3f}, stroke HF worst "
          f"{1e3 * result['stroke_hf_rms_m']['worst']:.3f} mm")
    if args.json:
        write_json(args.json, result)
    return 0
