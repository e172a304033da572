"""Shared plumbing of ``simulate`` and ``compare``: loading, engine dispatch, progress, JSON output."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from ..errors import ConfigError

ENGINES = ("inproc", "ros")


def load_run_inputs(params: list[str] | None, scenario_name: str):
    from ..model.scenarios import load_scenario  # noqa: PLC0415
    from ..params import load_config  # noqa: PLC0415

    config = load_config(*(params or []))
    return config, load_scenario(scenario_name)


def add_run_options(parser: argparse.ArgumentParser) -> None:
    """--duration and --run-dir, shared by simulate and compare."""
    parser.add_argument("--duration", type=float, metavar="S",
                        help="simulated seconds to run instead of the scenario's own duration (> 0, at most "
                             "3600; a random road must not end before it)")
    parser.add_argument("--run-dir", metavar="DIR", dest="run_dir",
                        help="ros engine: keep each run's folder (parameter and scenario files, node logs, the "
                             "plant's record) here; by default a temporary folder, removed after the run")


def apply_duration(scenario, duration_s: float | None, config):
    """The scenario with --duration applied (vehicle_dcc.model.scenarios.with_duration), or as it is."""
    if duration_s is None:
        return scenario
    from ..model.scenarios import with_duration  # noqa: PLC0415

    return with_duration(scenario, duration_s, config.simulation.control_period_s)


class Progress:
    """Progress of a command's runs on stderr: ``[i/n] label: sim / total s, rate x real time``.

    On a terminal it is ONE line, rewritten in place (``\\r``) about once a second and ended by the
    run's final figures. Anywhere else (a log file, a CI pipe) a carriage return would pile up as one
    endless line, so it prints a plain line every ``PLAIN_PERIOD_S`` of wall time and the final one.
    The final line gives the run's ``real_time_factor`` exactly as the JSON reports it: simulated
    time over the wall time of stepping, node start-up left out.
    """

    PLAIN_PERIOD_S = 10.0

    def __init__(self, runs: int, stream=None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.runs = runs
        self.index = 0
        self.label = ""
        self._next_plain = 0.0

    def start(self, label: str):
        """The callback ``(sim_s, total_s, wall_s)`` of the next run."""
        self.index += 1
        self.label = f"[{self.index}/{self.runs}] {label}"
        self._next_plain = time.monotonic() + self.PLAIN_PERIOD_S
        self._write(f"{self.label}: starting", final=False, force=self.tty)
        return self.update

    def update(self, sim_s: float, total_s: float, wall_s: float) -> None:
        rtf = sim_s / wall_s if wall_s > 0 else float("inf")
        now = time.monotonic()
        if not self.tty:
            if now < self._next_plain:
                return
            self._next_plain = now + self.PLAIN_PERIOD_S
        self._write(f"{self.label}: {sim_s:6.2f} / {total_s:.2f} s simulated, {rtf:.2f}x real time", final=False,
                    force=True)

    def finish(self, result) -> None:
        self._write(f"{self.label}: {result.sim_time_s:.2f} s simulated in {result.wall_time_s:.3f} s of stepping, "
                    f"{result.real_time_factor:.2f}x real time", final=True, force=True)

    def _write(self, text: str, *, final: bool, force: bool) -> None:
        if not force:
            return
        if self.tty:
            # \r back to the start, \x1b[K clears what a longer previous text left
            self.stream.write(f"\r{text}\x1b[K" + ("\n" if final else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


def add_namespace_argument(parser) -> None:
    parser.add_argument("--namespace", default="/", metavar="NS",
                        help="ROS namespace of every node of the run, e.g. /truck2 (ros engine; default /): two "
                             "trucks in two namespaces share a ROS domain without meeting")


def run_one(engine: str, config, scenario, controller: str, *, record: str | None = None,
            faults: list[str] | None = None, progress: Progress | None = None, run_dir: str | None = None,
            timing: str = "lockstep", rt_scheduling: bool = False, cpu_affinity: dict[str, str] | None = None,
            namespace: str = "/"):
    """One run on either engine; both return :class:`vehicle_dcc.sim.engine.RunResult`."""
    from ..topics import validate_namespace  # noqa: PLC0415

    namespace = validate_namespace(namespace)  # before anything starts
    progress = progress or Progress(1)
    callback = progress.start(f"{engine} {controller} {scenario.name}")
    result = _run_one(engine, config, scenario, controller, record=record, faults=faults, progress=callback,
                      run_dir=run_dir, timing=timing, rt_scheduling=rt_scheduling, cpu_affinity=cpu_affinity,
                      namespace=namespace)
    progress.finish(result)
    return result


def _run_one(engine: str, config, scenario, controller: str, *, record, faults, progress, run_dir, timing,
             rt_scheduling, cpu_affinity, namespace):
    if engine == "ros":
        from ..ros.orchestrate import run_ros  # noqa: PLC0415 - imports rclpy-side machinery only when asked

        if record and Path(record).exists():
            # The logger would add this run to the old bag as its next file (what a restarted logger does
            # within one run): two runs in one bag, every step recorded twice.
            raise ConfigError(f"--record {record!r} already exists; record into a new path")

        return run_ros(config, scenario, controller, record=record, faults=faults or [], progress=progress,
                       run_dir=run_dir, timing=timing, rt_scheduling=rt_scheduling,
                       cpu_affinity=cpu_affinity or None, namespace=namespace)
    if engine != "inproc":
        raise ConfigError(f"--engine {engine!r}: one of {', '.join(ENGINES)}")
    for flag, used in (("--timing realtime", timing != "lockstep"), ("--rt-scheduling", rt_scheduling),
                       ("--cpu-affinity", bool(cpu_affinity))):
        if used:
            raise ConfigError(f"{flag}: needs --engine ros (it schedules the node processes)")
    if namespace != "/":
        raise ConfigError(f"--namespace {namespace!r}: a namespace places ROS nodes; it needs --engine ros")
    if faults:
        raise ConfigError(f"--inject-fault {faults[0]!r}: fault injection needs --engine ros (it acts on the node "
                          "graph)")
    if run_dir:
        raise ConfigError(f"--run-dir {run_dir!r}: only the ros engine has run folders (node logs, files)")
    from ..sim.engine import run_inproc  # noqa: PLC0415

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
            kept = f" (the run's folder with the node logs is kept: {result.extra['run_dir']})" \
                if result.extra.get("run_dir") else ""
            print(f"error: the recording of {result.controller} ({result.extra.get('record')}) is incomplete: "
                  f"{check['summary']}{kept}", file=sys.stderr)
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
    except ValueError as err:  # a NUL byte in the path
        raise ConfigError(f"--json {path!r}: cannot write: {err}") from err
