"""The processes of one run: which nodes it starts with which command lines and files, and stopping them.

:func:`plan_nodes` turns a configuration, a scenario and a controller into the list of
:class:`NodeProcess` (plant, corners, central node, logger), each its own OS process with its own log
file; :func:`write_params_file` and :func:`write_scenario_file` write what they read; :class:`CpuMeter`
measures their CPU time; :func:`stop_nodes` ends them (SIGTERM, then SIGKILL), the logger first and alone,
so a recording is finished before the graph it records goes away.
"""
from __future__ import annotations

import functools
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping, Sequence

import yaml

from .. import architectures, topics
from ..control.registry import corner_law_spec
from ..errors import GraphError
from ..model.scenarios import scenario_to_mapping
from ..params import ProjectConfig, node_local_specs
from ..reliability.faults import FaultSpec
from .env import READY_LOG_MARK

STOP_GRACE_S = 10.0
# A logger given SIGTERM finishes its bag (last chunk, summary, metadata.yaml). On a loaded machine
# (load 18 on two cores) that took longer than STOP_GRACE_S beside eight other nodes tearing down DDS,
# and the SIGKILL lost the bag's last chunk: the M-PID bag of one demo test lacked steps 122-149 on
# every topic. So the logger stops first, alone, and gets this long.
LOGGER_STOP_GRACE_S = 60.0

ORCHESTRATOR_NODE = "vehicle_dcc_orchestrator"


@dataclass
class NodeProcess:
    """One node of the run: how to start it and, once started, its process."""

    name: str            # ROS node name
    kind: str            # "plant" | "corner" | "mpid" | "logger"
    target: str          # corner id for corners, else the kind
    argv: list[str]
    log_path: Path
    expected_subscriptions: tuple[str, ...] = ()
    expected_publications: tuple[str, ...] = ()  # with the subscriptions: what the graph must show of it
    process: subprocess.Popen | None = None
    restarts: int = 0
    killed_by_fault: bool = False
    log_offset: int = 0  # size of the (appended) log when this process started

    def start(self, env: dict[str, str]) -> None:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self.log_offset = self.log_path.stat().st_size if self.log_path.exists() else 0
        log = open(self.log_path, "ab")  # noqa: SIM115 - handed to the child; closed below
        try:
            self.process = subprocess.Popen(self.argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                                            stdin=subprocess.DEVNULL, start_new_session=True,
                                            preexec_fn=terminate_with_parent)
        finally:
            log.close()

    @property
    def alive(self) -> bool:
        return self.process is not None and self.process.poll() is None

    @property
    def ready(self) -> bool:
        """This process logged READY_LOG_MARK: built and spinning, so SIGTERM shuts it down cleanly."""
        try:
            with open(self.log_path, "rb") as f:
                f.seek(self.log_offset)
                return READY_LOG_MARK.encode() in f.read()
        except OSError:
            return False

    def log_tail(self, lines: int = 15) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return "(no log)"


def terminate_with_parent() -> None:
    """In the child, before exec: die with the orchestrator if it is killed without its shutdown
    path (Linux PR_SET_PDEATHSIG). SIGKILL, because a node still importing when SIGTERM arrives may
    not exit in time; a killed logger's bag stays readable to its last chunk (bag.recover)."""
    import ctypes  # noqa: PLC0415

    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # 1 = PR_SET_PDEATHSIG


class Terminated(Exception):
    """SIGTERM reached the orchestrator: stop the run like Ctrl-C does."""


def _node_argv(module: str, node_name: str, params_file: Path, *extra_params: str, use_sim_time: bool,
               namespace: str = topics.ROOT_NAMESPACE) -> list[str]:
    argv = [sys.executable, "-m", f"vehicle_dcc.ros.nodes.{module}", "--ros-args", "-r", f"__node:={node_name}",
            "--params-file", str(params_file), "-p", f"use_sim_time:={'true' if use_sim_time else 'false'}"]
    if namespace != topics.ROOT_NAMESPACE:
        # the whole truck moves: every relative topic name resolves under it (vehicle_dcc.topics)
        argv += ["-r", f"__ns:={namespace}"]
        if use_sim_time:
            argv += topics.clock_remap(namespace)  # this truck's simulated time, not another's
    for p in extra_params:
        argv += ["-p", p]
    return argv


