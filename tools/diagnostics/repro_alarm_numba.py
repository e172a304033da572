"""Repro: an exception raised from a SIGALRM handler inside numba's first compile of the plant kernels.

Why this exists: test_bad_input_properties once stopped accepted CLI commands with a 1 s SIGALRM whose
handler raised. servo-response builds a Plant, whose first call compiles (or loads from the numba cache)
the @njit kernels of vehicle_dcc/model/plant.py; the handler's exception then lands at whatever bytecode runs
inside numba and llvmlite, including their ownership bookkeeping between two C calls. This script
interrupts that compile again and again in one process at random delays, with a private, empty numba
cache (so every round compiles), and then runs the plant. Outcomes seen (docs/journal/2026-12-reliability.md):
"RuntimeError: no compiled object yet for <Library '_advance'>", "RuntimeError: generator raised
StopIteration" on every later compile, "Exception ignored on calling ctypes callback function" and a
segmentation fault in llvmlite's Module._dispose, called from ObjectRef.__del__ (a module freed twice).

    NUMBA_CACHE_DIR=$(mktemp -d) .venv/bin/python -X faulthandler tools/diagnostics/repro_alarm_numba.py SEED [ROUNDS]

Exit 0: the process survived every round; 1: numba raised something else; 139 (-11): segmentation fault.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import random
import signal
import sys
import time
import traceback

import numpy as np

from vehicle_dcc.params import load_config
from vehicle_dcc.model.plant import Plant, _advance
from vehicle_dcc.model.scenarios import scenario_from_mapping


class Stop(Exception):
    """What the old test's handler raised."""


def _raise(*_):
    raise Stop()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("seed", type=int, nargs="?", default=0, help="seed of the random delays (0)")
    parser.add_argument("rounds", type=int, nargs="?", default=40, help="interrupted compiles (40)")
    args = parser.parse_args()
    if "NUMBA_CACHE_DIR" not in os.environ:
        print("set NUMBA_CACHE_DIR to an empty directory, or numba loads the kernels from the cache", file=sys.stderr)
        return 2
    seed, rounds = args.seed, args.rounds
    rng = random.Random(seed)
    config = load_config()
    flat = scenario_from_mapping({"speed_m_s": 0.0, "duration_s": 1.0, "road": {"components": []}},
                                 default_name="flat", where="repro")
    signal.signal(signal.SIGALRM, _raise)
    other = 0
    for i in range(rounds):
        delay = rng.uniform(0.02, 1.5)
        signal.setitimer(signal.ITIMER_REAL, delay)
        t0 = time.monotonic()
        try:
            Plant(config, flat, suspension="active")
            outcome = "compiled"
        except Stop:
            outcome = "interrupted"
        except Exception as err:  # noqa: BLE001 - what numba raises from a half-built state is the finding
            outcome = f"error {type(err).__name__}: {str(err)[:120]}"
            other += 1
            traceback.print_exc()
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
        print(f"round {i} alarm after {delay:.2f} s: {outcome} after {time.monotonic() - t0:.2f} s "
              f"(compiled signatures of _advance: {len(_advance.signatures)})", flush=True)
        if outcome == "compiled":
            break
    signal.signal(signal.SIGALRM, signal.SIG_DFL)
    plant = Plant(config, flat, suspension="active")
    for _ in range(100):
        plant.advance(np.full(len(config.vehicle.geometry.ids), 0.1))
    print(f"ran 100 steps, state sha1 {hashlib.sha1(plant.state.tobytes()).hexdigest()[:12]}", flush=True)
    return 1 if other else 0


if __name__ == "__main__":
    sys.exit(main())
