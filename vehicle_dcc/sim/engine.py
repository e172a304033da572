"""In-process engine: plant and controllers stepped in one loop, plus the record both engines share.

The step loop is the contract the ROS graph reproduces message for message (team brief):

    meas = plant.corner_measurements(); imu = plant.imu_sample()
    refs = latency.push(k, mpid.update(imu))      # M-PID only: step k applies the references of step k - L
    cmds = [ctrl_i.update(meas_i, ref_i)]         # one controller per corner, own data only
    recorder.add(plant.log_row(), cmds)
    plant.advance(currents)

:class:`RunRecorder` is the core collector the ROS plant node also uses, so both engines build the
very same :class:`RunRecord` and :func:`vehicle_dcc.sim.metrics.compute_metrics` sees identical input.
"""
from __future__ import annotations

import json
import math
import operator
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .. import architectures
from ..errors import ConfigError
from ..params import ProjectConfig

CONTROLLERS = architectures.builtin_names()   # the built-in architectures; a user's own register beside them
COMPILED_BLOCK_STEPS = 1000   # steps per call of the compiled loop (4 s at 4 ms; progress between blocks)

# Per-step values kept from each CornerCommand, as (record key, attribute, dtype).
COMMAND_FIELDS = (
    ("current_a", "current_a", np.float64),
    ("saturated", "saturated", np.bool_),
    ("fallback", "fallback", np.bool_),
    ("faults", "faults", np.int64),
    ("force_error_n", "force_error_n", np.float64),
    ("stroke_reference_m", "stroke_reference_m", np.float64),
    ("sliding_variable", "sliding_variable", np.float64),
    ("disturbance_estimate", "disturbance_estimate", np.float64),
)

_COMMAND_GETTER = operator.attrgetter(*(attr for _, attr, _ in COMMAND_FIELDS))
# The COMMAND_FIELDS a ROS plant never receives: they travel on each corner's own telemetry topic (into a bag,
# when one is recorded), not on its valve link, so a graph run's record holds NaN there.
TELEMETRY_ONLY_FIELDS = ("force_error_n", "stroke_reference_m", "sliding_variable", "disturbance_estimate")


@dataclass(frozen=True)
class RunRecord:
    """Every logged signal of a run as arrays: ``signals[key]`` is (steps,) or (steps, 2N)."""

    corners: tuple[str, ...]
    control_period_s: float
    signals: dict[str, np.ndarray]

    @property
    def steps(self) -> int:
        return int(self.signals["time_s"].shape[0])

    def save_npz(self, path) -> None:
        """Write the record as a NumPy .npz archive (one array per signal, plus corner ids)."""
        np.savez(path, corners=np.array(self.corners), control_period_s=self.control_period_s, **self.signals)


def _record_from_arrays(corners: tuple[str, ...], control_period_s: float,
                        layout: tuple[tuple[str, int, int], ...], data: np.ndarray,
                        commands: np.ndarray) -> RunRecord:
    """A :class:`RunRecord` from row-major log rows and corner-major command rows of equal length."""
    k = data.shape[0]
    signals: dict[str, np.ndarray] = {}
    for key, offset, size in layout:
        signals[key] = data[:, offset].copy() if size == 0 else data[:, offset:offset + size].copy()
    by_corner = commands.reshape(k, len(corners), len(COMMAND_FIELDS))
    for j, (key, _, dtype) in enumerate(COMMAND_FIELDS):
        signals[key] = by_corner[:, :, j].astype(dtype)
    return RunRecord(tuple(corners), float(control_period_s), signals)


def spill_paths(prefix: str | Path) -> dict[str, Path]:
    """The three files of a spilled record: the layout (JSON), the log rows and the command rows."""
    prefix = Path(prefix)
    return {"layout": prefix.with_name(prefix.name + ".layout.json"),
            "rows": prefix.with_name(prefix.name + ".rows.f64"),
            "commands": prefix.with_name(prefix.name + ".commands.f64")}