def write_params_file(config: ProjectConfig, path: Path) -> Path:
    """The one resolved parameter file every node of the run reads (all sections under ``/**``)."""
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": config.to_nested()}}, sort_keys=False))
    return path


def write_scenario_file(scenario, path: Path) -> Path:
    """The run's scenario as a file the plant node loads: what the caller passed, edits included."""
    from ..model.scenarios import load_scenario  # noqa: PLC0415

    path.write_text(yaml.safe_dump(scenario_to_mapping(scenario), sort_keys=False))
    if replace(load_scenario(path), source=scenario.source) != scenario:
        raise GraphError(f"scenario {scenario.name!r} does not survive being written to {path}")
    return path


def plan_nodes(config: ProjectConfig, scenario_arg: str, controller: str, run_dir: Path, *,
               record: str | None, timing: str, step_timeout_s: float, sensor_faults: Sequence[FaultSpec],
               delay_faults: Sequence[FaultSpec] = (), run_steps: int = 0,
               bus_params: Sequence[str] = (), observers: int = 0, rt_scheduling: bool = False,
               cpu_affinity: Mapping[str, str] | None = None,
               namespace: str = topics.ROOT_NAMESPACE, hold_steps: Sequence[int] = (),
               corner_kills: Sequence[tuple[str, int]] = (),
               corner_restarts: Sequence[tuple[str, int]] = ()) -> list[NodeProcess]:
    """The processes of one run, in start order (the plant last), every one in ``namespace``.

    ``hold_steps``: lockstep steps before whose samples the plant waits for the orchestrator to carry out
    the run's kill faults (vehicle_dcc.ros.nodes.holds); the plant then also subscribes to
    ``topics.FAULTS_CARRIED_OUT``. ``corner_kills``, ``corner_restarts``: (corner, step) of each corner killed
    or restarted in the hold before that step (one of ``hold_steps``): the plant holds its valve at null from
    there, or takes it back into the lockstep there.
    The expected endpoints are fully qualified, as the graph shows them."""
    from . import rt_sched  # noqa: PLC0415

    ns = topics.validate_namespace(namespace)

    def full(*names: str) -> tuple[str, ...]:
        return tuple(topics.resolve(n, ns) for n in names)

    argv = functools.partial(_node_argv, namespace=ns)

    def sched(kind: str, name: str) -> list[str]:
        """The real-time scheduling parameters of one node (vehicle_dcc.ros.rt_sched), if asked for."""
        priority = rt_sched.PRIORITIES.get(kind, 0) if rt_scheduling else 0
        cpus = (cpu_affinity or {}).get(kind, "")
        if not priority and not cpus:
            return []
        sending = [f"rt_sending_priority:={rt_sched.PLANT_SENDING_PRIORITY}"] if kind == "plant" and priority else []
        return [f"rt_priority:={priority}", *sending, *([f"cpu_affinity:={cpus}"] if cpus else []),  # rcl refuses an empty value
                f"rt_report_file:={(run_dir / f'sched_{name}.json').resolve()}"]

    delays: dict[str, list[str]] = {}
    for spec in delay_faults:  # one late answer, by default twice the plant's lockstep timeout
        late_s = spec.delay_s if spec.delay_s is not None else 2.0 * float(step_timeout_s)
        delays[spec.target] = [f"delay_at_s:={float(spec.time_s)}", f"delay_s:={float(late_s)}"]
    params = write_params_file(config, run_dir / "params.yaml")
    # Readers outside the control loop every controller's writers must have matched before it answers.
    recorders = (1 if record else 0) + int(observers)
    logs = run_dir / "logs"
    corners = config.vehicle.geometry.ids
    nodes: list[NodeProcess] = []
    if record:
        nodes.append(NodeProcess(
            topics.LOGGER_NODE, "logger", "logger",
            argv("imu_logger", topics.LOGGER_NODE, params, f"output:={Path(record).resolve()}",
                       f"scenario:={scenario_arg}", f"controller:={controller}",
                       f"stats_file:={(run_dir / 'logger_stats.json').resolve()}",
                       # The logger stamps receive times in simulated time, as rosbag2 does under use_sim_time,
                       # but from the /clock it records (receive_time:=clock): use_sim_time's time source
                       # would take every /clock sample a second time, deserialized, one delivery a step more.
                       "receive_time:=clock", use_sim_time=False),
            logs / f"{topics.LOGGER_NODE}.log", expected_subscriptions=full(topics.IMU)))
    arch = architectures.architecture(controller)
    if arch.active:
        mode = arch.corner_law   # the corner node's mode parameter: the registered corner law it runs
        follows = corner_law_spec(mode).takes_reference
        # A servo corner must give up on a missing reference (answering with FAULT_REFERENCE_LOST) before
        # the plant gives up on the corner: otherwise, with step_timeout_s below the corner's 2 s, the plant
        # declares every corner lost while the central node is gone and then steps without waiting for any,
        # and a restarted central node's references reach corners that are steps behind: all "stale"
        # (the issue-8 leftover, measured in docs/reliability.md).
        corner_timeout_s = node_local_specs("corner_controller")["reference_timeout_s"].default
        reference_timeout = ([f"reference_timeout_s:={min(corner_timeout_s, 0.5 * float(step_timeout_s))}"]
                             if follows else [])
        # In real time the plant does not wait for a late answer, so a servo corner does not wait for a late
        # reference either: it applies the newest it has and counts it (corner_controller, late_reference).
        # In lockstep it waits, which keeps the run bit-identical to the in-process engine.
        if follows and timing == "realtime":
            reference_timeout.append("late_reference:=hold")
        # In real time a controller takes only its newest sensor sample (nodes.common.NEWEST_SAMPLE_QOS).
        newest = ["newest_sample_only:=true"] if timing == "realtime" else []
        for corner in corners:
            name = topics.node_name_corner(corner)
            subs = [topics.corner_pressure(corner), topics.corner_stroke(corner)]
            if follows:
                subs.append(topics.corner_stroke_reference(corner))
            nodes.append(NodeProcess(name, "corner", corner,
                                     argv("corner_controller", name, params, f"corner:={corner}",
                                                f"mode:={mode}", *delays.get(corner, ()), f"run_steps:={run_steps}",
                                                *reference_timeout, *newest,
                                                f"recorders:={recorders}", f"observers:={int(observers)}",
                                                f"stats_file:={(run_dir / f'corner_stats_{corner}.json').resolve()}",
                                                *sched("corner", name),
                                                # time comes from the sensor stamps: no /clock reader
                                                *bus_params, use_sim_time=False),
                                     logs / f"{name}.log", expected_subscriptions=full(*subs),
                                     expected_publications=full(topics.corner_valve_current(corner))))
    if arch.centralized:
        nodes.append(NodeProcess(topics.MPID_NODE, "mpid", "mpid",
                                 argv("mpid_controller", topics.MPID_NODE, params, f"law:={arch.central_law}",
                                      *delays.get("mpid", ()),
                                      *(["newest_sample_only:=true"] if timing == "realtime" else []),
                                      *sched("mpid", topics.MPID_NODE),
                                            f"recorders:={recorders}", f"observers:={int(observers)}", *bus_params,
                                            use_sim_time=False),  # time comes from the IMU stamps
                                 logs / f"{topics.MPID_NODE}.log", expected_subscriptions=full(topics.IMU)))
    fault_list = "[" + ", ".join(f'"{f}"' for f in sensor_faults) + "]" if sensor_faults else '[""]'
    holds = sorted({int(k) for k in hold_steps})
    plant_subs = [topics.corner_valve_current(c) for c in corners] if arch.active else []
    if holds:
        plant_subs.append(topics.FAULTS_CARRIED_OUT)
    nodes.append(NodeProcess(
        topics.PLANT_NODE, "plant", "plant",
        argv("plant_sim", topics.PLANT_NODE, params, f"scenario:={scenario_arg}", f"controller:={controller}",
                   f"timing:={timing}", f"step_timeout_s:={float(step_timeout_s)}",
                   f"result_path:={(run_dir / 'result').resolve()}", f"faults:={fault_list}",
                   f"logger_attached:={'true' if record else 'false'}", f"observers:={int(observers)}",
                   "progress_subscribers:=1", *sched("plant", topics.PLANT_NODE),
                   *([f"hold_at_steps:=[{', '.join(str(k) for k in holds)}]"] if holds else []),
                   *[f"{name}:=[" + ", ".join(f'"{c}@{int(k)}"' for c, k in pairs) + "]"
                     for name, pairs in (("corner_kills", corner_kills), ("corner_restarts", corner_restarts)) if pairs],
                   use_sim_time=False),  # progress_subscribers: the orchestrator
        logs / f"{topics.PLANT_NODE}.log",
        expected_subscriptions=full(*plant_subs),
        expected_publications=full(topics.PLANT_PROGRESS)))
    return nodes


