"""The --workers / --scheduler options every many-run command shares (study, design-impedance, spread).

They choose the study engine's executor (vehicle_dcc.study.runner.open_executor): by default a Dask
LocalCluster with one worker process per core, ``--workers N`` N of them, ``--workers 0`` every run in
this process, ``--scheduler tcp://HOST:PORT`` a cluster that is already running.
"""
from __future__ import annotations

import argparse

from ..errors import ConfigError


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--workers", type=int, metavar="N",
                        help="worker processes of the Dask LocalCluster the command starts (default: one per core; "
                             "0 = every run in this process, no Dask)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="submit the runs to this running Dask scheduler instead of starting a LocalCluster "
                             "(docs/study-spec.md, 'On a cluster')")


def check_executor_arguments(args: argparse.Namespace) -> None:
    """The flags' own errors, before anything starts."""
    if args.workers is not None and args.workers < 0:
        raise ConfigError(f"--workers {args.workers}: a whole number >= 0 (0 = in this process)")
    if args.workers is not None and args.scheduler is not None:
        raise ConfigError(f"--workers {args.workers} and --scheduler {args.scheduler!r}: give one of the two")
    if args.scheduler is not None and ("://" not in args.scheduler or not args.scheduler.split("://", 1)[1]):
        raise ConfigError(f"--scheduler {args.scheduler!r}: expected an address such as tcp://HOST:8786")


def executor_for(args: argparse.Namespace):
    """The executor context manager the flags ask for (vehicle_dcc.study.runner.open_executor)."""
    from ..study import runner  # noqa: PLC0415 - looked up at call time (the CLI tests replace it)

    # --runs-per-task: vehicle-dcc study's; design-impedance and spread let the engine choose
    return runner.open_executor(args.workers, args.scheduler, runs_per_task=getattr(args, "runs_per_task", None))
