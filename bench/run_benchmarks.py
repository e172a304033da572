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
BENCHMARKS = ["bench_plant.py", "bench_engine.py", "bench_dds.py", "bench_graph.py", "bench_bag.py", "bench_plant_state.py"]


def main() -> int:
    failures = 0
    for name in BENCHMARKS:
        path = HERE / name
        if not path.exists():
            print(f"== {name}: missing", flush=True)
            failures += 1
            continue
        print(f"== {name}", flush=True)
        started = time.perf_counter()
        saved_argv = sys.argv
        sys.argv = [str(path)]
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
