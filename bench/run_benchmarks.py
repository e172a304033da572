"""`make bench`: every speed benchmark of the project, one after the other, printing figures.

Speed targets live here, not in timed tests: on a shared 2-core machine a timed test flakes.
Ratios are only comparable within one run of this script.
"""
from __future__ import annotations

import runpy
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
# (script, arguments): the in-process engine against the bare plant kernel (figures to docs/data/engine_bench.json),
# the nodes' start-up with compiled laws; the graph twice, 3 axles with and without recording plus the real-time mode, and
# 6 axles (12 corner processes) in lockstep; the real-time floor of this machine (the graph's data path
# with every node's work taken out) for 3 and 6 axles, to read the real-time figures against.
BENCHMARKS = [("bench_plant.py", []), ("bench_engine.py", ["--json", str(HERE.parent / "docs" / "data" / "engine_bench.json")]),
              ("bench_startup.py", []), ("bench_dds.py", []),
              ("bench_graph.py", ["--record"]),
              ("bench_graph.py", ["--params", str(HERE.parent / "config" / "vehicle_dcc_6axle.yaml"),
                                  "--realtime-duration", "0"]),
              ("bench_rt_floor.py", ["--pipe"]), ("bench_rt_floor.py", ["--responders", "12"]),
              ("bench_bag.py", []), ("bench_plant_state.py", []),
              ("bench_corner.py", ["--mode", "dcc"]), ("bench_corner.py", ["--mode", "servo"])]


def main() -> int:
    failures = 0
    for name, args in BENCHMARKS:
        path = HERE / name
        if not path.exists():
            print(f"== {name}: missing", flush=True)
            failures += 1
            continue
        print(f"== {name} {' '.join(args)}".rstrip(), flush=True)
        started = time.perf_counter()
        saved_argv = sys.argv
        sys.argv = [str(path), *args]
        try:
            runpy.run_path(str(path), run_name="__main__")
        except SystemExit as stop:
            if stop.code not in (0, None):
                failures += 1
        finally:
            sys.argv = saved_argv
        print(f"   ({time.perf_counter() - started:.1f} s)", flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