def recover_record(prefix: str | Path) -> RunRecord:
    """The record a spilling :class:`RunRecorder` left on disk, also after its process was killed.

    Only whole blocks reach the files (see ``RunRecorder``), so a killed run gives every step up to
    its last flushed block; a torn trailing row (a write cut short) is dropped, not misread.
    """
    paths = spill_paths(prefix)
    if not paths["layout"].exists():
        raise ConfigError(f"{paths['layout']}: no spilled run record here (did the run take its first step?)")
    meta = json.loads(paths["layout"].read_text())
    layout = tuple((str(k), int(o), int(n)) for k, o, n in meta["layout"])
    width, command_width = int(meta["width"]), int(meta["command_width"])
    data = np.fromfile(paths["rows"], dtype=np.float64) if paths["rows"].exists() else np.zeros(0)
    commands = np.fromfile(paths["commands"], dtype=np.float64) if paths["commands"].exists() else np.zeros(0)
    steps = min(data.size // width, commands.size // command_width)
    if steps == 0:
        raise ConfigError(f"{paths['rows']}: the spilled run record holds no complete step yet")
    return _record_from_arrays(tuple(meta["corners"]), meta["control_period_s"], layout,
                               data[:steps * width].reshape(steps, width),
                               commands[:steps * command_width].reshape(steps, command_width))


class RunRecorder:
    """Collects ``plant.log_row()`` dicts and the step's corner commands; builds a :class:`RunRecord`.

    With no controller (HPS) pass ``commands=None``: currents are recorded as zeros. ``commands`` may
    be any objects with the COMMAND_FIELDS attributes (CornerCommand, or the corner controllers
    themselves). Rows go into preallocated arrays, laid out from the first row's keys;
    :meth:`add_vector` is the in-process engine's fast path for a row already laid out as a vector
    (``plant.log_vector()`` with ``plant.row_layout``).

    In memory (the default) the arrays grow by doubling. With ``spill_to`` (a path prefix) the
    recorder keeps one block of ``capacity`` rows and appends each full block to files on disk
    (:func:`spill_paths`), so a long graph run holds constant memory, and a killed process leaves
    every flushed block readable with :func:`recover_record`. :meth:`finish` reads them back.
    """

    def __init__(self, corners: tuple[str, ...], control_period_s: float, capacity: int = 1024,
                 spill_to: str | Path | None = None) -> None:
        self.corners = tuple(corners)
        self.control_period_s = float(control_period_s)
        self._capacity = max(1, int(capacity))
        self._layout: tuple[tuple[str, int, int], ...] | None = None
        self._data: np.ndarray | None = None
        self._commands = np.zeros((self._capacity, len(COMMAND_FIELDS) * len(self.corners)))
        self._count = 0    # rows recorded in all
        self._filled = 0   # rows in the in-memory block (all of them when not spilling)
        self._spill_prefix = Path(spill_to) if spill_to is not None else None
        self._spill = spill_paths(spill_to) if spill_to is not None else None
        if self._spill is not None:
            for path in self._spill.values():  # a new run: never append to an older run's rows
                path.unlink(missing_ok=True)

    def _start(self, layout: tuple[tuple[str, int, int], ...]) -> None:
        self._layout = tuple(layout)
        width = max(offset + max(size, 1) for _, offset, size in self._layout)
        self._data = np.zeros((self._capacity, width))
        if self._spill is not None:
            self._spill["rows"].parent.mkdir(parents=True, exist_ok=True)
            self._spill["layout"].write_text(json.dumps({
                "corners": list(self.corners), "control_period_s": self.control_period_s,
                "width": width, "command_width": self._commands.shape[1],
                "layout": [list(entry) for entry in self._layout]}))

    def _flush_block(self) -> None:
        if self._filled == 0:
            return
        # Commands first: recover_record trusts the shorter file, so a kill between the two writes
        # drops the block rather than pairing rows with zeros.
        with open(self._spill["commands"], "ab") as f:
            f.write(self._commands[:self._filled].tobytes())
        with open(self._spill["rows"], "ab") as f:
            f.write(self._data[:self._filled].tobytes())
        self._filled = 0

    def _next_row(self) -> int:
        k = self._filled
        if k == self._capacity:
            if self._spill is not None:
                self._flush_block()
                k = 0
            else:
                self._capacity *= 2
                grown = np.zeros((self._capacity, self._data.shape[1]))
                grown[:k] = self._data
                self._data = grown
                commands = np.zeros((self._capacity, self._commands.shape[1]))
                commands[:k] = self._commands
                self._commands = commands
        self._filled = k + 1
        self._count += 1
        return k

    def _layout_of(self, row: dict[str, Any]) -> tuple[tuple[str, int, int], ...]:
        layout, offset = [], 0
        for key, value in row.items():
            size = int(np.size(value)) if np.ndim(value) > 0 else 0
            layout.append((key, offset, size))
            offset += max(size, 1)
        return tuple(layout)

    def add(self, row: dict[str, Any], commands) -> None:
        if self._layout is None:
            self._start(self._layout_of(row))
        elif len(row) != len(self._layout) or any(key not in row for key, _, _ in self._layout):
            raise ConfigError(f"log row keys {sorted(row)} differ from the first row's "
                              f"{sorted(key for key, _, _ in self._layout)}")
        k = self._next_row()
        data = self._data[k]
        for key, offset, size in self._layout:
            if size == 0:
                data[offset] = row[key]
            else:
                data[offset:offset + size] = row[key]
        self._store_commands(k, commands)

    def add_vector(self, vector: np.ndarray, layout: tuple[tuple[str, int, int], ...], commands) -> None:
        """Fast path: ``vector`` holds the row laid out by ``layout`` (the same for every call)."""
        if self._layout is None:
            self._start(layout)
        elif layout is not self._layout and tuple(layout) != self._layout:
            raise ConfigError("add_vector: the row layout changed during the run")
        k = self._next_row()
        self._data[k, :vector.shape[0]] = vector
        self._store_commands(k, commands)

    def reserve(self, layout: tuple[tuple[str, int, int], ...], rows: int) -> tuple[np.ndarray, np.ndarray]:
        """The compiled loop's path (sim/compiled_loop.py): views of the next ``rows`` log rows and command rows
        to fill in place, then :meth:`commit`. In memory only (the in-process engine's recorder)."""
        if self._spill is not None:
            raise ConfigError("reserve: a spilling recorder takes rows one at a time (add / add_vector)")
        if self._layout is None:
            self._start(layout)
        elif layout is not self._layout and tuple(layout) != self._layout:
            raise ConfigError("reserve: the row layout changed during the run")
        k = self._filled
        while k + rows > self._capacity:
            self._capacity *= 2
            grown = np.zeros((self._capacity, self._data.shape[1]))
            grown[:k] = self._data[:k]
            self._data = grown
            commands = np.zeros((self._capacity, self._commands.shape[1]))
            commands[:k] = self._commands[:k]
            self._commands = commands
        return self._data[k:k + rows], self._commands[k:k + rows]

    def commit(self, rows: int) -> None:
        """``rows`` rows of the last :meth:`reserve` are filled."""
        self._filled += rows
        self._count += rows

    def _store_commands(self, k: int, commands) -> None:
        # Corner-major (corner 0's COMMAND_FIELDS, then corner 1's, ...): one attrgetter call per corner.
        if commands is not None:
            if len(commands) != len(self.corners):
                raise ConfigError(f"{len(commands)} commands for {len(self.corners)} corners")
            get = _COMMAND_GETTER
            self._commands[k] = [value for c in commands for value in get(c)]
        else:
            self._commands[k] = 0.0  # a reused block must not keep an older step's commands

    def __len__(self) -> int:
        return self._count

    def finish(self) -> RunRecord:
        if self._count == 0:
            raise ConfigError("the run recorded no steps (scenario duration shorter than one control period?)")
        if self._spill is not None:
            self._flush_block()
            return recover_record(self._spill_prefix)
        k = self._count
        return _record_from_arrays(self.corners, self.control_period_s, self._layout, self._data[:k],
                                   self._commands[:k])

    def discard_spill(self) -> None:
        """Remove the spill files (once the record is safely stored elsewhere)."""
        if self._spill is not None:
            for path in self._spill.values():
                path.unlink(missing_ok=True)


@dataclass
class RunResult:
    """One run: what ran, how fast, its record and metrics (``to_json`` is the documented JSON)."""

    controller: str
    scenario: str
    engine: str
    axles: int
    control_period_s: float
    steps: int
    wall_time_s: float
    record: RunRecord
    metrics: dict[str, Any]
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def sim_time_s(self) -> float:
        return self.steps * self.control_period_s

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0.0 else math.inf

    def to_json(self) -> dict[str, Any]:
        out = {
            "controller": self.controller,
            "scenario": self.scenario,
            "engine": self.engine,
            "axles": self.axles,
            "sim_time_s": self.sim_time_s,
            "control_period_s": self.control_period_s,
            "steps": self.steps,
            "wall_time_s": self.wall_time_s,
            "real_time_factor": self.real_time_factor,
            "metrics": self.metrics,
        }
        out.update(self.extra)
        return out


def check_controller(controller: str) -> str:
    """``controller`` if it names an architecture (vehicle_dcc.architectures), else one error line."""
    return architectures.architecture(controller).name


def build_controllers(config: ProjectConfig, controller: str):
    """(central law or None, per-corner guarded laws or None) of the architecture ``controller``."""
    from ..control.registry import build_laws  # noqa: PLC0415

    return build_laws(config, controller)


class _IdealCorner:
    """What the record keeps of one ideal corner per step: no valve, only the force error e_f."""

    __slots__ = tuple(attr for _, attr, _ in COMMAND_FIELDS)

    def __init__(self) -> None:
        for attr in self.__slots__:
            setattr(self, attr, 0.0)
        self.saturated = self.fallback = False
        self.faults = 0


class _ProgressTicker:
    """Calls ``progress(sim_time_s, total_s, wall_s)`` about once per wall-clock second of a run."""

    __slots__ = ("_progress", "_total_s", "start", "_next")

    def __init__(self, progress: Callable[[float, float, float], None] | None, total_s: float) -> None:
        self._progress = progress
        self._total_s = float(total_s)
        self.start = time.perf_counter()
        self._next = self.start + 1.0

    def tick(self, sim_time_s: float) -> None:
        if self._progress is not None:
            now = time.perf_counter()
            if now >= self._next:
                self._progress(sim_time_s, self._total_s, now - self.start)
                self._next = now + 1.0

    def elapsed(self) -> float:
        return time.perf_counter() - self.start


def run_ideal(config: ProjectConfig, scenario, *,
              progress: Callable[[float, float, float], None] | None = None) -> RunResult:
    """Run ``scenario`` on the ideal impedance the DCC emulates (controller "ideal", in process).

    The plant's "ideal" corners are the spring k_eff = K_d/(K_f unit) and damper b_eff = B_d/(K_f unit)
    of ``config.dcc``, and :class:`vehicle_dcc.control.ideal.IdealImpedance` closes the force integral:
    each step it reads every corner's force deviation e_f = F - m_s g (with the offset held so far) and
    returns the offsets -(K_I/K_f) * integral(e_f) the plant holds over the next period. The record has
    the layout of every other run; ``force_error_n`` holds e_f, the valve fields are zero.
    """
    from ..control.ideal import IdealImpedance, emulated_impedance  # noqa: PLC0415
    from ..model.plant import Plant  # noqa: PLC0415
    from .metrics import MetricContext, compute_metrics  # noqa: PLC0415

    stiffness, damping, ratio = emulated_impedance(config)
    plant = Plant(config, scenario, suspension="ideal")
    ideal = IdealImpedance.from_config(config)
    corners = config.vehicle.geometry.ids
    period = config.simulation.control_period_s
    recorder = RunRecorder(corners, period, capacity=plant.total_steps)
    layout = plant.row_layout
    force_offset = next(offset for key, offset, _ in layout if key == "actuator_force_n")
    force_slice = slice(force_offset, force_offset + len(corners))
    static = config.vehicle.corner_static_force_n
    corner_records = [_IdealCorner() for _ in corners]
    ticker = _ProgressTicker(progress, scenario.duration_s)
    while not plant.finished:
        row = plant.log_vector()
        error = row[force_slice] - static
        for corner, e in zip(corner_records, error.tolist()):
            corner.force_error_n = e
        offsets = ideal.update(error)
        recorder.add_vector(row, layout, corner_records)
        plant.advance(offsets)
        ticker.tick(plant.time_s)
    wall = ticker.elapsed()
    record = recorder.finish()
    return RunResult(controller="ideal", scenario=scenario.name, engine="inproc", axles=config.axles,
                     control_period_s=period, steps=record.steps, wall_time_s=wall, record=record,
                     metrics=compute_metrics(record, MetricContext.from_config(config, scenario)),
                     extra={"ideal_impedance": {"stiffness_n_m": stiffness, "damping_n_s_m": damping,
                                                "integral_rate_1_s": ratio}})


def run_inproc(config: ProjectConfig, scenario, controller: str, *,
               progress: Callable[[float, float, float], None] | None = None,
               compiled_loop: bool = True) -> RunResult:
    """Run ``scenario`` with architecture ``controller`` ("hps" | "mpid" | "dcc" or a registered one) here.

    ``progress(sim_time_s, total_s, wall_s)`` is called about once per wall-clock second (at most once per
    block of the compiled loop, 4 simulated seconds). ``compiled_loop`` false steps the Python loop below even where
    the compiled one can run (the same record, bit for bit; the tests compare them).
    """
    from ..control import ReferenceLatency  # noqa: PLC0415
    from ..model.plant import Plant  # noqa: PLC0415
    from .compiled_loop import CompiledLoop  # noqa: PLC0415
    from .metrics import MetricContext, compute_metrics  # noqa: PLC0415

    arch = architectures.architecture(controller)
    plant = Plant(config, scenario, suspension=arch.suspension)
    central, corner_controllers = build_controllers(config, controller)
    corners = config.vehicle.geometry.ids
    # The CAN bus between the central node and the corners (control/mpid.py "Timing"): the references
    # from step k's IMU are applied at step k + mpid.reference_latency_steps, as the graph's servo
    # corners apply them, so both engines stay bit-identical.
    latency = ReferenceLatency(config.mpid.reference_latency_steps, len(corners)) if central is not None else None
    period = config.simulation.control_period_s
    recorder = RunRecorder(corners, period, capacity=plant.total_steps)
    layout = plant.row_layout
    currents = np.zeros(len(corners))
    # The fast path of the step loop above: the same numbers as corner_measurements() / update() /
    # log_row(), read without building per-step objects (CornerController.update_values, plant.sensor_lists,
    # plant.log_vector). The ROS engine steps the object interface and gets identical values.
    ticker = _ProgressTicker(progress, scenario.duration_s)
    laws = None if corner_controllers is None else [c.law for c in corner_controllers]   # inside the guard
    if compiled_loop and CompiledLoop.supports(central, laws):
        # The same loop compiled (sim/compiled_loop.py: the same kernels in the same order), a block of steps
        # per call; laws that are not compiled (the stroke-servo cascade, a user's own) take the loop below.
        loop = CompiledLoop(plant, central, laws, config.mpid.reference_latency_steps)
        while not plant.finished:
            loop.run(recorder, layout, COMPILED_BLOCK_STEPS)
            ticker.tick(plant.time_s)
        loop.finish()
    while not plant.finished:
        if corner_controllers is None:
            recorder.add_vector(plant.log_vector(), layout, None)
            plant.advance(currents)
        else:
            step = plant.step
            cap, rod, stroke, rate = plant.sensor_lists()
            if central is not None:
                references = latency.push(step, central.update(plant.imu_sample()))
                for i, c in enumerate(corner_controllers):
                    currents[i] = c.update_values(step, cap[i], rod[i], stroke[i], rate[i], references[i])
            else:
                for i, c in enumerate(corner_controllers):
                    currents[i] = c.update_values(step, cap[i], rod[i], stroke[i], rate[i])
            recorder.add_vector(plant.log_vector(), layout, corner_controllers)
            plant.advance(currents)
        ticker.tick(plant.time_s)
    wall = ticker.elapsed()
    record = recorder.finish()
    return RunResult(controller=controller, scenario=scenario.name, engine="inproc", axles=config.axles,
                     control_period_s=period, steps=record.steps, wall_time_s=wall, record=record,
                     metrics=compute_metrics(record, MetricContext.from_config(config, scenario)))
