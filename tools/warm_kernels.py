"""Fill numba's disk cache once, in one process, before many processes need it (make test runs this first).

On a fresh clone the cache is empty, and the first node graph a test starts would have its six corner
processes and the plant compile the same kernels at once, each on its own (about 10-18 s of CPU per
process with an empty cache, bench/bench_startup.py); after this, every process loads them. It runs each
controller for a few steps through both step loops of the in-process engine (the compiled whole-run loop,
and the per-step kernels the ROS nodes call), so every kernel the graph and the engine use is compiled with
the argument types they use. Compiling what is already cached costs nothing: a warm cache makes this a
~2 s no-op.

    .venv/bin/python tools/warm_kernels.py
"""
from __future__ import annotations

import sys
import time
from dataclasses import replace


def main() -> int:
    start = time.monotonic()
    from vehicle_dcc.model.scenarios import load_scenario
    from vehicle_dcc.params import load_config
    from vehicle_dcc.sim.engine import CONTROLLERS, run_inproc

    config = load_config()
    scenario = replace(load_scenario("convex10"), duration_s=0.04)
    for controller in CONTROLLERS:
        for compiled_loop in (True, False):
            run_inproc(config, scenario, controller, compiled_loop=compiled_loop)
    print(f"numba kernels cached ({time.monotonic() - start:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
