"""Write a road profile as CSV with columns x_m,left_m,right_m (heights in m along the road).

Either an ISO 8608 random road (--iso-class A..H, --length, --dx, --seed; the stationary profile
from x = 0, no fade-in; amplitudes sqrt(2 G_d(n) dn), n0 = 0.1 cycles/m, w = 2, band
--min-wavenumber..--max-wavenumber cycles/m; --tracks independent|identical|isotropic), or the
road of a scenario (--scenario NAME_OR_FILE) as the plant samples it, from the rear axle's start
position to the end of the run (road x has the front axle at 0 at t = 0).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..errors import ConfigError, RoadError
from ..model.road import ISO_CLASSES, TRACK_MODES, IsoRandomRoad, Road
from ..model.scenarios import load_scenario
from ..params import load_config

NAME = "road"
HELP = "write an ISO 8608 random road or a scenario's road as CSV (x_m,left_m,right_m)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--iso-class", metavar="CLASS", help=f"ISO 8608 class, one of {', '.join(ISO_CLASSES)}")
    source.add_argument("--scenario", metavar="NAME", help="dump this scenario's road (built-in name or YAML path)")
    parser.add_argument("--length", type=float, default=2000.0, help="ISO road length [m] (default 2000)")
    parser.add_argument("--dx", type=float, default=0.05, help="sample spacing [m] (default 0.05)")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the phases (default 0)")
    parser.add_argument("--min-wavenumber", type=float, default=0.011, help="lowest wavenumber [cycles/m]")
    parser.add_argument("--max-wavenumber", type=float, default=2.83, help="highest wavenumber [cycles/m]")
    parser.add_argument("--tracks", choices=TRACK_MODES, default="independent",
                        help="left/right relation (default independent)")
    parser.add_argument("--axles", type=int, default=None, help="vehicle for --scenario's extent (default 3)")
    parser.add_argument("--csv", metavar="FILE", required=True, help="output CSV file ('-' for stdout)")


def run(args: argparse.Namespace) -> int:
    if args.scenario is not None:
        scenario = load_scenario(args.scenario)
        geometry = load_config(axles=args.axles).vehicle.geometry
        rear = float(geometry.x_m[-1] - geometry.x_m[0])
        road = Road(scenario.road, x_start_m=rear, x_end_m=scenario.speed_m_s * scenario.duration_s + 1.0)
        x = road.x_m
        left, right = road.height(x, 0, scenario.duration_s), road.height(x, 1, scenario.duration_s)
    else:
        if args.dx <= 0.0:
            raise RoadError(f"--dx = {args.dx}: must be > 0")
        iso = IsoRandomRoad(iso_class=args.iso_class, seed=args.seed, length_m=args.length,
                            min_wavenumber_cpm=args.min_wavenumber, max_wavenumber_cpm=args.max_wavenumber,
                            tracks=args.tracks, fade_in_m=0.0)
        x, left, right = iso.profile(args.dx)
    table = np.column_stack([x, left, right])
    header = "x_m,left_m,right_m"
    if args.csv == "-":
        np.savetxt(sys.stdout, table, delimiter=",", header=header, comments="", fmt="%.6f,%.9f,%.9f")
        return 0
    try:
        np.savetxt(Path(args.csv), table, delimiter=",", header=header, comments="", fmt="%.6f,%.9f,%.9f")
    except OSError as err:
        raise ConfigError(f"--csv {args.csv}: cannot write it ({err.strerror})") from err
    print(f"wrote {len(x)} points over {x[-1] - x[0]:.2f} m to {args.csv}")
    return 0
