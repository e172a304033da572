"""Compute a run's metrics (and plots) from its bag alone, without re-running anything.

The bag's /plant/state topic holds the plant's per-step record (log row and the commands it
applied) and its vehicle_dcc metadata the parameters and the scenario, so the rebuilt record is the
live run's record value for value and vehicle_dcc.sim.metrics gives identical numbers. A PATH is a bag
(directory or .mcap file) or a directory of bags as `compare --record DIR` writes it (DIR/hps,
DIR/mpid, DIR/dcc): each run is reported by itself. Several runs give the comparison figures of
`vehicle-dcc compare --plots`, written into the --plots directory and nowhere else.

The metrics are those of a live run (vehicle_dcc.sim.metrics, with its MetricContext built from
the bag's parameters and scenario), and the same engineering table as `compare` (road holding,
working space, hydraulic power, limit cycles) is printed on stderr (stdout is the JSON alone). The scenario (for the
speed the energy per km needs) is the bag's ``scenario_yaml``; an older bag that stored only a
built-in scenario's name uses that built-in's speed, and one that names none gives NaN energy per
km. Bags recorded before the hydraulic arrays were logged read them as NaN (plant_state), so their
power figures are NaN too.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..errors import BagError
from ..report.plots import FORMATS

NAME = "report"
HELP = "metrics and plots of a recorded run, from the bag alone"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("paths", nargs="+", type=Path, metavar="PATH",
                        help="bag directory, .mcap file, or a directory of bags (compare --record DIR); one or more")
    parser.add_argument("--json", metavar="FILE", help="write the metrics JSON here")
    parser.add_argument("--plots", metavar="DIR", help="write the figures into this directory")
    parser.add_argument("--format", choices=FORMATS, default="png", dest="fmt",
                        help="figure file format (default png)")


def scenario_from_metadata(metadata) -> object | None:
    """The recorded run's Scenario from a bag's metadata: its ``scenario_yaml``, else the built-in
    scenario it names; None when the bag describes none (then the speed is unknown)."""
    from ..errors import ConfigError  # noqa: PLC0415
    from ..model.scenarios import load_scenario, scenario_from_mapping  # noqa: PLC0415
    from ..params import load_yaml  # noqa: PLC0415
    from ..recording import scenario_name  # noqa: PLC0415

    metadata = metadata or {}
    text = metadata.get("scenario_yaml")
    if text:
        where = "the bag's scenario_yaml"
        try:
            return scenario_from_mapping(load_yaml(text, where=where), default_name=scenario_name(metadata),
                                         where=where)
        except ConfigError as err:
            raise BagError(f"{err}") from err
    name = scenario_name(metadata)
    if not name:
        return None
    try:
        return load_scenario(name)
    except ConfigError:
        return None  # a user's scenario file the bag only names: its speed is unknown here


def report_bag(path: Path) -> tuple[dict, object]:
    """(the run's JSON as `simulate --json` writes it, with engine "bag", the rebuilt RunRecord)."""
    from ..recording import record_from_bag, scenario_name  # noqa: PLC0415
    from ..sim.metrics import MetricContext, compute_metrics  # noqa: PLC0415

    record, config, metadata = record_from_bag(path)
    context = MetricContext.from_config(config, scenario_from_metadata(metadata))
    payload = {
        "controller": metadata.get("controller", ""),
        "scenario": scenario_name(metadata),
        "engine": "bag",
        "bag": str(path),
        "axles": config.axles,
        "sim_time_s": record.steps * record.control_period_s,
        "control_period_s": record.control_period_s,
        "steps": record.steps,
        "project_version_recorded": metadata.get("project_version", ""),
        "metrics": compute_metrics(record, context),
    }
    return payload, record


def run(args: argparse.Namespace) -> int:
    from ..recording import bag_runs  # noqa: PLC0415

    runs = [run for path in args.paths for run in bag_runs(path)]
    payloads, records = [], {}
    for path in runs:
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
    from .compare import format_engineering_table  # noqa: PLC0415

    # on stderr: stdout stays the JSON alone (scripts parse it)
    print(format_engineering_table(" + ".join(sorted({p["scenario"] or "?" for p in payloads})),
                                   {label: p["metrics"] for label, p in zip(records, payloads)}),
          file=sys.stderr)
    if args.plots:
        from ..report.plots import write_comparison_plots  # noqa: PLC0415
        from ._runner import output_directory  # noqa: PLC0415

        names = sorted({p["scenario"] for p in payloads if p["scenario"]})
        scenario = names[0] if len(names) == 1 else "+".join(names) if names else "run"
        for figure in write_comparison_plots(records, output_directory(args.plots, "--plots"), scenario,
                                             fmt=args.fmt):
            print(f"wrote {figure}")
    return 0
