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
parameters (``NODE_PARAMETERS["plant_sim"]``), so its key covers only those: an impedance
sweep needs one HPS run per road, not one per grid point.

Which parameters each part of a run reads (:data:`NODE_PARAMETERS`) is derived here, where the laws and
the plant are in reach (params, a kernel module, cannot import them): a trace of the plant under each
suspension, of every registered corner law and of every registered central law, a few steps each over a
configuration that records every field read (``params.traced_reads``, which also varies every choice
that changes what is read), plus what each node reads itself (``params.NODE_OWN_READS``). The ROS
nodes declare exactly these names (ros/nodes/common.py); the run key of an HPS run covers the plant's.
"""
from __future__ import annotations

import functools
import hashlib
import json
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping, Sequence

from .. import architectures
from ..errors import ConfigError, VehicleDccError
from ..params import (ALL_SECTIONS, LOGGER_READS_EVERYTHING, NODE_OWN_READS, ProjectConfig, config_from_flat,
                      in_schema_order, load_config, traced_reads)

# the built-in architectures and the runs beside them (ideal: run_ideal, the impedance the DCC emulates)
RUN_CONTROLLERS = (*architectures.builtin_names(), *architectures.REFERENCE_RUNS)

# Record summaries a task may ask for besides the metrics: name -> "module:function", each called as
# function(result, config) -> {name: number}. Named rather than passed as callables so a task stays a
# small piece of data that pickles the same way everywhere.
SUMMARIES = {"impedance_design": "vehicle_dcc.sim.impedance_design:road_summary"}


# Numeric switches a trace cannot find by itself (params.traced_reads varies the choices and true/false
# parameters it sees read): servo mode without the base impedance, the rigid position servo.
CORNER_VARIANTS = ({"servo": {"compliance_damping_n_s_m": 0.0}},)
EXERCISE_STEPS = 5


def _exercise_plant(config) -> None:
    """The plant as plant_sim runs it: each suspension, a few steps of every output it publishes."""
    import numpy as np  # noqa: PLC0415

    from ..model.plant import Plant  # noqa: PLC0415

    scenario = _exercise_scenario()
    for suspension in architectures.SUSPENSIONS:
        plant = Plant(config, scenario, suspension=suspension)
        for _ in range(3):
            plant.imu_sample()
            plant.log_row()
            plant.corner_measurements()
            plant.sensor_lists()
            plant.log_vector()
            plant.advance(np.zeros(len(plant.geometry.ids)))


def _exercise_corner_laws(config) -> None:
    """Every registered corner law, as a corner node runs it: a few steps of made-up samples (and references)."""
    from ..control.registry import corner_law_names, corner_law_spec, make_corner_law  # noqa: PLC0415
    from ..signals import StrokeReferenceSample  # noqa: PLC0415

    for name in corner_law_names():
        follows = corner_law_spec(name).takes_reference
        law = make_corner_law(name, "l1", config)
        for step in range(EXERCISE_STEPS):
            law.update_values(step, 6.0e6 + 1.0e4 * step, 2.0e6, 0.001 * step, 0.01,
                              StrokeReferenceSample(step, 0.001, 0.0, 0.0) if follows else None)


def _exercise_central_laws(config) -> None:
    """Every registered central law on a few IMU samples of a body pitching and rolling a little."""
    import math  # noqa: PLC0415

    from ..control.registry import central_law_names, make_central_law  # noqa: PLC0415
    from ..signals import ImuSample  # noqa: PLC0415

    laws = [make_central_law(name, config) for name in central_law_names()]
    for step in range(EXERCISE_STEPS):
        pitch, roll = 0.001 * step, -0.0005 * step   # small angles: the quaternion of roll then pitch
        cp, sp, cr, sr = math.cos(pitch / 2), math.sin(pitch / 2), math.cos(roll / 2), math.sin(roll / 2)
        imu = ImuSample(step, (sr * cp, cr * sp, -sr * sp, cr * cp), (0.01, 0.02, 0.0), (0.0, 0.0, 0.1))
        for law in laws:
            law.update(imu)


@functools.lru_cache(maxsize=1)
def _exercise_scenario():
    from ..model.scenarios import load_scenario  # noqa: PLC0415

    return load_scenario("convex10")


EXERCISES: dict[str, tuple[Callable[[Any], None], tuple[Mapping[str, Mapping[str, Any]], ...]]] = {
    "plant_sim": (_exercise_plant, ()),
    "corner_controller": (_exercise_corner_laws, CORNER_VARIANTS),
    "mpid_controller": (_exercise_central_laws, ()),
}


@functools.lru_cache(maxsize=None)
def _derived(role: str, laws: tuple[tuple[str, ...], tuple[str, ...]]) -> tuple[str, ...]:
    """``role``'s names, traced once per set of registered laws (``laws`` is only the cache's key)."""
    if role == LOGGER_READS_EVERYTHING:
        return in_schema_order(ALL_SECTIONS)
    exercise, variants = EXERCISES[role]
    reads = traced_reads(exercise, load_config(), variants)
    return in_schema_order({*reads, *NODE_OWN_READS.get(role, ())})


class _NodeParameters(Mapping):
    """role -> the dotted parameters that node reads, in schema order: derived on first use (module
    docstring), again when a law is registered later (a user's laws read what they read)."""

    ROLES = (*EXERCISES, LOGGER_READS_EVERYTHING)

    def __getitem__(self, role: str) -> tuple[str, ...]:
        if role not in self.ROLES:
            raise ConfigError(f"node {role!r}: no parameter set (known: {', '.join(self.ROLES)})")
        if role in ("plant_sim", LOGGER_READS_EVERYTHING):
            return _derived(role, ((), ()))   # the plant runs no law
        from ..architectures import load_user_modules  # noqa: PLC0415
        from ..control.registry import central_law_names, corner_law_names  # noqa: PLC0415

        load_user_modules()
        return _derived(role, (corner_law_names(), central_law_names()))

    def __iter__(self) -> Iterator[str]:
        return iter(self.ROLES)

    def __len__(self) -> int:
        return len(self.ROLES)


NODE_PARAMETERS: Mapping[str, tuple[str, ...]] = _NodeParameters()


def node_parameter_names(role: str) -> tuple[str, ...]:
    """The dotted schema names node ``role`` (a key of :data:`NODE_PARAMETERS`) declares, in schema order."""
    return NODE_PARAMETERS[role]


@functools.lru_cache(maxsize=None)
def _plant_parameter(name: str) -> bool:
    return name in _plant_names()


@functools.lru_cache(maxsize=1)
def _plant_names() -> frozenset[str]:
    return frozenset(NODE_PARAMETERS["plant_sim"])


def key_config(flat: Mapping[str, Any], controller: str) -> dict[str, Any]:
    """The part of a flat configuration a ``controller`` run reads: all of it, or the plant's for a passive run
    (HPS: no corner controllers)."""
    if controller not in architectures.REFERENCE_RUNS and not architectures.architecture(controller).active:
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


__all__ = ["NODE_PARAMETERS", "RUN_CONTROLLERS", "RunMany", "RunTask", "SUMMARIES", "empty_outcome", "error_text",
           "key_config", "node_parameter_names", "require_success", "run_chunk", "run_key", "run_serial", "run_task"]
