"""Design the velocity-compensated DCC corner for the realistic plant: the loop's gains and the impedance
chosen together on design roads that are not test scenarios, under comfort, valve and stability-margin
constraints (vehicle_dcc.sim.corner_design; docs/corner-design.md). Writes an overlay and a JSON of
every candidate.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..errors import ConfigError
from ._runner import write_json

NAME = "design-corner"
HELP = "design the DCC corner loop on non-test design roads with margin constraints; write an overlay"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", action="append", metavar="FILE",
                        help="parameter file layered over the built-in one (repeatable, later wins); the search "
                             "starts from its force_loop gains")
    parser.add_argument("--samples", type=int, default=60, help="random candidates after the start design (default 60)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the candidate draws (default 0)")
    parser.add_argument("--margin-candidates", type=int, default=4,
                        help="feasible candidates checked for their margins, best first (default 4)")
    parser.add_argument("--objective-max-speed", type=float, default=None, metavar="KM_H",
                        help="design roads up to this speed [km/h] are in the objective, faster ones only in the "
                             "envelope constraint (default 30; 60 puts every design road in the objective, "
                             "what a 1 ms corner loop can ride: docs/corner-design.md)")
    parser.add_argument("--delay-margin-ms", type=float, default=None, metavar="MS",
                        help="require the simulated delay margin to be at least this long in time too, not "
                             "only 2 samples (at a 1 ms loop 2 samples are 2 ms; the 4 ms design has 8)")
    parser.add_argument("--output", metavar="FILE", help="write the chosen design as a parameter overlay here")
    parser.add_argument("--json", metavar="FILE", help="write every candidate's numbers as JSON here")


def run(args: argparse.Namespace) -> int:
    from ..params import load_config  # noqa: PLC0415
    from ..sim.corner_design import OBJECTIVE_MAX_SPEED_KM_H, overlay_text, search  # noqa: PLC0415

    if args.samples < 0:
        raise ConfigError(f"--samples {args.samples}: must be >= 0")
    if args.margin_candidates < 0:
        raise ConfigError(f"--margin-candidates {args.margin_candidates}: must be >= 0")
    if args.objective_max_speed is not None and not (math.isfinite(args.objective_max_speed)
                                                     and args.objective_max_speed > 0.0):
        raise ConfigError(f"--objective-max-speed {args.objective_max_speed}: must be a positive speed in km/h")
    if args.delay_margin_ms is not None and not (math.isfinite(args.delay_margin_ms) and args.delay_margin_ms >= 0.0):
        raise ConfigError(f"--delay-margin-ms {args.delay_margin_ms}: must be a non-negative time in ms")
    for flag, path in (("--output", args.output), ("--json", args.json)):
        if path and not Path(path).resolve().parent.is_dir():
            raise ConfigError(f"{flag} {path!r}: its directory does not exist")
    config = load_config(*(args.params or []))
    interactive = sys.stderr.isatty()
    last = [0.0]

    def progress(text: str) -> None:
        import time  # noqa: PLC0415

        now = time.monotonic()
        if interactive:
            print(f"\r{text:<90.90}", end="", file=sys.stderr, flush=True)
        elif now - last[0] >= 10.0:
            print(text, file=sys.stderr, flush=True)
            last[0] = now

    objective_speed = OBJECTIVE_MAX_SPEED_KM_H if args.objective_max_speed is None else args.objective_max_speed
    delay_s = None if args.delay_margin_ms is None else args.delay_margin_ms * 1e-3
    result = search(config, samples=args.samples, seed=args.seed, margin_candidates=args.margin_candidates,
                    objective_max_speed_km_h=objective_speed, delay_margin_s=delay_s, progress=progress)
    if interactive:
        print(file=sys.stderr)
    chosen = result["chosen"]
    if chosen is None:
        print("design-corner: no candidate met every constraint and margin; best candidates in --json", file=sys.stderr)
    else:
        print(f"design-corner: chosen, worst ratio to HPS {chosen['objective']:.3f} on {chosen['worst_road']}")
        for key, value in chosen["gains"].items():
            print(f"  force_loop.{key}: {value:.6g}")
        if args.output:
            note = f"samples {args.samples}, seed {args.seed}"
            if args.objective_max_speed is not None:
                note += f", objective up to {objective_speed:g} km/h"
            if args.delay_margin_ms is not None:
                note += f", delay margin >= {args.delay_margin_ms:g} ms"
            Path(args.output).write_text(overlay_text(chosen["gains"], note))
    if args.json:
        write_json(args.json, result)
    return 0 if chosen is not None else 1
