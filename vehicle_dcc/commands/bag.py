"""Inspect a bag or recover one a killed recorder left behind.

`info` prints, as `ros2 bag info` does, the files, size, duration, start and end, the message count
and per topic its type, count and rate, then the run metadata; a directory of runs (`compare --record
DIR`: DIR/hps, DIR/mpid, DIR/dcc) gets one such block per run. `recover` rewrites every unfinished
.mcap file (no summary: the recorder was killed) into a clean one from the records that can still be
read: in a bag directory the original is kept as <file>.mcap.truncated and metadata.yaml is
rewritten; a single file gets a <stem>.recovered.mcap next to it.
"""
from __future__ import annotations

import argparse
import json
from datetime import datetime, timezone
from pathlib import Path

NAME = "bag"
HELP = "bag info and crash recovery"
# Log times before this are a simulated clock that started at 0 (the logger stamps simulated time:
# receive_time:=clock or use_sim_time), not a date: 2001-09-09, 1e9 s after the epoch.
SIMULATED_CLOCK_LIMIT_NS = 10**18


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("action", choices=("info", "recover"), help="what to do")
    parser.add_argument("path", type=Path, help="bag directory, .mcap file, or a directory of bags (compare --record)")


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    raise AssertionError("unreachable")


def _time(ns: int | None) -> str:
    if ns is None:
        return "-"
    seconds = ns / 1e9
    if ns < SIMULATED_CLOCK_LIMIT_NS:
        return f"{seconds:.3f} s (simulated time)"
    stamp = datetime.fromtimestamp(seconds, tz=timezone.utc).strftime("%Y-%m-%d %H:%M:%S.%f")[:-3]
    return f"{stamp} UTC ({seconds:.3f})"


def format_info(info) -> str:
    """One bag's `bag info` block."""
    meta = info.run_metadata
    lines = [f"Bag:               {info.path}",
             f"Files:             {', '.join(f.name for f in info.files)}",
             f"Bag size:          {_size(info.size_bytes)}",
             "Storage id:        mcap",
             f"Duration:          {info.duration_s:.3f} s",
             f"Start:             {_time(info.start_ns)}",
             f"End:               {_time(info.end_ns)}",
             f"Messages:          {info.message_count}"]
    if meta.get("created_unix_ns", "").isdigit():
        lines.append(f"Recorded:          {_time(int(meta['created_unix_ns']))}")
    width = max([len(t.topic) for t in info.topics] + [5])
    type_width = max([len(t.type_name) for t in info.topics] + [4])
    lines.append(f"Topic information: {'topic':<{width}}  {'type':<{type_width}}  {'count':>8}  {'rate [Hz]':>9}")
    for t in info.topics:
        rate = info.rate_hz(t)
        lines.append(f"                   {t.topic:<{width}}  {t.type_name:<{type_width}}  {t.message_count:>8d}  "
                     f"{'-' if rate is None else f'{rate:.2f}':>9}")
    if meta:
        shown = {k: v for k, v in meta.items() if k not in ("parameters_yaml", "scenario_yaml")}
        if "scenario_yaml" in meta:
            shown["scenario_yaml"] = f"({len(meta['scenario_yaml'].splitlines())} lines)"
        lines.append("Run metadata:      " + json.dumps(shown))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from ..recording import bag_info, bag_runs, recover  # noqa: PLC0415

    if args.action == "recover":
        reports = recover(args.path)
        if not reports:
            print(f"{args.path}: every file is finished; nothing to recover")
        for r in reports:
            kept = f" (original kept as {r.kept_original})" if r.kept_original else ""
            print(f"recovered {r.messages} messages on {len(r.topics)} topics into {r.file}{kept}; "
                  f"reading stopped at: {r.stop_reason}")
        return 0
    runs = bag_runs(args.path)
    if len(runs) > 1:
        print(f"{args.path}: {len(runs)} recordings ({', '.join(p.name for p in runs)})\n")
    print("\n\n".join(format_info(bag_info(p)) for p in runs))
    return 0
