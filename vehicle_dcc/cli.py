"""The ``vehicle-dcc`` command: one argparse front end over the subcommands in vehicle_dcc.commands.

Each module in ``vehicle_dcc/commands`` defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int``. Errors the package raises on purpose (:class:`VehicleDccError`) print as one
line naming the bad value and exit 2; nothing prints a traceback for bad input.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from . import __version__, commands
from .errors import VehicleDccError


def _command_modules():
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        if not info.name.startswith("_"):
            yield importlib.import_module(f"{commands.__name__}.{info.name}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vehicle-dcc",
        description="Run, record and compare suspension controllers (HPS, M-PID, DCC) for multi-axle heavy "
                    "trucks, in process or on a ROS 2 node graph. SI units throughout.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in _command_modules():
        cmd = sub.add_parser(module.NAME, help=module.HELP, description=module.__doc__)
        module.add_arguments(cmd)
        cmd.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    # A shell cannot pass a NUL byte, but a script calling main() can, and Python refuses such a path
    # with ValueError deep inside whichever command opens it: one check here covers every command.
    nul = next((a for a in (sys.argv[1:] if argv is None else argv) if "\x00" in str(a)), None)
    if nul is not None:
        print(f"vehicle-dcc: error: argument {nul!r} holds a NUL byte, which no path or value may", file=sys.stderr)
        return 2
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        code = int(args._run(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler, not at interpreter exit
        return code
    except VehicleDccError as err:
        print(f"vehicle-dcc {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"vehicle-dcc {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`vehicle-dcc bag info X | head -1`): stop quietly like any Unix filter.
        # Point stdout at /dev/null so the interpreter's final flush does not raise a second time.
        import os  # noqa: PLC0415

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, what a shell reports for a filter killed by a closed pipe


if __name__ == "__main__":
    sys.exit(main())
