"""One run described as data (:class:`RunTask`), its resume key, and the function that carries it out anywhere.

This module owns what every many-run command hands to an executor: the study engine
(vehicle_dcc.study) ships :class:`RunTask` objects to Dask workers, ``design-impedance``
(vehicle_dcc.sim.impedance_design) and ``spread`` (vehicle_dcc.sim.spread) build them too and run
them through whatever ``run_many`` callable their command gives them (:func:`run_serial` here by
default, so the library functions keep working without a cluster). :func:`run_task` is the one
function a worker calls for one run: it never raises for a failing run; the outcome holds the error
instead, so a study records the failure as a row and goes on. :func:`run_chunk` is what the study engine
hands a worker: several runs one after the other in one task, each with its own outcome.

The key (:func:`run_key`) is a SHA-256 of the fully resolved configuration (every dotted parameter),
the whole scenario (road components included) and the controller: two tasks with the same key are the
same run, bit for bit, so a study skips a key it already holds. An HPS run reads only the plant's
parameters (``params.NODE_PARAMETERS["plant_sim"]``), so its key covers only those: an impedance
sweep needs one HPS run per road, not one per grid point.
"""
from __future__ import annotations

import functools
import hashlib
import json
import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping, Sequence

from ..errors import ConfigError, VehicleDccError
from ..params import NODE_PARAMETERS, ProjectConfig, config_from_flat

RUN_CONTROLLERS = ("hps", "mpid", "dcc", "ideal")   # ideal: run_ideal, the impedance the DCC emulates

# Record summaries a task may ask for besides the metrics: name -> "module:function", each called as
# function(result, config) -> {name: number}. Named rather than passed as callables so a task stays a
# small piece of data that pickles the same way everywhere.
SUMMARIES = {"impedance_design": "vehicle_dcc.sim.impedance_design:road_summary"}


@functools.lru_cache(maxsize=None)
def _plant_parameter(name: str) -> bool:
    wanted = NODE_PARAMETERS["plant_sim"]
    return name in wanted or name.split(".", 1)[0] in wanted


def key_config(flat: Mapping[str, Any], controller: str) -> dict[str, Any]:
    """The part of a flat configuration a ``controller`` run reads (all of it, or the plant's for HPS)."""
    if controller == "hps":
        return {name: value for name, value in flat.items() if _plant_parameter(name)}
    return dict(flat)


def run_key(flat: Mapping[str, Any], scenario_mapping: Mapping[str, Any], controller: str,
            summary: str | None = None) -> str:
    """SHA-256 (hex) of the resolved configuration, the scenario and the controller (module docstring)."""
    doc = {"controller": controller, "config": key_config(flat, controller), "scenario": scenario_mapping}
    if summary is not None:
        doc["summary"] = summary
    # repr-exact floats (json writes float.__repr__, which round-trips), keys sorted: one text per run
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class RunTask:
    """One run: a controller on a scenario with a configuration.

    ``config`` is a :class:`ProjectConfig`, or a flat mapping of dotted parameter names that the worker
    validates into one (a study's combination that the loader refuses then becomes that run's error,
    not the study's). ``labels`` are the inputs a result row carries besides (axis values, scenario
    family); ``summary`` names an entry of :data:`SUMMARIES`. ``key`` is :func:`run_key`.
    """

    controller: str
    config: Any
    scenario: Any
    key: str
    labels: Mapping[str, Any] = field(default_factory=dict)
    summary: str | None = None

    @classmethod
    def make(cls, controller: str, config, scenario, *, labels: Mapping[str, Any] | None = None,
             summary: str | None = None) -> "RunTask":
        from ..model.scenarios import scenario_to_mapping  # noqa: PLC0415

        if controller not in RUN_CONTROLLERS:
            raise ConfigError(f"controller = {controller!r}: one of {', '.join(RUN_CONTROLLERS)}")
        if summary is not None and summary not in SUMMARIES:
            raise ConfigError(f"summary = {summary!r}: one of {', '.join(SUMMARIES)}")
        flat = config.to_flat() if isinstance(config, ProjectConfig) else dict(config)
        return cls(controller, config, scenario, run_key(flat, scenario_to_mapping(scenario), controller, summary),
                   dict(labels or {}), summary)


def _summary_function(name: str) -> Callable:
    import importlib  # noqa: PLC0415

    module, _, attr = SUMMARIES[name].partition(":")
    return getattr(importlib.import_module(module), attr)