_CLOCK_TICK_S = 1.0 / os.sysconf("SC_CLK_TCK")


def process_cpu_s(pid: int) -> float | None:
    """User + system CPU time of process ``pid`` so far (every thread), from /proc; None once it is gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            fields = f.read().rsplit(b")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) * _CLOCK_TICK_S  # utime, stime (fields 14 and 15)


class CpuMeter:
    """CPU per simulated step of every process of the run over the steady part (step 1 to the last
    progress sample): /proc of each child and os.times() of the orchestrator, read whenever the plant's
    progress moves. A process restarted mid-run is measured from its restart on."""

    def __init__(self, nodes: Sequence[NodeProcess], period_s: float) -> None:
        self.nodes = nodes
        self.period_s = period_s
        self.first: dict[str, tuple[float, float]] = {}  # name -> (sim time, cpu)
        self.last: dict[str, tuple[float, float]] = {}
        self._pids: dict[str, int] = {}

    def sample(self, sim_t: float) -> None:
        if sim_t <= 0.0:
            return
        times = os.times()
        readings = {ORCHESTRATOR_NODE: times.user + times.system}
        for n in self.nodes:
            if n.process is None or n.kind == "plant":
                continue  # the plant measures itself (its result's "phases"), to its last step
            cpu = process_cpu_s(n.process.pid)
            if cpu is None:
                continue
            if self._pids.get(n.name) != n.process.pid:
                self._pids[n.name] = n.process.pid
                self.first.pop(n.name, None)
            readings[n.name] = cpu
        for name, cpu in readings.items():
            self.first.setdefault(name, (sim_t, cpu))
            self.last[name] = (sim_t, cpu)

    def per_step_s(self) -> dict[str, float]:
        out = {}
        for name, (t0, c0) in self.first.items():
            t1, c1 = self.last[name]
            steps = round((t1 - t0) / self.period_s)
            if steps > 0:
                out[name] = (c1 - c0) / steps
        return out


def stop_nodes(nodes: Sequence[NodeProcess], events: list[dict] | None = None, end_time_s: float = 0.0) -> None:
    """Stop every live process with SIGTERM (nodes finish their recordings on it), the loggers first and
    alone (LOGGER_STOP_GRACE_S), then the rest (STOP_GRACE_S); SIGKILL what outlives its grace. A killed
    logger is appended to ``events`` (kind ``stop_killed``, at ``end_time_s``), so a run that lost a
    bag's tail says why; a controller killed after the run has nothing left to lose."""
    loggers = [n for n in nodes if n.kind == "logger"]
    others = [n for n in nodes if n.kind != "logger"]
    _terminate(loggers, LOGGER_STOP_GRACE_S, events, end_time_s)
    _terminate(others, STOP_GRACE_S, None, end_time_s)


def _terminate(nodes: Sequence[NodeProcess], grace_s: float, events: list[dict] | None, end_time_s: float) -> None:
    for n in nodes:
        if n.alive:
            try:
                os.killpg(n.process.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + grace_s
    for n in nodes:
        if n.process is None:
            continue
        try:
            n.process.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            try:
                os.killpg(n.process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            n.process.wait()
            if events is not None:
                events.append({"kind": "stop_killed", "where": n.target, "time_s": end_time_s,
                               "detail": f"{n.name} did not exit within {grace_s:g} s of SIGTERM and was killed"})


def bus_params(impairment) -> list[str]:
    if impairment is None or impairment.is_ideal:
        return []
    return [f"bus_delay_cycles:={impairment.delay_cycles}", f"bus_jitter_cycles:={impairment.jitter_cycles}",
            f"bus_loss_probability:={float(impairment.loss_prob)}", f"bus_seed:={impairment.seed}"]
