"""Inspect a bag or recover one a killed recorder left behind.

`info` prints topics, types, message counts and the run metadata. `recover` rewrites every
unfinished .mcap file (no summary: the recorder was killed) into a clean one from the records
that can still be read: in a bag directory the original is kept as <file>.mcap.truncated and
metadata.yaml is rewritten; a single file gets a <stem>.recovered.mcap next to it.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

NAME = "bag"
HELP = "bag info and crash recovery"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("action", choices=("info", "recover"), help="what to do")
    parser.add_argument("path", type=Path, help="bag directory or .mcap file")


def run(args: argparse.Namespace) -> int:
    from ..bag import BagReader, recover  # noqa: PLC0415

    if args.action == "recover":
        reports = recover(args.path)
        if not reports:
            print(f"{args.path}: every file is finished; nothing to recover")
        for r in reports:
            kept = f" (original kept as {r.kept_original})" if r.kept_original else ""
            print(f"recovered {r.messages} messages on {len(r.topics)} topics into {r.file}{kept}; "
                  f"reading stopped at: {r.stop_reason}")
        return 0
    reader = BagReader(args.path)
    print(f"bag {args.path}: {len(reader.files)} file(s), {reader.message_count} messages")
    for info in sorted(reader.topics.values(), key=lambda t: t.topic):
        print(f"  {info.topic:36s} {info.type_name:42s} {info.message_count:8d}")
    if reader.run_metadata:
        shown = {k: v for k, v in reader.run_metadata.items() if k != "parameters_yaml"}
        print("run metadata: " + json.dumps(shown))
    return 0
