"""How long this machine's CPUs are held up by something no process inside it can outrank: a
cyclictest-like sleeper per CPU, at SCHED_FIFO 99, pinned, waking every millisecond on an absolute
deadline, that records how late each wake-up came.

Why it exists: real-time runs (``bench_graph.py --no-lockstep --rt-scheduling``) on this 2-core VM
miss deadlines in bursts while every node of the graph is under SCHED_FIFO and nothing ordinary can
preempt them. A wake-up later than a millisecond at priority 99, with nothing of ours running, is the
hypervisor (or the host) not running the virtual CPU; the machine's ``steal`` time counts the same
(``vehicle_dcc.ros.rt_sched.stolen_s``). The stalls' ends fall on a 100 ms grid of the monotonic clock,
which is what a CPU-bandwidth quota period of the host looks like (docs/realtime.md).

Run alone: ``.venv/bin/python tools/diagnostics/host_stalls.py [--seconds 20] [--threshold-ms 0.5] [--json FILE]
[--until-file PATH]``; it prints
per CPU the number of wake-ups later than the threshold, the stalls (a run of late wake-ups is one
stall), their longest, and the phase of their ends within 100 ms. Needs SCHED_FIFO (root or
CAP_SYS_NICE); without it the figures include ordinary scheduling delays, and it says so.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time


def sleeper(cpu: int, seconds: float, threshold_s: float, until_file: str = "") -> dict:
    """One CPU's measurement (run in a child process of its own); it ends early once ``until_file`` exists."""
    os.sched_setaffinity(0, {cpu})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(99))
        fifo = True
    except PermissionError:
        fifo = False
    period = 0.001
    late: list[tuple[float, float]] = []  # (wall time of the wake-up, lateness) [s]
    wakeups = 0
    deadline = time.monotonic()
    end = deadline + seconds
    while deadline < end:
        deadline += period
        time.sleep(max(0.0, deadline - time.monotonic()))  # clock_nanosleep on an absolute deadline (3.11)
        now = time.monotonic()
        wakeups += 1
        if now - deadline > threshold_s:
            late.append((now, now - deadline))
        if now - deadline > period:
            deadline = now  # after a stall: on from here, one stall is not a thousand late wake-ups
        if until_file and wakeups % 500 == 0 and os.path.exists(until_file):
            break
    stalls: list[tuple[float, float]] = []  # (end, length): late wake-ups closer than 2 periods are one stall
    for now, lateness in late:
        if stalls and now - stalls[-1][0] < 2 * period:
            stalls[-1] = (now, max(stalls[-1][1], lateness))
        else:
            stalls.append((now, lateness))
    return {"cpu": cpu, "fifo": fifo, "wakeups": wakeups, "late_wakeups": len(late),
            "stalls": [[round(t, 6), round(length * 1e3, 3)] for t, length in stalls]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--threshold-ms", type=float, default=0.5)
    parser.add_argument("--json", default="", help="also write every stall (end on time.monotonic(), length "
                        "in ms) per CPU to this file, to set them beside a traced run (tools/diagnostics/rt_trace.py)")
    parser.add_argument("--until-file", default="", help="stop before --seconds are over once this file exists")
    parser.add_argument("--cpu", type=int, default=None, help=argparse.SUPPRESS)  # the child's own CPU
    args = parser.parse_args(argv)
    if args.seconds <= 0 or args.threshold_ms <= 0:
        parser.error(f"--seconds {args.seconds} and --threshold-ms {args.threshold_ms}: both must be > 0")
    if args.cpu is not None:
        print(json.dumps(sleeper(args.cpu, args.seconds, args.threshold_ms * 1e-3, args.until_file)))
        return 0
    load = "/".join(f"{x:.2f}" for x in os.getloadavg())
    children = [subprocess.Popen([sys.executable, __file__, "--seconds", str(args.seconds), "--threshold-ms",
                                  str(args.threshold_ms), "--until-file", args.until_file, "--cpu", str(cpu)], stdout=subprocess.PIPE, text=True)
                for cpu in sorted(os.sched_getaffinity(0))]
    results = []
    for child in children:
        out, _ = child.communicate()
        r = json.loads(out)
        results.append(r)
        stalls = r["stalls"]
        longest = max((length for _, length in stalls), default=0.0)
        over_1ms = [s for s in stalls if s[1] >= 1.0]
        phases = sorted({int((t % 0.1) * 1e3) for t, length in over_1ms})
        print(f"cpu{r['cpu']}: {r['wakeups']} wake-ups in {r['wakeups'] * 1e-3:.0f} s at "
              f"{'SCHED_FIFO 99' if r['fifo'] else 'ordinary priority (FIFO refused)'}, "
              f"{r['late_wakeups']} later than {args.threshold_ms} ms, {len(stalls)} stalls ({len(over_1ms)} of "
              f">= 1 ms), longest {longest:.2f} ms; ends of the >= 1 ms stalls at these ms within 100 ms: {phases}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"threshold_ms": args.threshold_ms, "cpus": results}, f)
    print(f"load average at the start {load}, at the end {'/'.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