def error_text(err: BaseException) -> str:
    """A failing run's error as its row holds it: the first line, after the exception's name unless it is ours."""
    text = str(err).strip().splitlines()
    first = text[0] if text else ""
    return first if isinstance(err, VehicleDccError) else f"{type(err).__name__}: {first}"


def empty_outcome(key: str, error: str | None = None, traceback_text: str | None = None) -> dict[str, Any]:
    """The outcome of a run that produced nothing (yet): what :func:`run_task` fills in."""
    return {"key": key, "error": error, "traceback": traceback_text, "metrics": {}, "summary": {}, "steps": 0,
            "sim_time_s": 0.0, "wall_time_s": 0.0, "run_time_s": 0.0, "run_cpu_s": 0.0, "extra": {}}


def run_task(task: RunTask) -> dict[str, Any]:
    """Carry out ``task`` in this process; never raises for a failing run (module docstring).

    The outcome: ``key``, ``error`` (None, or one line), ``traceback`` (None or text), ``metrics`` (the
    run's metrics dict), ``summary`` (the named record summary, or {}), ``steps``, ``sim_time_s``,
    ``wall_time_s`` (the plant's stepping, as RunResult reports it), ``run_time_s`` and ``run_cpu_s`` (the
    whole run's wall and CPU time: building the plant and controllers, stepping, metrics) and ``extra``
    (RunResult.extra).
    """
    from .engine import run_ideal, run_inproc  # noqa: PLC0415

    start, cpu_start = time.perf_counter(), time.process_time()
    outcome = empty_outcome(task.key)
    try:
        config = task.config if isinstance(task.config, ProjectConfig) else config_from_flat(
            task.config, source=f"run {task.key[:12]}")
        if task.controller == "ideal":
            result = run_ideal(config, task.scenario)
        else:
            result = run_inproc(config, task.scenario, task.controller)
        outcome.update(metrics=result.metrics, steps=result.steps, sim_time_s=result.sim_time_s,
                       wall_time_s=result.wall_time_s, extra=dict(result.extra))
        if task.summary is not None:
            outcome["summary"] = dict(_summary_function(task.summary)(result, config))
    except Exception as err:  # noqa: BLE001 - a failing run is a row of the study, not its end
        outcome["error"] = error_text(err)
        outcome["traceback"] = traceback.format_exc()
    outcome["run_time_s"] = time.perf_counter() - start
    outcome["run_cpu_s"] = time.process_time() - cpu_start
    return outcome


def run_chunk(tasks: Sequence[RunTask], fn: Callable[[RunTask], dict] = run_task) -> list[dict[str, Any]]:
    """Carry out ``tasks`` one after the other in this process with ``fn``: their outcomes, in task order.

    One outcome per task, whatever happens to the others: ``fn`` is :func:`run_task`, which never raises
    for a failing run, and if another ``fn`` raises anyway, that task's outcome holds the error and the
    next task runs. The study engine sends a worker several runs per Dask task this way (one hand-over
    for them all, vehicle_dcc.study.runner).
    """
    out = []
    for task in tasks:
        try:
            out.append(fn(task))
        except Exception as err:  # noqa: BLE001 - one run's failure is that run's row, not its chunk-mates'
            out.append(empty_outcome(task.key, error_text(err), traceback.format_exc()))
    return out


RunMany = Callable[..., list]   # run_many(tasks, on_done=None) -> outcomes in task order


def run_serial(tasks: Iterable[RunTask], on_done: Callable[[int, int], None] | None = None) -> list[dict[str, Any]]:
    """Every task in this process, in order: the default ``run_many`` of design-impedance and spread.

    Every ``run_many`` (this one, or a study executor's) returns the outcomes in task order and calls
    ``on_done(done, total)`` after each finished run.
    """
    tasks = list(tasks)
    out = []
    for task in tasks:
        out.append(run_task(task))
        if on_done is not None:
            on_done(len(out), len(tasks))
    return out


def require_success(outcomes: Iterable[dict[str, Any]], tasks: Iterable[RunTask]) -> list[dict[str, Any]]:
    """``outcomes`` unchanged if every run succeeded; else a ConfigError naming the first failed run
    (a procedure that needs every run, like design-impedance, cannot go on without one)."""
    outcomes = list(outcomes)
    for task, outcome in zip(tasks, outcomes):
        if outcome["error"] is not None:
            raise ConfigError(f"run {task.controller} on {task.scenario.name} failed: {outcome['error']}")
    return outcomes


__all__ = ["RUN_CONTROLLERS", "RunMany", "RunTask", "SUMMARIES", "empty_outcome", "error_text", "key_config",
           "require_success", "run_chunk", "run_key", "run_serial", "run_task"]
