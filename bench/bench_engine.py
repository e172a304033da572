"""In-process speed: the real-time factor of 20 s convex10 for DCC, M-PID and HPS (controllers included),
against the bare plant kernel measured in the same process and run.

Run alone: ``.venv/bin/python bench/bench_engine.py [--params FILE] [--repeat N] [--json FILE]``; best of N
(3) after a warm-up run of each, so numba's cached kernels are loaded before timing. Every figure is the
process's CPU time (``time.process_time``), which other work on the shared cores does not inflate the way
it does wall time; wall time is printed beside. Profiles: the built-in (realistic) plant, and the
ideal-actuator overlay (config/ideal_actuator.yaml, the plant the issue-4 figures were first taken on).

* ``kernel``: the plant's compiled integration kernel alone (``model.plant._advance``, one control period
  of RK4 sub-steps, called in a Python loop with zero currents).
* ``kernel_dcc_currents``: the same loop fed, step by step, the valve currents the DCC run commanded (taken
  from a DCC run made first). This is the physics the DCC run pays for. At zero current the valves stay
  shut, the truck barely moves, and the friction's smoothing (model.plant._smooth_sign) takes its cheap
  branches near rest and at saturation. The DCC moves the strokes through the range where it must call
  exp, so the zero-current kernel runs ~20 % faster than the physics of the run it is compared with.
* ``dcc`` / ``mpid`` / ``hps``: ``run_inproc`` from the built plant to the finished record and metrics.
* ``over_kernel``: the controller's rate over the zero-current kernel's rate, in this run. For the DCC,
  ``over_dcc_kernel`` is its rate over ``kernel_dcc_currents``. That is the share of the run that is not
  physics: sensors, laws, recorder, metrics. Issue 23 item 4 asks for DCC >= 0.75; both ratios are printed.

With ``--json`` the figures go to that file (``make bench`` writes docs/data/engine_bench.json).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import time
from pathlib import Path

import numpy as np

from vehicle_dcc.model import plant as plant_module
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import builtin_overlay, load_config
from vehicle_dcc.sim.engine import run_inproc

ROOT = Path(__file__).resolve().parents[1]
PROFILES = {"realistic": (), "ideal_actuator": ("ideal_actuator",)}
CONTROLLERS = ("dcc", "mpid", "hps")
TARGETS = {"dcc": 300.0, "mpid": 250.0, "hps": 350.0}   # x real time per core (issue 23 item 4)
DCC_OVER_KERNEL_TARGET = 0.75


def kernel_cpu_s(config, scenario, commanded: np.ndarray | None = None) -> float:
    """CPU seconds of the bare kernel over the scenario's steps (active plant): zero currents, or row k of
    ``commanded`` (steps x corners) [A] at step k."""
    plant = plant_module.Plant(config, scenario, suspension="active")
    state, currents = plant.state.copy(), plant.currents_a.copy()
    if commanded is None:
        commanded = np.zeros((plant.total_steps, plant.corners))
    commanded = np.ascontiguousarray(commanded, dtype=np.float64)
    rates, aux = np.zeros_like(plant._rates_buf), np.zeros_like(plant._aux)
    advance, args = plant_module._advance, (plant._prm, plant._geo, plant._tables, plant._ramps)
    period, h, substeps, rated = plant.control_period_s, plant.integration_step_s, plant.substeps, plant.rated_current_a
    start = time.process_time()
    for k in range(plant.total_steps):
        advance(state, commanded[k], rated, currents, *args, k * period, h, substeps, rates, aux)
    return time.process_time() - start


def _best(fn, repeat: int) -> tuple[float, float]:
    cpus, walls = [], []
    for _ in range(repeat):
        cpu0, wall0 = time.process_time(), time.perf_counter()
        fn()
        cpus.append(time.process_time() - cpu0)
        walls.append(time.perf_counter() - wall0)
    return min(cpus), min(walls)


def measure(profile: str, repeat: int, extra_params: list[str]) -> dict:
    config = load_config(*(builtin_overlay(name) for name in PROFILES[profile]), *extra_params)
    scenario = load_scenario("convex10")
    sim = scenario.duration_s
    kernel_cpu_s(config, scenario)                                  # warm-up: load the cached kernel
    dcc_currents = None
    for controller in CONTROLLERS:
        result = run_inproc(config, scenario, controller)
        if controller == "dcc":
            dcc_currents = result.record.signals["current_a"]
    out: dict = {"sim_time_s": sim}
    cpu, wall = _best(lambda: kernel_cpu_s(config, scenario), repeat)
    out["kernel"] = {"cpu_s": cpu, "rtf_cpu": sim / cpu, "rtf_wall": sim / wall}
    cpu, wall = _best(lambda: kernel_cpu_s(config, scenario, dcc_currents), repeat)
    out["kernel_dcc_currents"] = {"cpu_s": cpu, "rtf_cpu": sim / cpu, "rtf_wall": sim / wall}
    for controller in CONTROLLERS:
        cpu, wall = _best(lambda: run_inproc(config, scenario, controller), repeat)
        out[controller] = {"cpu_s": cpu, "rtf_cpu": sim / cpu, "rtf_wall": sim / wall,
                           "over_kernel": out["kernel"]["cpu_s"] / cpu}
    out["dcc"]["over_dcc_kernel"] = out["kernel_dcc_currents"]["cpu_s"] / out["dcc"]["cpu_s"]
    return out


def _commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--params", action="append", default=[], help="parameter overlay on each profile")
    parser.add_argument("--repeat", type=int, default=3, help="runs per figure, the best counts (default 3)")
    parser.add_argument("--profiles", default=",".join(PROFILES), help="comma-separated: " + ", ".join(PROFILES))
    parser.add_argument("--json", type=Path, default=None, help="write the figures to this JSON file")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error(f"--repeat {args.repeat}: must be >= 1")
    profiles = [p for p in args.profiles.split(",") if p]
    for p in profiles:
        if p not in PROFILES:
            parser.error(f"--profiles: unknown profile {p!r} (one of {', '.join(PROFILES)})")
    load_before = os.getloadavg()
    figures = {p: measure(p, args.repeat, args.params) for p in profiles}
    doc = {"benchmark": "bench/bench_engine.py", "scenario": "convex10", "commit": _commit(),
           "date": time.strftime("%Y-%m-%d %H:%M:%S"), "repeat": args.repeat, "params": args.params,
           "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                       "load_average_before": list(load_before), "load_average_after": list(os.getloadavg())},
           "targets": {"rtf_cpu": TARGETS, "dcc_over_kernel": DCC_OVER_KERNEL_TARGET}, "profiles": figures}
    print(f"in-process engine, convex10 20 s, CPU time of this process, best of {args.repeat} (commit {doc['commit']}, "
          f"load {'/'.join(f'{x:.2f}' for x in load_before)})")
    for profile, f in figures.items():
        k = f["kernel"]
        kd = f["kernel_dcc_currents"]
        print(f"  {profile:<15} kernel {k['rtf_cpu']:7.1f}x real time per core (wall {k['rtf_wall']:.1f}x); "
              f"fed the DCC run's currents {kd['rtf_cpu']:.1f}x")
        for controller in CONTROLLERS:
            c = f[controller]
            target = TARGETS[controller]
            mark = "met" if c["rtf_cpu"] >= target else "not met"

            def _of(ratio: float, what: str) -> str:
                return f"{ratio:.2f} of {what} ({'met' if ratio >= DCC_OVER_KERNEL_TARGET else 'not met'})"
            ratio = (f"; {_of(c['over_kernel'], 'the kernel')}, {_of(c['over_dcc_kernel'], 'the kernel on its currents')}"
                     f" (target {DCC_OVER_KERNEL_TARGET})"
                     if controller == "dcc" else f"; {c['over_kernel']:.2f} of the kernel")
            print(f"  {profile:<15} {controller:<6} {c['rtf_cpu']:7.1f}x real time per core (wall {c['rtf_wall']:.1f}x; "
                  f"target {target:.0f}x: {mark}){ratio}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(doc, indent=1) + "\n")
        print(f"  figures written to {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
