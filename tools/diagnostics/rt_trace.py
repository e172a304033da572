"""Why each deadline of a real-time run was missed: one traced run, then one line per miss.

It runs one real-time graph (``--rt-scheduling`` as bench_graph.py, busy loops beside) with the nodes'
timing trace on (vehicle_dcc.ros.nodes.trace: every node notes its control-path events on
``time.monotonic()``), optionally with tools/diagnostics/host_stalls.py's FIFO-99 sleepers beside it, and then says
for every missed step k (deadline D_k = the clock's start + k periods):

- whether the plant sent it at all ("not sent": its whole period was over before it began) and how long
  after the step's begin its samples were out;
- which corners' answers were not in by D_k, and for each when it woke for the step's samples, whether
  it then waited for its stroke reference (servo mode: the reference tagged k - 1), when that reference
  came, and when the M-PID node had the IMU sample of k - 1 and sent its references;
- which garbage collections of 0.2 ms or more (any traced node) overlap that window;
- whether a whole-CPU stall (>= 1 ms) the probe saw overlaps the step's period or the one before it
  (a stall there delays the step's begin).

and a count of the misses by cause, with and without a stall overlapping.

Run alone: ``.venv/bin/python tools/diagnostics/rt_trace.py --controller mpid --duration 20 [--params FILE]
[--busy-loops 1] [--probe] [--out DIR] [--json FILE]``; ``--analyse DIR`` reads a kept run again.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from bisect import bisect_left
from collections import Counter, defaultdict
from dataclasses import replace
from pathlib import Path

from vehicle_dcc.ros.nodes.trace import TRACE_ENV

HERE = Path(__file__).resolve().parent


def _events(path: Path) -> list[list]:
    return [json.loads(line) for line in path.read_text().splitlines() if line]


def run(args, out: Path) -> None:
    from vehicle_dcc.model.scenarios import load_scenario  # noqa: PLC0415
    from vehicle_dcc.params import load_config  # noqa: PLC0415
    from vehicle_dcc.ros.orchestrate import run_ros  # noqa: PLC0415

    config = load_config(*args.params)
    scenario = replace(load_scenario("convex10"), duration_s=args.duration)
    os.environ[TRACE_ENV] = str(out / "trace")
    stop = out / "probe.stop"
    probe = subprocess.Popen([sys.executable, str(HERE / "host_stalls.py"), "--seconds", str(args.duration + 300),
                              "--json", str(out / "stalls.json"), "--until-file", str(stop)],
                             stdout=subprocess.PIPE, text=True) if args.probe else None
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.busy_loops)]
    try:
        result = run_ros(config, scenario, args.controller, run_dir=out / "run", timing="realtime",
                         rt_scheduling=True)
    finally:
        for p in busy:
            p.kill()
            p.wait()
        if probe is not None:
            stop.touch()
            print(probe.communicate()[0], end="")
    rt = result.extra["realtime"]
    (out / "realtime.json").write_text(json.dumps({**rt, "axles": result.axles, "steps": result.steps,
                                                  "control_period_s": result.control_period_s,
                                                  "controller": args.controller}))


def analyse(out: Path) -> dict:
    rt = json.loads((out / "realtime.json").read_text())
    period = rt["control_period_s"]
    clock = rt["clock_start_monotonic_s"]
    trace_dir = out / "trace"
    plant = _events(trace_dir / "trace_plant_sim.json")
    begins, sent, answers = {}, {}, defaultdict(dict)  # step -> t; step -> corner index -> first arrival
    for e in plant:
        t, kind = e[0], e[1]
        if kind == "begin":
            begins[e[2]] = t
        elif kind == "sent":
            sent[e[2]] = t
        elif kind == "ans":
            answers[e[3]].setdefault(e[2], t)
    collections = []  # (start, stop, node, generation) of every garbage collection a traced node made
    for path in sorted(trace_dir.glob("trace_*.json")):
        started = None
        for e in _events(path):
            if e[1] == "gc":
                if e[2] == "start":
                    started = e[0]
                elif started is not None:
                    collections.append((started, e[0], path.stem[len("trace_"):], e[3]))
                    started = None
    corners = {}
    for path in sorted(trace_dir.glob("trace_corner_controller_*.json")):
        c = path.stem[len("trace_corner_controller_"):]
        wakes, answered, refwait, refs = [], {}, {}, {}
        for e in _events(path):
            t, kind = e[0], e[1]
            if kind == "wake":
                wakes.append(t)
            elif kind == "answer":
                answered.setdefault(e[2], t)
            elif kind == "refwait":
                refwait.setdefault(e[2], t)
            elif kind == "ref":
                refs.setdefault(e[2], t)
        corners[c] = (wakes, answered, refwait, refs)
    order = _corner_order(rt["axles"])
    mpid_imu, mpid_sent = {}, {}
    mpid_path = trace_dir / "trace_mpid_controller.json"
    if mpid_path.exists():
        for e in _events(mpid_path):
            (mpid_imu if e[1] == "imu" else mpid_sent).setdefault(e[2], e[0])
    stalls = []
    if (out / "stalls.json").exists():
        for cpu in json.loads((out / "stalls.json").read_text())["cpus"]:
            stalls += [(end - ms * 1e-3, end, cpu["cpu"], ms) for end, ms in cpu["stalls"] if ms >= 1.0]
    stalls.sort()
    misses = []
    for k in rt["missed_steps"]:
        begin, deadline = clock + (k - 1) * period, clock + k * period
        overlap = [s for s in stalls if s[0] < deadline and s[1] > begin - period]  # this step or the one before
        entry = {"step": k, "stall": [f"cpu{s[2]} {s[3]:.1f} ms ending {1e3 * (s[1] - begin):+.1f} ms" for s in overlap]}
        gcs = [g for g in collections if g[0] < deadline and g[1] > begin - period and g[1] - g[0] >= 2e-4]
        if gcs:
            entry["gc"] = [f"{g[2]} gen{g[3]} {1e3 * (g[1] - g[0]):.2f} ms ending {1e3 * (g[1] - begin):+.1f} ms"
                           for g in gcs]
        if k not in sent:
            entry["cause"] = "not sent"
            entry["began_ms"] = 1e3 * (begins.get(k, float("nan")) - begin)
            misses.append(entry)
            continue
        entry["sent_ms"] = 1e3 * (sent[k] - begin)
        late = []
        for i, c in enumerate(order):
            arrival = answers.get(k, {}).get(i)
            if arrival is not None and arrival <= deadline:
                continue
            wakes, answered, refwait, refs = corners.get(c, ([], {}, {}, {}))
            j = bisect_left(wakes, sent[k] - 0.002)
            wake = wakes[j] if j < len(wakes) else None
            item = {"corner": c, "answer_ms": None if arrival is None else 1e3 * (arrival - begin),
                    "corner_answered_ms": 1e3 * (answered[k] - begin) if k in answered else None,
                    "woke_ms": None if wake is None else 1e3 * (wake - begin)}
            if k in refwait:
                item["waited_for_reference_ms"] = 1e3 * (refwait[k] - begin)
                item["reference_arrived_ms"] = 1e3 * (refs[k - 1] - begin) if k - 1 in refs else None
                item["mpid_imu_ms"] = 1e3 * (mpid_imu[k - 1] - begin) if k - 1 in mpid_imu else None
                item["mpid_sent_ms"] = 1e3 * (mpid_sent[k - 1] - begin) if k - 1 in mpid_sent else None
            late.append(item)
        entry["late"] = late
        if any("waited_for_reference_ms" in item for item in late):
            entry["cause"] = "reference late"
        elif entry["sent_ms"] > 0.5 * 1e3 * period:
            entry["cause"] = "samples late"
        elif any(item["woke_ms"] is not None and item["woke_ms"] > entry["sent_ms"] + 1.0 for item in late):
            entry["cause"] = "corner woke late"
        else:
            entry["cause"] = "corner answered late"
        misses.append(entry)
    # How many of all steps a stall overlaps the same way: what a miss's overlap would be by chance alone.
    overlapped = sum(any(a < clock + k * period and b > clock + (k - 2) * period for a, b, _, _ in stalls)
                     for k in range(1, rt["steps"]))
    causes = Counter(m["cause"] for m in misses)
    with_stall = Counter(m["cause"] for m in misses if m["stall"])
    summary = {"steps": rt["steps"], "misses": len(misses), "by_cause": dict(causes),
               "by_cause_with_stall": dict(with_stall), "with_stall": sum(with_stall.values()),
               "without_stall": len(misses) - sum(with_stall.values()),
               "without_stall_with_gc": sum(1 for m in misses if not m["stall"] and m.get("gc")),
               "collections_over_1ms": sum(1 for g in collections if g[1] - g[0] >= 1e-3),
               "without_stall_percent": 100.0 * (len(misses) - sum(with_stall.values())) / max(rt["steps"] - 1, 1),
               "stalls_seen": len(stalls),
               "steps_with_stall_percent": 100.0 * overlapped / max(rt["steps"] - 1, 1), "stolen_s": rt.get("stolen_s"),
               "late_references": (rt.get("late_references") or {}).get("total")}
    return {"summary": summary, "misses": misses}


def _corner_order(axles: int) -> list[str]:
    from vehicle_dcc.corners import corner_ids  # noqa: PLC0415
    return list(corner_ids(axles))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--controller", default="mpid")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--params", action="append", default=[])
    parser.add_argument("--busy-loops", type=int, default=1)
    parser.add_argument("--probe", action="store_true", help="tools/diagnostics/host_stalls.py beside the run")
    parser.add_argument("--out", default="", help="keep the run, the traces and the stalls here")
    parser.add_argument("--analyse", default="", help="only analyse a kept --out directory")
    parser.add_argument("--json", default="", help="write the analysis here")
    args = parser.parse_args(argv)
    if args.analyse:
        out = Path(args.analyse)
    else:
        out = Path(args.out or tempfile.mkdtemp(prefix="rt_trace_"))
        out.mkdir(parents=True, exist_ok=True)
        print(f"load average before {'/'.join(f'{x:.2f}' for x in os.getloadavg())}")
        run(args, out)
    report = analyse(out)
    for m in report["misses"]:
        print(json.dumps(m))
    print(json.dumps(report["summary"]))
    print(f"load average {'/'.join(f'{x:.2f}' for x in os.getloadavg())}; kept in {out}")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
