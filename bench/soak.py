"""Benchmark (soak): a long lockstep graph run at full rate with recording, sampling every process's resident memory.

Runs ``run_ros`` (DCC by default, unpaved30 stretched to --duration simulated seconds, recording into
a bag) in a background thread while the main thread samples the RSS of every process of the run
(psutil: the orchestrator itself and each node process it started) every --sample-s seconds of wall
time. Prints, per process: RSS at the start of the steady phase, at the end, the maximum, and the
least-squares trend in MB per simulated hour over the steady phase (after --warmup-fraction of the
run, which excludes imports, numba compilation and DDS discovery).

No process should grow: the plant writes its run record (one log row and the applied commands per
step, about 830 bytes) to disk in 1 s blocks instead of keeping it, the logger streams into its bag,
and the corners keep only the current step. The plant's trend is also printed in bytes per control
step, to compare with the size of a record row (the plant held the whole record in memory before).

    .venv/bin/python bench/soak.py                      # 30 min simulated (takes 10-30 min wall)
    .venv/bin/python bench/soak.py --duration 120 --json out/soak.json
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import psutil

from vehicle_dcc.params import load_config
from vehicle_dcc.model.scenarios import load_scenario

MB = 1024.0 * 1024.0


def process_label(proc: psutil.Process) -> str | None:
    """The ROS node name from ``-r __node:=NAME`` on a node's command line, None for other processes."""
    try:
        cmd = proc.cmdline()
    except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
        return None
    for arg in cmd:
        if arg.startswith("__node:="):
            return arg.split(":=", 1)[1]
    return None


def sample(me: psutil.Process) -> dict[str, float]:
    """RSS in MB of the orchestrator and of every node process below it."""
    out = {"orchestrator": me.memory_info().rss / MB}
    for child in me.children(recursive=True):
        label = process_label(child)
        if label is None:
            continue
        try:
            out[label] = child.memory_info().rss / MB
        except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
            continue
    return out


def trend_mb_per_hour(times_s: np.ndarray, values_mb: np.ndarray) -> float:
    if len(times_s) < 3 or np.ptp(times_s) <= 0.0:
        return float("nan")
    slope = np.polyfit(times_s, values_mb, 1)[0]
    return float(slope * 3600.0)


