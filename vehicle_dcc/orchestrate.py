"""Starts, watches and stops the ROS 2 node graph of one run: the importable orchestration API.

``run_ros(config, scenario, controller, ...)`` is what ``vehicle-dcc simulate --engine ros``
calls, and what a user scripts::

    from vehicle_dcc.orchestrate import run_ros
    result = run_ros(load_config(), load_scenario("convex10"), "dcc", record="out/bag")
    print(result.metrics["body_accel_rms"], result.extra["graph"])

Every node is its own OS process with its own log file. The run gets its own DDS domain with
localhost-only discovery. The orchestrator waits on the ROS graph (nodes discovered, their
subscriptions up), never on sleeps; it follows the plant's low-rate ``/plant/progress`` (not the
per-step ``/clock``, which no node but the logger reads) for progress and for the times of
injected kill faults; it reads the graph of every node while the plant runs; and on the end of
the run, an error or Ctrl-C it stops every process it started (SIGTERM, which finishes
recordings, then SIGKILL for a process that does not leave): no orphans.

No physics runs here: the plant node writes the core RunRecord, from which the same
:func:`vehicle_dcc.metrics.compute_metrics` as in-process gives the metrics.
"""
from __future__ import annotations

import functools
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
import yaml

from . import rt_sched, topics
from .engine import RunRecord, RunResult, check_controller, recover_record
from .errors import ConfigError, GraphError
from .faults import FaultSpec, parse_faults
from .params import ProjectConfig
from .secoc import KEY_ENV, new_run_key
from .ros_env import PROFILES_ENV, READY_LOG_MARK, DomainClaim, discovery_profile, isolated_environment
from .scenarios import scenario_to_mapping  # moved to scenarios.py (the logger needs it too); still importable here

STOP_GRACE_S = 10.0
# A logger given SIGTERM finishes its bag (last chunk, summary, metadata.yaml). On a loaded machine
# (load 18 on two cores) that took longer than STOP_GRACE_S beside eight other nodes tearing down DDS,
# and the SIGKILL lost the bag's last chunk: the M-PID bag of one demo test lacked steps 122-149 on
# every topic. So the logger stops first, alone, and gets this long.
LOGGER_STOP_GRACE_S = 60.0
# After a plant crash the controllers stay up at least this long, and until each corner's stats file shows
# its sensor watchdog fired (written after its null command went out), so their safe output is observable.
PLANT_LOSS_WATCH_S = 2.0
GRAPH_TIMEOUT_S = 120.0
ORCHESTRATOR_NODE = "vehicle_dcc_orchestrator"
GRAPH_READ_WINDOW_S = 10.0  # wall time the orchestrator keeps reading an incomplete graph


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


class _Terminated(Exception):
    """SIGTERM reached the orchestrator: stop the run like Ctrl-C does."""


