"""Print the ROS 2 graph's speed: lockstep real-time factor of 20 s convex10 (DCC and M-PID, every
corner its own process), with and without recording, and the real-time mode's sensor-to-command
latency and deadline misses.

For every lockstep run it prints the steady-state real-time factor (step 1 to the end, what the
per-step path costs), the whole-run factor (the plant's run from its start, graph wait and step 0
included) and the start-up time apart (the plant's graph wait and its step 0, which is re-sent until
every controller answered), the CPU per simulated step of every process over the steady part, and
the load average: the machine is shared, so every figure says how busy it was.

Run alone: ``.venv/bin/python bench/bench_graph.py [--duration S] [--params FILE] [--controllers dcc,mpid]
[--record] [--realtime-duration S] [--rt-scheduling] [--busy-loops N]``. Six axles: ``--params config/vehicle_dcc_6axle.yaml``.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

from vehicle_dcc.ros.orchestrate import run_ros
from vehicle_dcc.params import load_config
from vehicle_dcc.model.scenarios import load_scenario


def _load() -> str:
    """The 1/5/15-minute load average."""
    return "/".join(f"{x:.2f}" for x in os.getloadavg())


def _kind(name: str) -> str:
    return "corner" if name.startswith("corner_controller") else name


def cpu_line(cpu_per_step: dict[str, float]) -> str:
    """CPU per step by process kind [ms]: the plant, each corner (mean and max of them), the rest."""
    kinds: dict[str, list[float]] = defaultdict(list)
    for name, seconds in cpu_per_step.items():
        kinds[_kind(name)].append(seconds * 1e3)
    parts = []
    for kind, values in sorted(kinds.items()):
        if len(values) > 1:
            parts.append(f"{kind} x{len(values)} mean {sum(values) / len(values):.3f} max {max(values):.3f}")
        else:
            parts.append(f"{kind} {values[0]:.3f}")
    total = sum(sum(v) for v in kinds.values())
    return f"CPU per step [ms]: {', '.join(parts)}; all {total:.2f}"


def lockstep_line(controller: str, result, *, recorded: bool) -> str:
    phases = result.extra.get("phases", {})
    period = result.control_period_s
    steady = phases.get("steady_steps", 0) * period / phases["steady_wall_s"] if phases.get("steady_wall_s") else 0.0
    startup = phases.get("graph_wait_s", 0.0) + phases.get("first_step_s", 0.0)
    return (f"ros lockstep {controller:4s}{' rec' if recorded else '    '} {result.axles} axles convex10 "
            f"{result.sim_time_s:.0f} s: steady {steady:.2f}x real time "
            f"({phases.get('steady_steps', 0) / phases['steady_wall_s'] if phases.get('steady_wall_s') else 0:.0f} "
            f"steps/s), whole run {result.real_time_factor:.2f}x (plant wall {result.wall_time_s:.2f} s; "
            f"start-up {startup:.2f} s = graph wait {phases.get('graph_wait_s', float('nan')):.2f} s + step 0 "
            f"{phases.get('first_step_s', float('nan')):.2f} s; all processes from launch "
            f"{result.extra.get('orchestrated_wall_s', float('nan')):.2f} s), faults {len(result.extra['faults'])}, "
            f"load average {_load()}\n    {cpu_line(phases.get('cpu_per_step_s', {}))}")


def realtime_line(controller: str, result) -> str:
    rt = result.extra["realtime"]
    lat = {k: f"{v * 1e3:.2f}" for k, v in rt["latency_s"].items()}
    own = {k: f"{v * 1e3:.2f}" for k, v in (rt.get("latency_from_own_sample_s") or {}).items()}
    # The own-sample figure first: it counts the corner's whole work for its sample (docs/realtime.md)
    first, first_name = (own, "from each corner's own sample") if own else (lat, "from the end of the plant's sending")
    own_text = f" (from the end of the plant's sending: p50 {lat['p50']} p99 {lat['p99']})" if own else ""
    steps = max(result.steps - 1, 1)
    sched = result.extra.get("scheduling")
    stolen = rt.get("stolen_s")
    return (f"ros realtime {controller:4s} {result.axles} axles convex10 {result.sim_time_s:.0f} s: {result.steps} "
            f"steps, deadline misses {rt['deadline_misses']} ({100.0 * rt['deadline_misses'] / steps:.2f} %: plant "
            f"late {rt['late_steps']} (not sent: {rt.get('skipped_steps', 0)}), answers missing "
            f"{rt['missed_answer_steps']}), late answers "
            f"{rt['late_answers']}, sensor-to-command latency {first_name} [ms] p50 {first['p50']} p90 "
            f"{first['p90']} p99 {first['p99']} max {first['p100']}{own_text}{_late_references(rt)}, scheduling {sched['summary'] if sched else 'default'}"
            f"{_before_clock(sched, rt)}, CPU time stolen by the hypervisor during the run "
            f"{'n/a' if stolen is None else f'{stolen * 1e3:.0f} ms'}, load average {_load()}"
            f"\n    {_after_first_second(rt, result)}")


def _late_references(rt: dict) -> str:
    """M-PID: steps a servo corner answered in time with a held reference, its own being late (not misses)."""
    late = rt.get("late_references")
    if not late:
        return ""
    return (f", late references applied {late['total']} (in {len(late['steps'])} steps"
            f"{'' if late['complete'] else '; a corner left no stats'})")


def _before_clock(sched: dict | None, rt: dict) -> str:
    """Whether every node was under its scheduling before the plant's clock started (the step-0 handshake)."""
    if not sched or not sched.get("nodes"):
        return ""
    start = rt.get("clock_start_monotonic_s")
    times = [r.get("applied_monotonic_s") for r in sched["nodes"].values() if r.get("applied")]
    if start is None or not times or any(t is None for t in times):
        return ""
    late = sum(t > start for t in times)
    return (" (every node before the clock started)" if not late
            else f" ({late} nodes only after the clock started)")


