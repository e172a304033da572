"""Run a study (parameter grid, Monte Carlo draws, road families) on Dask into a Parquet table, or report one.

    vehicle-dcc study SPEC.yaml --out RESULTS.parquet [--workers N | --scheduler tcp://HOST:PORT] [--runs-per-task N]
    vehicle-dcc study report RESULTS.parquet [--plots DIR] [--metric NAME] [--axis NAME]

The spec format is docs/study-spec.md (examples in config/studies/). The spec is checked in full before
anything starts: an unknown parameter path, a bad distribution or an empty axis is one error line.
The table holds one row per run: every input, every metric, the project version and the run's key (a
hash of the resolved configuration, scenario and controller). Rerunning the same command skips the
runs the table already holds; Ctrl-C leaves the table holding every finished run.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from ..errors import ConfigError
from ._executor import add_executor_arguments, check_executor_arguments, executor_for

NAME = "study"
HELP = "run a study spec (grid, Monte Carlo, road families) on Dask into a Parquet table; 'study report TABLE'"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("spec", metavar="SPEC.yaml",
                        help="the study spec to run (docs/study-spec.md), or the word 'report' followed by a table")
    parser.add_argument("table", nargs="?", metavar="RESULTS.parquet", help="report: the study table to report on")
    run = parser.add_argument_group("running a study")
    run.add_argument("--out", metavar="RESULTS.parquet",
                     help="the results table (Parquet); an existing one is resumed: runs it holds are skipped")
    add_executor_arguments(run)
    run.add_argument("--runs-per-task", type=int, metavar="N",
                     help="runs carried out one after the other in one Dask task (default: chosen as the study "
                          "runs, about 1 s of work per task while every worker still gets several tasks of what "
                          "is left; 1 per task for a small study; docs/studies.md)")
    run.add_argument("--batch-rows", type=int, default=100, metavar="N",
                     help="rows per batch written to the table while the study runs (default 100; a batch is "
                          "also written every 10 s)")
    run.add_argument("--progress-interval", type=float, default=10.0, metavar="S",
                     help="seconds between progress lines when stderr is not a terminal (default 10; 0 = a line "
                          "per finished run, written after its row is on disk)")
    run.add_argument("--dry-run", action="store_true", help="check the spec and print the number of runs; run nothing")
    rep = parser.add_argument_group("study report")
    rep.add_argument("--plots", metavar="DIR", help="report: write the figures (PNG) into this directory")
    rep.add_argument("--metric", default="body_accel_wk_rms", metavar="NAME",
                     help="report: the metric whose distribution over --axis is drawn (a metric name, e.g. "
                          "body_accel_wk_rms, or NAME/hps for its ratio to HPS; default body_accel_wk_rms)")
    rep.add_argument("--axis", metavar="NAME",
                     help="report: the parameter axis for that figure (e.g. tolerances.bulk_modulus_factor; "
                          "default: the table's first parameter axis)")


def _check_out(path: str) -> Path:
    if not str(path).strip():
        raise ConfigError(f"--out {path!r}: an empty path")
    target = Path(path)
    if target.is_dir():
        raise ConfigError(f"--out {path!r}: is a directory, expected a table file name (RESULTS.parquet)")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise ConfigError(f"--out {path!r}: its directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise ConfigError(f"--out {path!r}: cannot write in {str(parent)!r}")
    return target


def run(args: argparse.Namespace) -> int:
    if args.spec == "report":
        return _report(args)
    for flag, value in (("--plots", args.plots), ("--axis", args.axis)):
        if value is not None:
            raise ConfigError(f"{flag} {value!r}: a report option; use 'vehicle-dcc study report TABLE {flag} ...'")
    if args.table is not None:
        raise ConfigError(f"{args.table!r}: one spec per study (to report on a table: vehicle-dcc study report TABLE)")
    if args.batch_rows < 1:
        raise ConfigError(f"--batch-rows {args.batch_rows}: must be >= 1")
    if not (math.isfinite(args.progress_interval) and args.progress_interval >= 0.0):
        raise ConfigError(f"--progress-interval {args.progress_interval}: seconds >= 0")
    check_executor_arguments(args)
    from ..study.runner import check_runs_per_task  # noqa: PLC0415
    from ..study.spec import load_spec  # noqa: PLC0415

    check_runs_per_task(args.runs_per_task)

    spec = load_spec(args.spec)
    if args.dry_run:
        unique = len({t.key for t in spec.tasks()})
        print(f"study {spec.name}: {len(spec)} runs, {unique} after merging equal runs (HPS shared by grid points); "
              f"{len(spec.scenarios)} scenario(s) x {spec.grid_points} grid point(s) x {max(spec.draws, 1)} draw(s) x "
              f"{len(spec.controllers)} controller(s) x {len(spec.variants)} overlay variant(s)")
        return 0
    if args.out is None:
        raise ConfigError("--out: give the results table to write (RESULTS.parquet)")
    out = _check_out(args.out)
    from ..study.runner import Progress, run_study  # noqa: PLC0415
    from ..study.table import done_keys  # noqa: PLC0415

    if out.exists() and not ({t.key for t in spec.tasks()} - done_keys(out)[0]):
        print(f"study {spec.name}: every run is in {out} already; nothing to run")   # no cluster to start
        return 0
    with executor_for(args) as executor:
        print(f"study {spec.name}: {executor.description}", file=sys.stderr, flush=True)
        progress = Progress(f"study {spec.name}", 0, interval_s=args.progress_interval)
        try:
            counts = run_study(spec, out, executor, batch_rows=args.batch_rows, progress=progress)
        except KeyboardInterrupt as stop:
            progress.close()
            counts = stop.args[0] if stop.args and isinstance(stop.args[0], dict) else None
            if counts is not None:
                print(f"study {spec.name}: interrupted; {out} holds {counts['rows']} rows (every finished run); "
                      "rerun the same command to resume", file=sys.stderr, flush=True)
            raise
        progress.close()
    print(f"study {spec.name}: {counts['total']} runs ({counts['skipped']} already in the table, "
          f"{counts['done']} done now, {counts['failed']} failed); {out} holds {counts['rows']} rows")
    return 1 if counts["failed"] else 0


def _report(args: argparse.Namespace) -> int:
    if args.table is None:
        raise ConfigError("study report: give the table (vehicle-dcc study report RESULTS.parquet)")
    for flag, value in (("--out", args.out), ("--scheduler", args.scheduler), ("--workers", args.workers),
                        ("--runs-per-task", args.runs_per_task)):
        if value is not None:
            raise ConfigError(f"{flag} {value!r}: not a report option")
    from ._runner import output_directory  # noqa: PLC0415
    from ..study.report import report  # noqa: PLC0415

    if not Path(args.table).exists():
        raise ConfigError(f"study report {args.table!r}: no such table")
    plots = output_directory(args.plots, "--plots") if args.plots else None
    text, written = report(args.table, plots=plots, metric=args.metric, axis=args.axis)
    print(text)
    for path in written:
        print(f"wrote {path}")
    return 0