def _node_argv(module: str, node_name: str, params_file: Path, *extra_params: str, use_sim_time: bool,
               namespace: str = topics.ROOT_NAMESPACE) -> list[str]:
    argv = [sys.executable, "-m", f"vehicle_dcc.nodes.{module}", "--ros-args", "-r", f"__node:={node_name}",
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
    from .scenarios import load_scenario  # noqa: PLC0415

    path.write_text(yaml.safe_dump(scenario_to_mapping(scenario), sort_keys=False))
    if replace(load_scenario(path), source=scenario.source) != scenario:
        raise GraphError(f"scenario {scenario.name!r} does not survive being written to {path}")
    return path


def plan_nodes(config: ProjectConfig, scenario_arg: str, controller: str, run_dir: Path, *,
               record: str | None, timing: str, step_timeout_s: float, sensor_faults: Sequence[FaultSpec],
               delay_faults: Sequence[FaultSpec] = (), run_steps: int = 0,
               bus_params: Sequence[str] = (), observers: int = 0, rt_scheduling: bool = False,
               cpu_affinity: Mapping[str, str] | None = None,
               namespace: str = topics.ROOT_NAMESPACE) -> list[NodeProcess]:
    """The processes of one run, in start order (the plant last), every one in ``namespace``.

    The expected endpoints are fully qualified, as the graph shows them."""
    from . import rt_sched  # noqa: PLC0415

    ns = topics.validate_namespace(namespace)

    def full(*names: str) -> tuple[str, ...]:
        return tuple(topics.resolve(n, ns) for n in names)

    argv = functools.partial(_node_argv, namespace=ns)

    def sched(kind: str, name: str) -> list[str]:
        """The real-time scheduling parameters of one node (vehicle_dcc.rt_sched), if asked for."""
        priority = rt_sched.PRIORITIES.get(kind, 0) if rt_scheduling else 0
        cpus = (cpu_affinity or {}).get(kind, "")
        if not priority and not cpus:
            return []
        return [f"rt_priority:={priority}", *([f"cpu_affinity:={cpus}"] if cpus else []),  # rcl refuses an empty value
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
    if controller != "hps":
        mode = "servo" if controller == "mpid" else "dcc"
        # A servo corner must give up on a missing reference (answering with FAULT_REFERENCE_LOST) before
        # the plant gives up on the corner: otherwise, with step_timeout_s below the corner's 2 s, the plant
        # declares every corner lost while the central node is gone and then steps without waiting for any,
        # and a restarted central node's references reach corners that are steps behind: all "stale"
        # (the issue-8 leftover, measured in docs/reliability.md).
        reference_timeout = [f"reference_timeout_s:={min(2.0, 0.5 * float(step_timeout_s))}"] if mode == "servo" else []
        for corner in corners:
            name = topics.node_name_corner(corner)
            subs = [topics.corner_pressure(corner), topics.corner_stroke(corner)]
            if mode == "servo":
                subs.append(topics.corner_stroke_reference(corner))
            nodes.append(NodeProcess(name, "corner", corner,
                                     argv("corner_controller", name, params, f"corner:={corner}",
                                                f"mode:={mode}", *delays.get(corner, ()), f"run_steps:={run_steps}",
                                                *reference_timeout,
                                                f"recorders:={recorders}", f"observers:={int(observers)}",
                                                f"stats_file:={(run_dir / f'corner_stats_{corner}.json').resolve()}",
                                                *sched("corner", name),
                                                # time comes from the sensor stamps: no /clock reader
                                                *bus_params, use_sim_time=False),
                                     logs / f"{name}.log", expected_subscriptions=full(*subs),
                                     expected_publications=full(topics.corner_valve_current(corner))))
    if controller == "mpid":
        nodes.append(NodeProcess(topics.MPID_NODE, "mpid", "mpid",
                                 argv("mpid_controller", topics.MPID_NODE, params, *delays.get("mpid", ()),
                                      *sched("mpid", topics.MPID_NODE),
                                            f"recorders:={recorders}", f"observers:={int(observers)}", *bus_params,
                                            use_sim_time=False),  # time comes from the IMU stamps
                                 logs / f"{topics.MPID_NODE}.log", expected_subscriptions=full(topics.IMU)))
    fault_list = "[" + ", ".join(f'"{f}"' for f in sensor_faults) + "]" if sensor_faults else '[""]'
    nodes.append(NodeProcess(
        topics.PLANT_NODE, "plant", "plant",
        argv("plant_sim", topics.PLANT_NODE, params, f"scenario:={scenario_arg}", f"controller:={controller}",
                   f"timing:={timing}", f"step_timeout_s:={float(step_timeout_s)}",
                   f"result_path:={(run_dir / 'result').resolve()}", f"faults:={fault_list}",
                   f"logger_attached:={'true' if record else 'false'}", f"observers:={int(observers)}",
                   "progress_subscribers:=1", *sched("plant", topics.PLANT_NODE),
                   use_sim_time=False),  # progress_subscribers: the orchestrator
        logs / f"{topics.PLANT_NODE}.log",
        expected_subscriptions=full(*(topics.corner_valve_current(c) for c in corners)) if controller != "hps" else (),
        expected_publications=full(topics.PLANT_PROGRESS)))
    return nodes


@dataclass
class _Watcher:
    """The orchestrator's own ROS node: follows the plant's low-rate progress and reads the graph."""

    domain_id: int
    namespace: str = topics.ROOT_NAMESPACE  # the run's: the watcher lives there too and reads only its nodes
    sim_time_s: float = 0.0
    progress_messages: int = 0
    context: object = None
    node: object = None
    executor: object = None
    graph: dict = field(default_factory=dict)

    def __enter__(self) -> "_Watcher":
        import rclpy  # noqa: PLC0415
        from rclpy.context import Context  # noqa: PLC0415
        from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415
        from rosgraph_msgs.msg import Clock  # noqa: PLC0415

        from .nodes.common import CLOCK_QOS  # noqa: PLC0415

        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.node = rclpy.create_node(ORCHESTRATOR_NODE, context=self.context, namespace=self.namespace,
                                      enable_rosout=False, start_parameter_services=False)
        self.node.create_subscription(Clock, topics.PLANT_PROGRESS, self._on_progress, CLOCK_QOS)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        return self

    def __exit__(self, *exc) -> None:
        import rclpy  # noqa: PLC0415

        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def _on_progress(self, msg) -> None:
        self.sim_time_s = msg.clock.sec + msg.clock.nanosec * 1e-9
        self.progress_messages += 1

    def spin(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` for work, then run whatever else is ready."""
        self.executor.spin_once(timeout_sec=timeout_s)
        for _ in range(100):
            before = self.progress_messages
            self.executor.spin_once(timeout_sec=0.0)
            if self.progress_messages == before:
                break

    def node_names(self) -> set[str]:
        return {name for name, ns in self.node.get_node_names_and_namespaces() if ns == self.namespace}

    def subscriptions_of(self, name: str) -> list[str]:
        try:
            return sorted(t for t, _ in self.node.get_subscriber_names_and_types_by_node(name, self.namespace))
        except Exception:  # noqa: BLE001 - the node left the graph between the two calls
            return []

    def publications_of(self, name: str) -> list[str]:
        try:
            return sorted(t for t, _ in self.node.get_publisher_names_and_types_by_node(name, self.namespace))
        except Exception:  # noqa: BLE001
            return []

    def read_graph(self, names: Sequence[str]) -> dict:
        hidden = {"/rosout", "/parameter_events"}
        graph = {}
        for name in names:
            graph[name] = {"subscriptions": [t for t in self.subscriptions_of(name) if t not in hidden],
                           "publications": [t for t in self.publications_of(name) if t not in hidden]}
        return graph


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


def _stop(nodes: Sequence[NodeProcess], events: list[dict] | None = None, end_time_s: float = 0.0) -> None:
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


def load_record(path: Path) -> RunRecord:
    with np.load(path, allow_pickle=False) as data:
        corners = tuple(str(c) for c in data["corners"])
        period = float(data["control_period_s"])
        signals = {k: data[k] for k in data.files if k not in ("corners", "control_period_s")}
    return RunRecord(corners, period, signals)


def _spilled_note(prefix: Path) -> str:
    """Where a plant that died left the steps it had flushed, for the error message."""
    try:
        steps = recover_record(prefix).steps
    except ConfigError:
        return ""
    return (f"\nthe plant's record of steps 0..{steps - 1} survived in {prefix}.*; "
            "read it with vehicle_dcc.engine.recover_record")


def run_ros(config: ProjectConfig, scenario, controller: str, *, record: str | os.PathLike | None = None,
            faults: Sequence[str] = (), progress: Callable[[float, float, float], None] | None = None,
            timing: str = "lockstep", step_timeout_s: float = 5.0, run_dir: str | os.PathLike | None = None,
            domain_id: int | None = None, authenticate: bool = True, impairment=None, process_env: Mapping[str, str] | None = None,
            process_prefix: Callable[[str, str], Sequence[str]] | None = None, observers: int = 0,
            rt_scheduling: bool = False, cpu_affinity: Mapping[str, str] | None = None,
            namespace: str = topics.ROOT_NAMESPACE) -> RunResult:
    """Run ``scenario`` with ``controller`` on the ROS 2 graph; the result matches ``run_inproc``'s.

    ``record``: bag directory for imu_logger (None: no logger). ``faults``: ``--inject-fault``
    specs (vehicle_dcc.faults). ``timing``: "lockstep" or "realtime". ``run_dir``: where the
    parameter file, the logs and the plant's record go, kept after the run (default: a new temporary
    folder, removed when the run succeeds; ``extra["run_dir"]`` is then None). ``progress(sim_s,
    total_s, wall_s)``: called about once a second; ``sim_s / wall_s`` is the rate the plant steps at
    (measured from its first progress report, so node start-up does not count), the figure the
    result's ``real_time_factor`` gives for the whole run.
    ``domain_id``: the DDS domain (default: ``ROS_DOMAIN_ID`` if set, else a free one); either way the
    run claims it (vehicle_dcc.ros_env.DomainClaim) and fails clearly if another run holds it.
    ``authenticate``: sign and verify the centralized stroke references (vehicle_dcc.secoc).
    ``impairment``: a :class:`vehicle_dcc.impairment.BusImpairment` applied by every receiver of a
    shared-bus control stream (M-PID's IMU input, the corners' stroke references). DCC corners
    receive nothing from the bus, so it cannot touch them.
    ``process_env``: extra environment of every node process, applied over the run's isolation
    settings (e.g. a Fast DDS profile and a discovery range for wire measurements).
    ``process_prefix(kind, target)``: a command prefix per node process (e.g. ``ip netns exec NS``
    to run a corner in its own network namespace); kind and target as in :class:`NodeProcess`.
    ``observers``: processes outside the run that read every plant topic (a traffic meter): the
    plant waits until each of its publishers has matched them too before the first step.
    ``rt_scheduling``: SCHED_FIFO priorities per node kind (vehicle_dcc.rt_sched.PRIORITIES), applied by
    each node once its part of the graph is up; ``cpu_affinity``: CPUs per node kind (``plant``,
    ``corner``, ``mpid``), e.g. ``{"plant": "0", "corner": "1"}``. What each node got, or why it was
    refused, is in ``extra["scheduling"]``.
    ``namespace``: the ROS namespace of every node of the run (``/truck2``; default the root), so
    two trucks run on one domain without meeting (vehicle_dcc.topics). The graph in ``extra`` and
    the bag then hold the fully qualified names (``/truck2/corner/l1/pressure``).
    """
    namespace = topics.validate_namespace(namespace)
    if cpu_affinity:
        from . import rt_sched  # noqa: PLC0415

        for kind, cpus in cpu_affinity.items():
            if kind not in rt_sched.PRIORITIES:
                raise ConfigError(f"cpu affinity for {kind!r}: the node kinds are {', '.join(rt_sched.PRIORITIES)}")
            rt_sched.parse_affinity(cpus)
    if isinstance(observers, bool) or not isinstance(observers, int) or observers < 0:
        raise ConfigError(f"observers = {observers!r}: a whole number >= 0")
    check_controller(controller)
    specs = parse_faults(list(faults), config.axles)
    run_path = Path(run_dir) if run_dir is not None else Path(tempfile.mkdtemp(prefix="vehicle_dcc_run_"))
    run_path.mkdir(parents=True, exist_ok=True)
    if domain_id is None and os.environ.get("ROS_DOMAIN_ID"):
        domain_id = os.environ["ROS_DOMAIN_ID"]
    # SIGTERM (e.g. `timeout`, a CI runner) must stop the children like Ctrl-C: Python's default
    # would end this process at once and skip the shutdown in _run_ros_on_domain.
    restore = None
    if threading.current_thread() is threading.main_thread():
        def on_sigterm(signum, frame):
            raise _Terminated()
        restore = signal.signal(signal.SIGTERM, on_sigterm)
    try:
        with DomainClaim(domain_id, namespace=namespace) as claim:
            result = _run_ros_on_domain(claim.domain_id, config, scenario, controller, specs, run_path, record=record,
                                        progress=progress, timing=timing, step_timeout_s=step_timeout_s,
                                        authenticate=authenticate, impairment=impairment, process_env=process_env,
                                        process_prefix=process_prefix, observers=observers,
                                        rt_scheduling=rt_scheduling, cpu_affinity=cpu_affinity,
                                        namespace=namespace)
        if run_dir is None:
            # The temporary run folder (parameter and scenario files, logs, the plant's record: ~3.7 MB
            # per 20 s run) has served its purpose once the result is in memory. A run that fails keeps
            # it (the error names the logs in it), and so does a run whose recording has gaps: the
            # logger's log and stats are what tells why (the incomplete-recording line names the folder).
            if result.extra.get("recording", {}).get("complete", True):
                shutil.rmtree(run_path, ignore_errors=True)
                result.extra["run_dir"] = None
        return result
    except _Terminated:
        raise GraphError("the run was terminated (SIGTERM); every node was stopped") from None
    finally:
        if restore is not None:
            signal.signal(signal.SIGTERM, restore)


def _run_ros_on_domain(domain_id: int, config: ProjectConfig, scenario, controller: str, specs, run_path: Path, *,
                       record, progress, timing, step_timeout_s, authenticate, impairment, process_env,
                       process_prefix, observers, namespace, rt_scheduling=False, cpu_affinity=None) -> RunResult:
    from .metrics import compute_metrics  # noqa: PLC0415

    env = isolated_environment(domain_id)
    env.update(process_env or {})
    # The run's SecOC key reaches only the processes that sign or verify references.
    control_env = dict(env, **{KEY_ENV: new_run_key().hex()}) if authenticate else env
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    # The orchestrator's own participant re-announces like the nodes' (ros_env.discovery_profile): the plant
    # waits for it on /plant/progress. Fast DDS reads the variable when this process's first participant
    # is made, so in a process that made one before (a test session) this comes too late, and only the
    # nodes have the profile.
    # Only our own profile: a process_env profile (a wire measurement's) is for that run's nodes alone.
    if PROFILES_ENV not in os.environ and discovery_profile() is not None:
        os.environ[PROFILES_ENV] = str(discovery_profile())
    scenario_arg = str(write_scenario_file(scenario, run_path / "scenario.yaml").resolve())
    nodes = plan_nodes(config, scenario_arg, controller, run_path, record=str(record) if record else None,
                       timing=timing, step_timeout_s=step_timeout_s,
                       sensor_faults=[s for s in specs if s.is_sensor_fault],
                       delay_faults=[s for s in specs if s.kind == "delay"],
                       # as Plant counts them: the corners' watchdogs stay quiet after the last step
                       run_steps=int(round(scenario.duration_s / config.simulation.control_period_s)),
                       bus_params=_bus_params(impairment), observers=observers, rt_scheduling=rt_scheduling,
                       cpu_affinity=cpu_affinity, namespace=namespace)
    if process_prefix is not None:
        for n in nodes:
            n.argv = [*process_prefix(n.kind, n.target), *n.argv]
    kill_faults = sorted((s for s in specs if s.kind == "kill"), key=lambda s: s.time_s)
    by_target = {n.target: n for n in nodes}
    plant = by_target["plant"]
    events: list[dict] = []
    graph: dict = {}
    started = time.monotonic()
    cpu = CpuMeter(nodes, config.simulation.control_period_s)
    plant_started_at = plant_exited_at = None
    stolen_at_start = stolen_at_end = None
    try:
        with _Watcher(domain_id, namespace) as watcher:
            for n in nodes[:-1]:
                n.start(control_env if n.kind in ("corner", "mpid") else env)
            _wait_for_nodes(watcher, nodes[:-1])
            plant_started_at = time.monotonic()
            stolen_at_start = rt_sched.stolen_s()
            plant.start(env)
            graph_due = True
            graph_read_since = 0.0
            pending_restarts: list[tuple[float, NodeProcess]] = []
            next_progress = time.monotonic() + 1.0
            sim_t_seen = 0.0
            first_progress: tuple[float, float] | None = None  # (wall, sim) of the plant's first progress report
            while plant.alive:
                watcher.spin(0.05)
                now = time.monotonic()
                if watcher.sim_time_s != sim_t_seen:
                    cpu.sample(watcher.sim_time_s)
                    sim_t_seen = watcher.sim_time_s
                sim_t = watcher.sim_time_s
                # Read the graph from the plant's ready line on until it shows every node with its
                # expected endpoints. Reads are merged: a short run can end between two reads, and a
                # node that is shutting down shows no endpoints, which must not erase what it had.
                if graph_due and (sim_t > 0.0 or plant.ready):
                    graph = _merge_graphs(graph, watcher.read_graph([n.name for n in nodes] + [ORCHESTRATOR_NODE]))
                    graph_read_since = graph_read_since or now
                    # a node that never shows all it should (killed early) is not read for all the run
                    graph_due = not _graph_shows(graph, nodes) and now - graph_read_since < GRAPH_READ_WINDOW_S
                while kill_faults and sim_t >= kill_faults[0].time_s:
                    spec = kill_faults.pop(0)
                    victim = by_target[spec.target] if spec.target in by_target else None
                    if victim is None or not victim.alive:
                        events.append({"kind": "fault_skipped", "where": spec.target, "time_s": sim_t,
                                       "detail": f"{spec}: no such live process in this run"})
                        continue
                    os.killpg(victim.process.pid, signal.SIGKILL)
                    victim.process.wait()
                    victim.killed_by_fault = True
                    events.append({"kind": "killed", "where": spec.target, "time_s": sim_t,
                                   "detail": f"{spec}: SIGKILL {victim.name}", "wall_monotonic_s": time.monotonic()})
                    if spec.restart_after_s is not None:
                        pending_restarts.append((now + spec.restart_after_s, victim))
                for due, victim in list(pending_restarts):
                    if now >= due:
                        pending_restarts.remove((due, victim))
                        victim.restarts += 1
                        victim.killed_by_fault = False
                        victim.start(control_env if victim.kind in ("corner", "mpid") else env)
                        events.append({"kind": "restarted", "where": victim.target, "time_s": watcher.sim_time_s,
                                       "detail": f"{victim.name} started again", "wall_monotonic_s": time.monotonic()})
                for n in nodes[:-1]:
                    if n.process is not None and not n.alive and not n.killed_by_fault and \
                            not any(v is n for _, v in pending_restarts) and \
                            not any(e.get("where") == n.target and e["kind"] == "exited" for e in events):
                        events.append({"kind": "exited", "where": n.target, "time_s": sim_t,
                                       "detail": f"{n.name} exited with code {n.process.returncode}"})
                if watcher.progress_messages and first_progress is None:
                    first_progress = (now, sim_t)
                if progress is not None and now >= next_progress and first_progress is not None \
                        and sim_t > first_progress[1]:
                    # The plant's stepping rate since its first report, extrapolated to the whole run so far:
                    # node start-up (seconds of imports and discovery) is not simulation time's wall time, and
                    # the result's real_time_factor (the plant's own stepping wall time) leaves it out too.
                    t0, s0 = first_progress
                    progress(sim_t, float(scenario.duration_s), (now - t0) * sim_t / (sim_t - s0))
                    next_progress = now + 1.0
            plant_exited_at = time.monotonic()
            stolen_at_end = rt_sched.stolen_s()
            end_t = watcher.sim_time_s
            for spec in kill_faults:  # the plant finished before the orchestrator saw their time
                events.append({"kind": "fault_skipped", "where": spec.target, "time_s": end_t,
                               "detail": f"{spec}: the run ended (last progress seen {end_t:.3f} s) before its time"})
            for _, victim in pending_restarts:
                events.append({"kind": "restart_skipped", "where": victim.target, "time_s": end_t,
                               "detail": f"{victim.name}: the run ended before its restart was due"})
            if plant.killed_by_fault:
                _watch_plant_loss(watcher, nodes, run_path, killed_at=next(
                    e["wall_monotonic_s"] for e in reversed(events) if e["kind"] == "killed" and e["where"] == "plant"))
            _let_restarted_nodes_come_up(watcher, nodes, events)
    finally:
        _stop(nodes, events, end_time_s=float(scenario.duration_s))
        # The orchestrator's own events survive a run that leaves no record (a killed plant).
        (run_path / "events.json").write_text(json.dumps(events, indent=1))
    if plant.process.returncode != 0 and not plant.killed_by_fault:
        raise GraphError(f"plant_sim exited with code {plant.process.returncode}; its log "
                         f"({plant.log_path}) ends:\n{plant.log_tail()}{_spilled_note(run_path / 'result')}")
    summary_path = run_path / "result.json"
    record_path = run_path / "result.npz"
    if not record_path.exists():
        raise GraphError(f"plant_sim left no run record in {record_path}; faults so far: {events}"
                         f"{_spilled_note(run_path / 'result')}")
    summary = json.loads(summary_path.read_text())
    run_record = load_record(record_path)
    all_faults = sorted(summary["faults"] + events, key=lambda e: e["time_s"])
    extra = {"graph": graph, "faults": all_faults, "completed": bool(summary["completed"]),
             "domain_id": domain_id, "namespace": namespace, "run_dir": str(run_path), "timing": timing,
             # wall time from the first process started to the plant's exit, and the plant's own start
             "orchestrated_wall_s": (plant_exited_at or time.monotonic()) - started,
             "processes_started_s": (plant_started_at - started) if plant_started_at else None}
    phases = dict(summary.get("phases") or {})
    cpu_per_step = cpu.per_step_s()
    if phases.get("steady_cpu_per_step_s") is not None:
        cpu_per_step[topics.PLANT_NODE] = phases["steady_cpu_per_step_s"]
    phases["cpu_per_step_s"] = cpu_per_step
    extra["phases"] = phases
    if rt_scheduling or cpu_affinity:
        extra["scheduling"] = scheduling_reports(run_path)
    for timing_summary in ("lockstep", "realtime"):
        if summary.get(timing_summary):
            extra[timing_summary] = summary[timing_summary]
    if extra.get("realtime") is not None:
        # What the hypervisor took from this machine's CPUs while the plant ran (all CPUs together): the
        # share of missed deadlines no scheduling inside the machine can prevent (rt_sched.stolen_s).
        extra["realtime"]["stolen_s"] = (stolen_at_end - stolen_at_start) \
            if stolen_at_start is not None and stolen_at_end is not None else None
    if record:
        extra["record"] = str(record)
        extra["recording"] = recording_check(Path(record), summary.get("published") or {}, config)
    return RunResult(controller=controller, scenario=scenario.name, engine="ros", axles=config.axles,
                     control_period_s=run_record.control_period_s, steps=run_record.steps,
                     wall_time_s=float(summary["wall_time_s"]), record=run_record,
                     metrics=compute_metrics(run_record), extra=extra)


def scheduling_reports(run_path: Path) -> dict:
    """What each node reported of its real-time scheduling (vehicle_dcc.rt_sched), with a one-line summary
    that names every refusal."""
    from . import rt_sched  # noqa: PLC0415

    reports = {}
    for path in sorted(run_path.glob("sched_*.json")):
        try:
            reports[path.stem[len("sched_"):]] = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
    return {"nodes": reports, "summary": rt_sched.summary(reports),
            "refused": any(not r.get("applied") for r in reports.values()) or not reports}


def recording_check(bag: Path, published: Mapping[str, Sequence[Sequence[int]]], config: ProjectConfig) -> dict:
    """Per step topic, what the plant knows was published against what the bag holds
    (vehicle_dcc.completeness.compare); ``complete`` is False on any gap or an unreadable bag."""
    from .completeness import bag_steps, compare  # noqa: PLC0415
    from .errors import BagError  # noqa: PLC0415
    from .nodes.common import period_ns  # noqa: PLC0415

    try:
        recorded = bag_steps(bag, period_ns(config), list(published))
    except BagError as err:
        return {"complete": False, "missing": {}, "repeated": {}, "summary": f"the bag cannot be read whole: {err}"}
    return compare(published, recorded)


def _bus_params(impairment) -> list[str]:
    if impairment is None or impairment.is_ideal:
        return []
    return [f"bus_delay_cycles:={impairment.delay_cycles}", f"bus_jitter_cycles:={impairment.jitter_cycles}",
            f"bus_loss_probability:={float(impairment.loss_prob)}", f"bus_seed:={impairment.seed}"]


def _merge_graphs(old: dict, new: dict) -> dict:
    """Per node, the union of the endpoints two reads of the graph showed."""
    merged = {}
    for name in {**old, **new}:
        a, b = old.get(name, {}), new.get(name, {})
        merged[name] = {kind: sorted(set(a.get(kind, ())) | set(b.get(kind, ())))
                        for kind in ("subscriptions", "publications")}
    return merged


def _graph_shows(graph: dict, nodes: Sequence[NodeProcess]) -> bool:
    """Every node of the run is in ``graph`` with its expected subscriptions and publications."""
    return all(set(n.expected_subscriptions) <= set(graph[n.name]["subscriptions"])
               and set(n.expected_publications) <= set(graph[n.name]["publications"]) for n in nodes)


def _watch_plant_loss(watcher: _Watcher, nodes: Sequence[NodeProcess], run_path: Path, *, killed_at: float) -> None:
    """After the plant was killed: keep the graph up until every live corner's sensor watchdog has
    commanded null since ``killed_at`` (time.monotonic, one clock for every process), at least
    PLANT_LOSS_WATCH_S and at most GRAPH_TIMEOUT_S. On a loaded machine a watchdog can take well over
    its 0.5 s; stopping at a fixed time could end a corner before its null command went out."""
    corners = [n for n in nodes if n.kind == "corner"]
    earliest = killed_at + PLANT_LOSS_WATCH_S
    deadline = killed_at + GRAPH_TIMEOUT_S
    while True:
        watcher.spin(0.05)
        now = time.monotonic()
        if now >= deadline:
            return
        if now < earliest:
            continue
        pending = []
        for n in corners:
            if not n.alive:
                continue
            try:
                trips = json.loads((run_path / f"corner_stats_{n.target}.json").read_text())["watchdog_trip_monotonic_s"]
            except (OSError, ValueError, KeyError):
                trips = []
            if not any(t >= killed_at for t in trips):
                pending.append(n)
        if not pending:
            return


def _let_restarted_nodes_come_up(watcher: _Watcher, nodes: Sequence[NodeProcess], events: list[dict]) -> None:
    """Before the final SIGTERM: wait until every restarted node that is still starting is built.

    A run that ends while a restarted node is still importing would kill it before it has
    anything to finish (a restarted logger would leave no bag file at all). Bounded by
    GRAPH_TIMEOUT_S; a node that does not come up in that time is reported, not waited for.
    """
    starting = [n for n in nodes if n.restarts > 0 and n.alive and not n.ready]
    deadline = time.monotonic() + GRAPH_TIMEOUT_S
    while starting and time.monotonic() < deadline:
        watcher.spin(0.05)
        starting = [n for n in starting if n.alive and not n.ready]
    for n in starting:
        events.append({"kind": "restart_unfinished", "where": n.target, "time_s": watcher.sim_time_s,
                       "detail": f"{n.name} was still starting {GRAPH_TIMEOUT_S} s after the run ended"})


def _wait_for_nodes(watcher: _Watcher, nodes: Sequence[NodeProcess]) -> None:
    """Block until every node is in the graph with its expected subscriptions, or fail naming it."""
    deadline = time.monotonic() + GRAPH_TIMEOUT_S
    waiting = list(nodes)
    while waiting:
        for n in list(waiting):
            if not n.alive:
                raise GraphError(f"{n.name} exited with code {n.process.returncode} during start-up; its log "
                                 f"({n.log_path}) ends:\n{n.log_tail()}")
            if n.name in watcher.node_names() and set(n.expected_subscriptions) <= set(watcher.subscriptions_of(n.name)):
                waiting.remove(n)
        if time.monotonic() > deadline:
            raise GraphError(f"the graph did not complete within {GRAPH_TIMEOUT_S} s: still waiting for "
                             f"{', '.join(n.name for n in waiting)}")
        watcher.spin(0.05)