def _after_first_second(rt: dict, result) -> str:
    """Misses after the first simulated second (before the step-0 handshake, the start-up misses fell there),
    and where the misses fell, per second of the run."""
    per_second = rt.get("misses_per_second") or []
    steps_per_second = round(1.0 / result.control_period_s)
    later_steps = max(result.steps - steps_per_second, 1)
    later = sum(per_second[1:])
    return (f"after the first second: {later} misses in {later_steps} steps ({100.0 * later / later_steps:.2f} %); "
            f"misses per second of the run: {per_second}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds of convex10 [s]")
    parser.add_argument("--params", action="append", default=[], help="parameter overlay files")
    parser.add_argument("--controllers", default="dcc,mpid", help="comma-separated controllers to run")
    parser.add_argument("--record", action="store_true", help="also run each controller with the logger recording")
    parser.add_argument("--realtime-duration", type=float, default=None,
                        help="simulated seconds of the real-time runs (default --duration; 0 skips them)")
    parser.add_argument("--no-lockstep", action="store_true", help="only the real-time runs")
    parser.add_argument("--rt-scheduling", action="store_true",
                        help="real-time runs with SCHED_FIFO priorities and CPU affinity (run_ros rt_scheduling)")
    parser.add_argument("--busy-loops", type=int, default=0,
                        help="ordinary processes spinning beside each real-time run (issue 12 measures with one)")
    args = parser.parse_args(argv)
    config = load_config(*args.params)
    controllers = [c for c in args.controllers.split(",") if c]
    scenario = replace(load_scenario("convex10"), duration_s=args.duration)
    for controller in controllers if not args.no_lockstep else ():
        for recorded in (False, True) if args.record else (False,):
            with tempfile.TemporaryDirectory() as run_dir:
                bag = Path(run_dir) / "bag" if recorded else None
                result = run_ros(config, scenario, controller, run_dir=run_dir, record=bag)
                if recorded and not result.extra["recording"]["complete"]:
                    print(f"   recording incomplete: {result.extra['recording']}")
            print(lockstep_line(controller, result, recorded=recorded), flush=True)
    rt_duration = args.duration if args.realtime_duration is None else args.realtime_duration
    if rt_duration > 0.0:
        rt_scenario = replace(scenario, duration_s=rt_duration)
        for controller in controllers:
            busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.busy_loops)]
            try:
                with tempfile.TemporaryDirectory() as run_dir:
                    result = run_ros(config, rt_scenario, controller, run_dir=run_dir, timing="realtime",
                                     **({"rt_scheduling": True} if args.rt_scheduling else {}))
            finally:
                for p in busy:
                    p.kill()
                    p.wait()
            print(realtime_line(controller, result) + (f" ({args.busy_loops} busy loops beside)" if busy else ""),
                  flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
