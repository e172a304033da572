"""In-process engine: plant and controllers stepped in one loop, plus the record both engines share.

The step loop is the contract the ROS graph reproduces message for message (team brief):

    meas = plant.corner_measurements(); imu = plant.imu_sample()
    refs = mpid.update(imu)                       # M-PID only
    cmds = [ctrl_i.update(meas_i, ref_i)]         # one controller per corner, own data only
    recorder.add(plant.log_row(), cmds)
    plant.advance(currents)

:class:`RunRecorder` is the core collector the ROS plant node also uses, so both engines build the
very same :class:`RunRecord` and :func:`vehicle_dcc.metrics.compute_metrics` sees identical input.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .errors import ConfigError
from .params import ProjectConfig
from .signals import CornerCommand

CONTROLLERS = ("hps", "mpid", "dcc")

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


class RunRecorder:
    """Collects ``plant.log_row()`` dicts and the step's corner commands; builds a :class:`RunRecord`.

    With no controller (HPS) pass ``commands=None``: currents are recorded as zeros.
    """

    def __init__(self, corners: tuple[str, ...], control_period_s: float) -> None:
        self.corners = tuple(corners)
        self.control_period_s = float(control_period_s)
        self._rows: list[dict[str, Any]] = []
        self._commands: list[tuple] = []

    def add(self, row: dict[str, Any], commands: list[CornerCommand] | None) -> None:
        self._rows.append(row)
        self._commands.append(tuple(commands) if commands is not None else None)

    def __len__(self) -> int:
        return len(self._rows)

    def finish(self) -> RunRecord:
        if not self._rows:
            raise ConfigError("the run recorded no steps (scenario duration shorter than one control period?)")
        signals: dict[str, np.ndarray] = {}
        for key in self._rows[0]:
            signals[key] = np.array([row[key] for row in self._rows], dtype=np.float64)
        n = len(self.corners)
        for key, attr, dtype in COMMAND_FIELDS:
            signals[key] = np.array(
                [[getattr(c, attr) for c in cmds] if cmds is not None else [0] * n for cmds in self._commands],
                dtype=dtype)
        return RunRecord(self.corners, self.control_period_s, signals)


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
    if controller not in CONTROLLERS:
        raise ConfigError(f"controller = {controller!r}: one of {', '.join(CONTROLLERS)}")
    return controller


def build_controllers(config: ProjectConfig, controller: str):
    """(central M-PID or None, per-corner controllers or None) for a controller name."""
    from .control import CornerController, MpidController  # noqa: PLC0415

    check_controller(controller)
    corners = config.vehicle.geometry.ids
    if controller == "hps":
        return None, None
    mode = "servo" if controller == "mpid" else "dcc"
    central = MpidController(config) if controller == "mpid" else None
    return central, [CornerController(c, config, mode) for c in corners]


def run_inproc(config: ProjectConfig, scenario, controller: str, *,
               progress: Callable[[float, float, float], None] | None = None) -> RunResult:
    """Run ``scenario`` with ``controller`` ("hps" | "mpid" | "dcc") in this process.

    ``progress(sim_time_s, total_s, wall_s)`` is called about once per wall-clock second.
    """
    from .metrics import compute_metrics  # noqa: PLC0415
    from .plant import Plant  # noqa: PLC0415

    check_controller(controller)
    plant = Plant(config, scenario, suspension="passive" if controller == "hps" else "active")
    central, corner_controllers = build_controllers(config, controller)
    corners = config.vehicle.geometry.ids
    period = config.simulation.control_period_s
    recorder = RunRecorder(corners, period)
    total_s = float(scenario.duration_s)
    zeros = np.zeros(len(corners))
    currents = np.zeros(len(corners))
    start = time.perf_counter()
    next_report = start + 1.0
    while not plant.finished:
        measurements = plant.corner_measurements()
        imu = plant.imu_sample()
        if corner_controllers is None:
            recorder.add(plant.log_row(), None)
            plant.advance(zeros)
        else:
            if central is not None:
                references = central.update(imu)
                commands = [c.update(m, r) for c, m, r in zip(corner_controllers, measurements, references)]
            else:
                commands = [c.update(m) for c, m in zip(corner_controllers, measurements)]
            for i, command in enumerate(commands):
                currents[i] = command.current_a
            recorder.add(plant.log_row(), commands)
            plant.advance(currents)
        if progress is not None:
            now = time.perf_counter()
            if now >= next_report:
                progress(plant.time_s, total_s, now - start)
                next_report = now + 1.0
    wall = time.perf_counter() - start
    record = recorder.finish()
    return RunResult(controller=controller, scenario=scenario.name, engine="inproc", axles=config.axles,
                     control_period_s=period, steps=record.steps, wall_time_s=wall, record=record,
                     metrics=compute_metrics(record))
