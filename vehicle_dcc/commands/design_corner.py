"""Design the velocity-compensated DCC corner for the realistic plant: the loop's gains and the impedance
chosen together on design roads that are not test scenarios, under comfort, valve and stability-margin
constraints (vehicle_dcc.sim.corner_design; docs/corner-design.md). Writes an overlay and a JSON of
every candidate.
"""
from __future__ import annotations

import argparse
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
    parser.add_argument("--output", metavar="FILE", help="write the chosen design as a parameter overlay here")
    parser.add_argument("--json", metavar="FILE", help="write every candidate's numbers as JSON here")


def run(args: argparse.Namespace) -> int:
    from ..params import load_config  # noqa: PLC0415
    from ..sim.corner_design import overlay_text, search  # noqa: PLC0415

    if args.samples < 0:
        raise ConfigError(f"--samples {args.samples}: must be >= 0")
    if args.margin_candidates < 0:
        raise ConfigError(f"--margin-candidates {args.margin_candidates}: must be >= 0")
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

    result = search(config, samples=args.samples, seed=args.seed, margin_candidates=args.margin_candidates,
                    progress=progress)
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
            Path(args.output).write_text(overlay_text(chosen["gains"], f"samples {args.samples}, seed {args.seed}"))
    if args.json:
        write_json(args.json, result)
    return 0 if chosen is not None else 1