def summarize(samples: list[dict], warmup_fraction: float, duration_s: float) -> dict[str, dict]:
    """Per process: steady-phase start/end/max RSS and trends per simulated and per wall hour."""
    steady_from = warmup_fraction * duration_s
    steady = [s for s in samples if s["sim_s"] >= steady_from]
    names = sorted({n for s in samples for n in s["rss_mb"]})
    out = {}
    for name in names:
        rows = [(s["sim_s"], s["wall_s"], s["rss_mb"][name]) for s in steady if name in s["rss_mb"]]
        every = [s["rss_mb"][name] for s in samples if name in s["rss_mb"]]
        if not rows:
            continue
        sim, wall, rss = (np.array(c) for c in zip(*rows))
        out[name] = {"start_mb": float(rss[0]), "end_mb": float(rss[-1]), "max_mb": float(max(every)),
                     "samples": len(rows), "trend_mb_per_sim_hour": trend_mb_per_hour(sim, rss),
                     "trend_mb_per_wall_hour": trend_mb_per_hour(wall, rss)}
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=1800.0, help="simulated seconds (default 1800)")
    parser.add_argument("--scenario", default="unpaved30", help="scenario stretched to --duration")
    parser.add_argument("--controller", default="dcc", choices=("dcc", "mpid", "hps"))
    parser.add_argument("--sample-s", type=float, default=5.0, help="wall seconds between RSS samples")
    parser.add_argument("--warmup-fraction", type=float, default=0.1,
                        help="fraction of the simulated run excluded from the trend (default 0.1)")
    parser.add_argument("--run-dir", type=Path, default=None, help="run folder (default: a new temporary one)")
    parser.add_argument("--no-record", action="store_true", help="run without the logger")
    parser.add_argument("--json", type=Path, default=None, help="write samples and summary here")
    args = parser.parse_args(argv)

    from vehicle_dcc.ros.orchestrate import run_ros  # noqa: PLC0415

    config = load_config()
    scenario = replace(load_scenario(args.scenario), duration_s=args.duration)
    run_dir = args.run_dir or Path(tempfile.mkdtemp(prefix="vehicle_dcc_soak_"))
    run_dir.mkdir(parents=True, exist_ok=True)
    record = None if args.no_record else run_dir / "bag"
    progress = {"sim_s": 0.0}
    outcome: dict = {}

    def on_progress(sim_s: float, total_s: float, wall_s: float) -> None:
        progress["sim_s"] = sim_s

    def run() -> None:
        try:
            outcome["result"] = run_ros(config, scenario, args.controller, record=record, run_dir=run_dir / "run",
                                        progress=on_progress)
        except BaseException as err:  # noqa: BLE001 - reported by the main thread
            outcome["error"] = err

    me = psutil.Process()
    worker = threading.Thread(target=run, name="soak-run", daemon=True)
    started = time.monotonic()
    worker.start()
    samples: list[dict] = []
    next_print = started
    while worker.is_alive():
        worker.join(timeout=args.sample_s)
        now = time.monotonic()
        rss = sample(me)
        samples.append({"wall_s": now - started, "sim_s": progress["sim_s"], "rss_mb": rss})
        if now >= next_print:
            total = sum(rss.values())
            print(f"soak: {progress['sim_s']:7.0f} / {args.duration:.0f} s simulated, wall {now - started:6.0f} s, "
                  f"{len(rss)} processes, total RSS {total:7.1f} MB", file=sys.stderr, flush=True)
            next_print = now + 60.0
    wall = time.monotonic() - started
    if "error" in outcome:
        print(f"soak: the run failed: {outcome['error']}", file=sys.stderr)
        return 1
    result = outcome["result"]
    summary = summarize(samples, args.warmup_fraction, args.duration)
    steps = result.steps
    plant = summary.get("plant_sim", {})
    plant_bytes_per_step = (plant.get("trend_mb_per_sim_hour", float("nan")) * MB
                            / (3600.0 / config.simulation.control_period_s))
    bag_stats = {}
    stats_file = run_dir / "run" / "logger_stats.json"
    if stats_file.exists():
        stats = json.loads(stats_file.read_text())
        bag_stats = {"received": sum(s["received"] for s in stats.values()),
                     "written": sum(s["written"] for s in stats.values()),
                     "failed": sum(s["failed"] for s in stats.values())}
    print(f"soak: {args.controller} {args.scenario} {args.duration:.0f} s simulated ({steps} steps, "
          f"completed={result.extra['completed']}) in {wall:.0f} s wall ({args.duration / wall:.2f}x real time), "
          f"{len(samples)} RSS samples every {args.sample_s:g} s; faults: {result.extra['faults'] or 'none'}")
    if bag_stats:
        print(f"recording: {bag_stats['written']} of {bag_stats['received']} received messages written, "
              f"{bag_stats['failed']} failed")
    print(f"{'process':28s} {'start MB':>9s} {'end MB':>9s} {'max MB':>9s} {'MB/sim h':>9s} {'MB/wall h':>10s}")
    for name, s in summary.items():
        print(f"{name:28s} {s['start_mb']:9.1f} {s['end_mb']:9.1f} {s['max_mb']:9.1f} "
              f"{s['trend_mb_per_sim_hour']:9.2f} {s['trend_mb_per_wall_hour']:10.2f}")
    print(f"plant_sim growth per control step: {plant_bytes_per_step:.1f} bytes (a run-record row is about 830 bytes; "
          "the record goes to disk in 1 s blocks)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({
            "controller": args.controller, "scenario": args.scenario, "duration_s": args.duration, "steps": steps,
            "wall_s": wall, "completed": result.extra["completed"], "faults": result.extra["faults"],
            "recording": bag_stats, "summary": summary, "plant_bytes_per_step": plant_bytes_per_step,
            "samples": samples}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
