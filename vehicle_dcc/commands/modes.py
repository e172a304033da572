"""Print the natural modes of the linearised passive vehicle (HPS corners, tires in contact).

Two tables: the damped modes (one per eigenvalue pair of the first-order system, or per real root
of an overdamped motion) with natural frequency |lambda|, damped frequency |Im lambda| and damping
ratio -Re lambda/|lambda|; then the classical undamped frequencies of K phi = w^2 M phi. Each mode
is named after where its kinetic energy sits (heave, pitch, roll, or a wheel hop named by the
heave, pitch or roll pattern its wheels move in, or "with the body at rest"); coincident roots are
one line, "k coincident modes", and a wheel's real roots say whether they are the slow or the fast
one. --json writes {"modes": [{"name", "undamped_hz", "damped_hz", "damping_ratio", "multiplicity"},
...], "undamped_modes": [{"name", "undamped_hz", "multiplicity"}, ...]}.
"""
from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from ..corners import MAX_AXLES, MIN_AXLES
from ..errors import ConfigError
from ..model.modes import undamped_modes, vehicle_modes
from ..params import load_config

NAME = "modes"
HELP = "natural frequencies and damping of the linearised passive vehicle"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--axles", type=int, default=None,
                        help=f"built-in vehicle with this many axles ({MIN_AXLES}..{MAX_AXLES}; default 3)")
    parser.add_argument("--params", action="append", metavar="FILE",
                        help="parameter file layered over the built-in one (repeatable, later wins)")
    parser.add_argument("--json", metavar="FILE", help="also write the modes as JSON here")


def multiplicity(name: str) -> int:
    """How many modes one undamped entry stands for (its name says "k coincident modes")."""
    match = re.search(r"(\d+) coincident modes", name)
    return int(match.group(1)) if match else 1


def run(args: argparse.Namespace) -> int:
    if args.axles is not None and not MIN_AXLES <= args.axles <= MAX_AXLES:
        raise ConfigError(f"--axles = {args.axles}: must be from {MIN_AXLES} to {MAX_AXLES}")
    config = load_config(*(args.params or []), axles=args.axles)
    modes = vehicle_modes(config)
    classical = undamped_modes(config)
    print(f"Damped modes, {config.axles}-axle passive vehicle (k_s = {config.passive.spring_stiffness_n_m:g} N/m, "
          f"b_s = {config.passive.damping_n_s_m:g} N s/m):")
    width = max(len(name) for name in [m.name for m in modes] + [n for n, _ in classical])
    print(f"  {'mode':<{width}} {'f_n [Hz]':>9} {'f_d [Hz]':>9} {'zeta':>7}")
    for mode in modes:
        print(f"  {mode.name:<{width}} {mode.undamped_hz:9.3f} {mode.damped_hz:9.3f} {mode.damping_ratio:7.3f}")
    print("Undamped modes (K phi = w^2 M phi):")
    for name, hz in classical:
        print(f"  {name:<{width}} {hz:9.3f}")
    if args.json:
        payload = {"modes": [m.as_dict() for m in modes],
                   "undamped_modes": [{"name": name, "undamped_hz": hz, "multiplicity": multiplicity(name)}
                                      for name, hz in classical]}
        try:
            Path(args.json).write_text(json.dumps(payload, indent=2) + "\n")
        except OSError as err:
            raise ConfigError(f"--json {args.json}: cannot write it ({err.strerror})") from err
        except ValueError as err:  # a NUL byte in the path
            raise ConfigError(f"--json {args.json!r}: cannot write it ({err})") from err
    return 0
