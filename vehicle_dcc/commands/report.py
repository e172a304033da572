"""Compute a run's metrics (and plots) from its bag alone, without re-running anything.

The bag's /plant/state topic holds the plant's per-step record (log row and the commands it
applied) and its vehicle_dcc metadata the parameters, so the rebuilt record is the live run's
record value for value and vehicle_dcc.metrics gives identical numbers. Several bags (say one per
controller) give the comparison figures of `vehicle-dcc compare --plots`.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..errors import BagError

NAME = "report"
HELP = "metrics and plots of a recorded run, from the bag alone"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("paths", nargs="+", type=Path, metavar="PATH", help="bag directory or .mcap file (one or more)")
    parser.add_argument("--json", metavar="FILE", help="write the metrics JSON here")
    parser.add_argument("--plots", metavar="DIR", help="write the PNG figures into this directory")


def report_bag(path: Path) -> tuple[dict, object]:
    """(the run's JSON as `simulate --json` writes it, with engine "bag", the rebuilt RunRecord)."""
    from ..bag import record_from_bag  # noqa: PLC0415
    from ..metrics import compute_metrics  # noqa: PLC0415

    record, config, metadata = record_from_bag(path)
    payload = {
        "controller": metadata.get("controller", ""),
        "scenario": metadata.get("scenario", ""),
        "engine": "bag",
        "bag": str(path),
        "axles": config.axles,
        "sim_time_s": record.steps * record.control_period_s,
        "control_period_s": record.control_period_s,
        "steps": record.steps,
        "project_version_recorded": metadata.get("project_version", ""),
        "metrics": compute_metrics(record),
    }
    return payload, record


def run(args: argparse.Namespace) -> int:
    payloads, records = [], {}
    for path in args.paths:
        payload, record = report_bag(path)
        label = payload["controller"] or path.name
        if label in records:
            label = f"{label} ({path.name})"
        records[label] = record
        payloads.append(payload)
    out = payloads[0] if len(payloads) == 1 else {"runs": payloads}
    text = json.dumps(out, indent=2)
    if args.json:
        try:
            Path(args.json).write_text(text + "\n")
        except OSError as err:
            raise BagError(f"--json {args.json!r}: cannot write: {err.strerror}") from err
    print(text)
    if args.plots:
        from ..plots import write_comparison_plots  # noqa: PLC0415

        scenario = payloads[0]["scenario"] or "run"
        for figure in write_comparison_plots(records, args.plots, scenario):
            print(f"wrote {figure}")
    return 0
