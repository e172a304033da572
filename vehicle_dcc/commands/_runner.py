"""Shared plumbing of ``simulate`` and ``compare``: loading, engine dispatch, progress, JSON output."""
from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from ..errors import ConfigError

ENGINES = ("inproc", "ros")


def load_run_inputs(params: list[str] | None, scenario_name: str):
    from ..params import load_config  # noqa: PLC0415
    from ..scenarios import load_scenario  # noqa: PLC0415

    config = load_config(*(params or []))
    return config, load_scenario(scenario_name)


def progress_printer(label: str):
    """A progress callback printing one stderr line per call: sim time / total and real-time factor."""
    def report(sim_s: float, total_s: float, wall_s: float) -> None:
        rtf = sim_s / wall_s if wall_s > 0 else float("inf")
        print(f"{label}: {sim_s:7.2f} / {total_s:.2f} s simulated, {rtf:6.1f}x real time", file=sys.stderr,
              flush=True)
    return report


def add_namespace_argument(parser) -> None:
    parser.add_argument("--namespace", default="/", metavar="NS",
                        help="ROS namespace of every node of the run, e.g. /truck2 (ros engine; default /): two "
                             "trucks in two namespaces share a ROS domain without meeting")


def run_one(engine: str, config, scenario, controller: str, *, record: str | None = None,
            faults: list[str] | None = None, namespace: str = "/"):
    """One run on either engine; both return :class:`vehicle_dcc.engine.RunResult`."""
    from ..topics import ROOT_NAMESPACE, validate_namespace  # noqa: PLC0415

    namespace = validate_namespace(namespace)
    progress = progress_printer(f"{engine} {controller} {scenario.name}")
    if engine == "ros":
        from ..orchestrate import run_ros  # noqa: PLC0415 - imports rclpy-side machinery only when asked

        return run_ros(config, scenario, controller, record=record, faults=faults or [], progress=progress,
                       namespace=namespace)
    if engine != "inproc":
        raise ConfigError(f"--engine {engine!r}: one of {', '.join(ENGINES)}")
    if namespace != ROOT_NAMESPACE:
        raise ConfigError(f"--namespace {namespace!r}: a namespace places ROS nodes; it needs --engine ros")
    if faults:
        raise ConfigError(f"--inject-fault {faults[0]!r}: fault injection needs --engine ros (it acts on the node "
                          "graph)")
    from ..engine import run_inproc  # noqa: PLC0415

    result = run_inproc(config, scenario, controller, progress=progress)
    if record:
        path = Path(record)
        if path.suffix != ".npz":
            raise ConfigError(f"--record {record!r}: the in-process engine records a NumPy archive; name it *.npz")
        try:
            result.record.save_npz(path)
        except OSError as err:
            raise ConfigError(f"--record {record!r}: cannot write: {err.strerror}") from err
    return result


def recording_gaps(results) -> int:
    """1 (after one stderr line per run) if any run's bag lacks a published step, else 0."""
    code = 0
    for result in results:
        check = result.extra.get("recording")
        if check is not None and not check["complete"]:
            print(f"error: the recording of {result.controller} ({result.extra.get('record')}) is incomplete: "
                  f"{check['summary']}", file=sys.stderr)
            code = 1
    return code


def text_table(title: str, header: list[str], rows: list[list[str]]) -> str:
    """A plain-text table: the title, the header, a rule, one line per row, columns padded to fit."""
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = [title, "  ".join(h.ljust(w) for h, w in zip(header, widths)), "  ".join("-" * w for w in widths)]
    lines += ["  ".join(cell.ljust(w) for cell, w in zip(r, widths)) for r in rows]
    return "\n".join(lines)


def output_directory(path: str, flag: str) -> Path:
    """``path`` as a directory, created if needed; a path that cannot be one is an error naming ``flag``."""
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(f"{flag} {path!r}: cannot create directory: {err.strerror}") from err
    return Path(path)


def write_json(path: str | None, payload: dict[str, Any]) -> None:
    if not path:
        return
    try:
        Path(path).write_text(json.dumps(payload, indent=2, sort_keys=False) + "\n")
    except OSError as err:
        raise ConfigError(f"--json {path!r}: cannot write: {err.strerror}") from err
