"""Print the in-process real-time factor of 20 s convex10 for DCC, M-PID and HPS (controllers included).

Run alone: ``.venv/bin/python bench/bench_engine.py [--params FILE] [--repeat N]``; best of N runs,
after one warm-up run so numba's cached kernel load is not counted. Two figures: wall clock (the
run's own real_time_factor) and this process's CPU time, which other agents' load on the shared
cores does not inflate (the "one core" figure of issue 4).
"""
from __future__ import annotations

import argparse
import time

from vehicle_dcc.sim.engine import run_inproc
from vehicle_dcc.params import load_config
from vehicle_dcc.model.scenarios import load_scenario


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", action="append", default=[], help="parameter overlay on the built-in (recommended) set")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    config = load_config(*(args.params or []))
    scenario = load_scenario("convex10")
    run_inproc(config, scenario, "hps")  # warm-up: kernel load / compile
    for controller in ("dcc", "mpid", "hps"):
        walls, cpus = [], []
        for _ in range(args.repeat):
            cpu0 = time.process_time()
            result = run_inproc(config, scenario, controller)
            cpus.append(time.process_time() - cpu0)
            walls.append(result.wall_time_s)
        sim = result.sim_time_s
        print(f"inproc {controller:4s} convex10 {sim:.0f} s: wall {min(walls):.3f} s, {sim / min(walls):.1f}x real time; "
              f"CPU {min(cpus):.3f} s, {sim / min(cpus):.1f}x real time per core")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
