"""Plant speed: in-process real-time factor (simulated s per wall s) of 20 s of convex10, one core.

Two figures per suspension: ``advance`` only (the integration kernel and its call), and the whole
per-step plant interface an engine uses (corner_measurements + imu_sample + log_row + advance), and the
in-process engine's fast path (sensor_lists + log_vector + advance).
Active runs hold a trivial proportional stroke loop (current = -0.3 A/m * stroke) so the valves
open; the HPS (passive) run ignores currents. The kernel is compiled (or loaded from numba's cache)
before timing. Run alone: ``python bench/bench_plant.py``; the lead's run_benchmarks.py calls
``run()``, which returns the figures as a dict.
"""
from __future__ import annotations

import time

import numpy as np

from vehicle_dcc.params import load_config
from vehicle_dcc.model.plant import Plant
from vehicle_dcc.model.scenarios import load_scenario

STROKE_GAIN_A_M = 0.3
REPEATS = 5


def _one_run(config, scenario, suspension: str, full_interface: bool | str) -> float:
    plant = Plant(config, scenario, suspension=suspension)
    zero = np.zeros(plant.corners)
    start = time.perf_counter()
    if full_interface == "fast":
        currents = np.zeros(plant.corners)
        while not plant.finished:
            _, _, strokes, _ = plant.sensor_lists()
            plant.log_vector()
            for i, stroke in enumerate(strokes):
                currents[i] = -STROKE_GAIN_A_M * stroke
            plant.advance(currents)
    elif full_interface:
        while not plant.finished:
            measurements = plant.corner_measurements()
            plant.imu_sample()
            plant.log_row()
            strokes = np.array([m.stroke_m for m in measurements])
            plant.advance(-STROKE_GAIN_A_M * strokes)
    else:
        while not plant.finished:
            plant.advance(zero)
    return time.perf_counter() - start


def run(scenario_name: str = "convex10") -> dict[str, float]:
    config = load_config()
    scenario = load_scenario(scenario_name)
    warm = Plant(config, scenario, suspension="active")
    warm.advance(np.zeros(warm.corners))          # compile or load the cached kernel
    results: dict[str, float] = {}
    for suspension, label in (("active", "actuators"), ("passive", "hps")):
        for full, kind in ((False, "advance"), (True, "interface"), ("fast", "fast")):
            wall = min(_one_run(config, scenario, suspension, full) for _ in range(REPEATS))
            results[f"plant_rtf_{label}_{kind}"] = scenario.duration_s / wall
            results[f"plant_us_per_step_{label}_{kind}"] = wall / round(scenario.duration_s /
                                                                         config.simulation.control_period_s) * 1e6
    return results


def main() -> None:
    config = load_config()
    print(f"plant benchmark: convex10, 20 s, {config.simulation.substeps} RK4 sub-steps per "
          f"{config.simulation.control_period_s * 1e3:g} ms period, best of {REPEATS}")
    results = run()
    for label in ("actuators", "hps"):
        for kind, what in (("advance", "advance() only"), ("interface", "measurements + imu + log_row + advance"),
                           ("fast", "sensor_lists + log_vector + advance")):
            print(f"  {label:<9} {what:<40} {results[f'plant_us_per_step_{label}_{kind}']:7.1f} us/step  "
                  f"RTF {results[f'plant_rtf_{label}_{kind}']:7.0f}x")


if __name__ == "__main__":
    main()
