"""Starts, watches and stops the ROS 2 node graph of one run: the importable orchestration API.

``run_ros(config, scenario, controller, ...)`` is what ``vehicle-dcc simulate --engine ros``
calls, and what a user scripts::

    from vehicle_dcc import load_config, load_scenario, run_ros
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
:func:`vehicle_dcc.sim.metrics.compute_metrics` as in-process gives the metrics.
"""
from __future__ import annotations

import functools
import json
import os
import shutil
import signal
import tempfile
import threading
import time
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from .. import architectures, topics
from ..bus.secoc import KEY_ENV, new_run_key
from ..errors import ConfigError, GraphError
from ..params import ProjectConfig, node_local_specs
from ..reliability.faults import fault_step, parse_faults, restart_step
from ..sim.engine import RunRecord, RunResult, check_controller, recover_record
from . import rt_sched
from .env import PROFILES_ENV, DomainClaim, fastdds_profile, isolated_environment
from .launch import (ORCHESTRATOR_NODE, CpuMeter, NodeProcess, Terminated, bus_params, plan_nodes, stop_nodes,
                     write_scenario_file)
from .watch import (GRAPH_READ_WINDOW_S, GraphWatcher, graph_shows, let_restarted_nodes_come_up, merge_graphs,
                    wait_for_central_answer, wait_for_nodes, wait_for_restarted, watch_plant_loss)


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
            "read it with vehicle_dcc.sim.engine.recover_record")


STEP_TIMEOUT_S = node_local_specs("plant_sim")["step_timeout_s"].default   # the plant's own default


def node_environment(domain_id: int, controller: str) -> dict[str, str]:
    """The environment of a run's node processes: its domain (ros.env.isolated_environment) and, for a user's
    own architecture, the files that registered it.

    A user's architecture (registered from the user's file in this process) is imported again by every node
    process: the plant needs the architecture, the corners and the central node their laws. A built-in
    architecture's nodes get no user file: what they declare and run stays the package's alone, whatever else
    this process registered (a corner node derives its parameters from every law it knows)."""
    user_files = {} if controller in architectures.builtin_names() else architectures.user_modules_environment()
    return dict(isolated_environment(domain_id), **user_files)


def run_ros(config: ProjectConfig, scenario, controller: str, *, record: str | os.PathLike | None = None,
            faults: Sequence[str] = (), progress: Callable[[float, float, float], None] | None = None,
            timing: str = "lockstep", step_timeout_s: float = STEP_TIMEOUT_S, run_dir: str | os.PathLike | None = None,
            domain_id: int | None = None, authenticate: bool = True, impairment=None, process_env: Mapping[str, str] | None = None,
            process_prefix: Callable[[str, str], Sequence[str]] | None = None, observers: int = 0,
            rt_scheduling: bool = False, cpu_affinity: Mapping[str, str] | None = None,
            namespace: str = topics.ROOT_NAMESPACE) -> RunResult:
    """Run ``scenario`` with ``controller`` on the ROS 2 graph; the result matches ``run_inproc``'s.

    ``record``: bag directory for imu_logger (None: no logger). ``faults``: ``--inject-fault``
    specs (vehicle_dcc.reliability.faults). ``timing``: "lockstep" or "realtime". ``run_dir``: where the
    parameter file, the logs and the plant's record go, kept after the run (default: a new temporary
    folder, removed when the run succeeds; ``extra["run_dir"]`` is then None). ``progress(sim_s,
    total_s, wall_s)``: called about once a second; ``sim_s / wall_s`` is the rate the plant steps at
    (measured from its first progress report, so node start-up does not count), the figure the
    result's ``real_time_factor`` gives for the whole run.
    ``domain_id``: the DDS domain (default: ``ROS_DOMAIN_ID`` if set, else a free one); either way the
    run claims it (vehicle_dcc.ros.env.DomainClaim) and fails clearly if another run holds it.
    ``authenticate``: sign and verify the centralized stroke references (vehicle_dcc.bus.secoc).
    ``impairment``: a :class:`vehicle_dcc.bus.impairment.BusImpairment` applied by every receiver of a
    shared-bus control stream (M-PID's IMU input, the corners' stroke references). DCC corners
    receive nothing from the bus, so it cannot touch them.
    ``process_env``: extra environment of every node process, applied over the run's isolation
    settings (e.g. a Fast DDS profile and a discovery range for wire measurements).
    ``process_prefix(kind, target)``: a command prefix per node process (e.g. ``ip netns exec NS``
    to run a corner in its own network namespace); kind and target as in :class:`NodeProcess`.
    ``observers``: processes outside the run that read every plant topic (a traffic meter): the
    plant waits until each of its publishers has matched them too before the first step.
    ``rt_scheduling``: SCHED_FIFO priorities per node kind (vehicle_dcc.ros.rt_sched.PRIORITIES), applied by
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
            raise Terminated()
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
    except Terminated:
        raise GraphError("the run was terminated (SIGTERM); every node was stopped") from None
    finally:
        if restore is not None:
            signal.signal(signal.SIGTERM, restore)


def _run_ros_on_domain(domain_id: int, config: ProjectConfig, scenario, controller: str, specs, run_path: Path, *,
                       record, progress, timing, step_timeout_s, authenticate, impairment, process_env,
                       process_prefix, observers, namespace, rt_scheduling=False, cpu_affinity=None) -> RunResult:
    from ..sim.metrics import MetricContext, compute_metrics  # noqa: PLC0415

    env = node_environment(domain_id, controller)
    env.update(process_env or {})
    # The run's SecOC key reaches only the processes that sign or verify references.
    control_env = dict(env, **{KEY_ENV: new_run_key().hex()}) if authenticate else env
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    # The orchestrator's own participant re-announces like the nodes' (ros_env.fastdds_profile): the plant
    # waits for it on /plant/progress. Fast DDS reads the variable when this process's first participant
    # is made, so in a process that made one before (a test session) this comes too late, and only the
    # nodes have the profile.
    # Only our own profile: a process_env profile (a wire measurement's) is for that run's nodes alone.
    if PROFILES_ENV not in os.environ and fastdds_profile() is not None:
        os.environ[PROFILES_ENV] = str(fastdds_profile())
    scenario_arg = str(write_scenario_file(scenario, run_path / "scenario.yaml").resolve())
    # Each kill lands before the samples of its step (reliability.faults.fault_step). In lockstep the plant
    # holds there until this loop has carried it out and said so (ros/nodes/holds.py), so it lands on that
    # step at any load; in real time the clock cannot stop, and it lands when this loop sees the step.
    period_s = config.simulation.control_period_s
    period_ns = round(period_s * 1e9)
    kill_faults = sorted(((fault_step(s.time_s, period_s), s) for s in specs if s.kind == "kill"), key=lambda f: f[0])
    # A restart lands before the samples of its own step too, R simulated seconds after the kill
    # (reliability.faults.restart_step); in lockstep the plant holds there until the new process is up.
    restart_steps = {id(s): restart_step(s, period_s) for s in specs if restart_step(s, period_s) is not None}
    lockstep = timing == "lockstep"
    hold_steps = sorted({k for k, _ in kill_faults} | set(restart_steps.values())) if lockstep else []
    holds_open = list(hold_steps)
    # A kill of the central node waits, in its hold, until the node has answered the IMU sample of the step
    # before: it computes off the plant's critical path, so whether those references were out when the plant
    # stopped is a race of the load; the corners apply them at the kill's step (the CAN timing).
    watched_reference = topics.corner_stroke_reference(config.vehicle.geometry.ids[-1]) \
        if lockstep and any(s.target == "mpid" for _, s in kill_faults) else None
    nodes = plan_nodes(config, scenario_arg, controller, run_path, record=str(record) if record else None,
                       timing=timing, step_timeout_s=step_timeout_s,
                       sensor_faults=[s for s in specs if s.is_sensor_fault],
                       delay_faults=[s for s in specs if s.kind == "delay"],
                       # as Plant counts them: the corners' watchdogs stay quiet after the last step
                       run_steps=int(round(scenario.duration_s / config.simulation.control_period_s)),
                       bus_params=bus_params(impairment), observers=observers, rt_scheduling=rt_scheduling,
                       cpu_affinity=cpu_affinity, namespace=namespace, hold_steps=hold_steps,
                       # a killed corner is out from its kill's hold, a restarted one back in its restart's
                       # hold (nodes.holds)
                       corner_kills=[(s.target, k) for k, s in kill_faults if s.target in config.vehicle.geometry.ids]
                       if lockstep else [],
                       corner_restarts=[(s.target, restart_steps[id(s)]) for s in specs if id(s) in restart_steps
                                        and s.target in config.vehicle.geometry.ids] if lockstep else [])
    if process_prefix is not None:
        for n in nodes:
            n.argv = [*process_prefix(n.kind, n.target), *n.argv]
    by_target = {n.target: n for n in nodes}
    plant = by_target["plant"]
    events: list[dict] = []
    graph: dict = {}
    started = time.monotonic()
    cpu = CpuMeter(nodes, config.simulation.control_period_s)
    plant_started_at = plant_exited_at = None
    stolen_at_start = stolen_at_end = None
    # The nodes are stopped as the watcher closes, before its own ROS teardown (and again in the finally, a no-op
    # then, for a watcher that never opened): a teardown that hangs or fails cannot leave a graph running, which
    # would drive the next run on the same domain (a test session's runs share one; docs/graph.md).
    stop_run = functools.partial(stop_nodes, nodes, events, end_time_s=float(scenario.duration_s))
    try:
        with GraphWatcher(domain_id, namespace, holds=bool(hold_steps), reference_topic=watched_reference,
                          before_teardown=stop_run) as watcher:
            for n in nodes[:-1]:
                n.start(control_env if n.kind in ("corner", "mpid") else env)
            wait_for_nodes(watcher, nodes[:-1])
            plant_started_at = time.monotonic()
            stolen_at_start = rt_sched.stolen_s()
            plant.start(env)
            graph_due = True
            graph_read_since = 0.0
            pending_restarts: list[tuple[int, NodeProcess]] = []  # (step, process), by restart_step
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
                    graph = merge_graphs(graph, watcher.read_graph([n.name for n in nodes] + [ORCHESTRATOR_NODE]))
                    graph_read_since = graph_read_since or now
                    # a node that never shows all it should (killed early) is not read for all the run
                    graph_due = not graph_shows(graph, nodes) and now - graph_read_since < GRAPH_READ_WINDOW_S
                step_seen = watcher.sim_time_ns // period_ns
                while kill_faults and step_seen >= kill_faults[0][0]:
                    _, spec = kill_faults.pop(0)
                    victim = by_target[spec.target] if spec.target in by_target else None
                    if victim is None or not victim.alive:
                        events.append({"kind": "fault_skipped", "where": spec.target, "time_s": sim_t,
                                       "step": step_seen, "detail": f"{spec}: no such live process in this run"})
                        continue
                    detail = f"{spec}: SIGKILL {victim.name}"
                    if watched_reference is not None and spec.target == "mpid" and \
                            not wait_for_central_answer(watcher, step_seen - 1, step_timeout_s, victim):
                        detail += (f" (its references of step {step_seen - 1} were not seen within "
                                   f"{step_timeout_s:g} s)")
                    os.killpg(victim.process.pid, signal.SIGKILL)
                    victim.process.wait()
                    victim.killed_by_fault = True
                    # held: the plant held before this step (lockstep), so the victim answered step - 1 and never
                    # saw step; not held (real time): the plant was at this step or later when the kill landed
                    events.append({"kind": "killed", "where": spec.target, "time_s": sim_t, "step": step_seen,
                                   "held": lockstep, "detail": detail, "wall_monotonic_s": time.monotonic(),
                                   "pid": victim.process.pid, "returncode": victim.process.returncode})
                    if id(spec) in restart_steps:
                        # simulated time, like the kill (docs/reliability.md, "Where a restart lands")
                        pending_restarts.append((restart_steps[id(spec)], victim))
                for due, victim in list(pending_restarts):
                    if step_seen >= due:
                        pending_restarts.remove((due, victim))
                        victim.restarts += 1
                        victim.killed_by_fault = False
                        victim.start(control_env if victim.kind in ("corner", "mpid") else env)
                        detail = f"{victim.name} started again"
                        if lockstep:  # the plant holds before step `due` until the new process is up
                            answer_topic = answer_type = None
                            # the servo corners' stats (corner_controller.totals) say when they took its references
                            reference_stats = [run_path / f"corner_stats_{c}.json" for c in config.vehicle.geometry.ids] \
                                if victim.kind == "mpid" else []
                            if victim.kind == "corner":
                                from vehicle_dcc_msgs.msg import ValveCommand  # noqa: PLC0415

                                answer_topic, answer_type = topics.corner_valve_current(victim.target), ValveCommand
                            late = wait_for_restarted(watcher, victim, due, answer_topic=answer_topic,
                                                      answer_type=answer_type, reference_stats=reference_stats)
                            detail += f"; up before step {due}" if late is None else f"; {late}"
                        events.append({"kind": "restarted", "where": victim.target, "time_s": sim_t, "step": step_seen,
                                       "held": lockstep, "detail": detail, "wall_monotonic_s": time.monotonic(),
                                       "pid": victim.process.pid})
                if lockstep and holds_open and step_seen >= holds_open[0]:
                    while holds_open and holds_open[0] <= step_seen:
                        holds_open.pop(0)
                    watcher.say_carried_out(step_seen)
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
            for _, spec in kill_faults:  # the plant finished before the orchestrator saw their time
                events.append({"kind": "fault_skipped", "where": spec.target, "time_s": end_t,
                               "step": watcher.sim_time_ns // period_ns,
                               "detail": f"{spec}: the run ended (last progress seen {end_t:.3f} s) before its time"})
            for _, victim in pending_restarts:
                events.append({"kind": "restart_skipped", "where": victim.target, "time_s": end_t,
                               "detail": f"{victim.name}: the run ended before its restart was due"})
            if plant.killed_by_fault:
                watch_plant_loss(watcher, nodes, run_path, killed_at=next(
                    e["wall_monotonic_s"] for e in reversed(events) if e["kind"] == "killed" and e["where"] == "plant"))
            let_restarted_nodes_come_up(watcher, nodes, events)
    finally:
        stop_run()  # only what still lives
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
        if architectures.architecture(controller).centralized:
            extra["realtime"]["late_references"] = late_references(run_path, config.vehicle.geometry.ids)
    if record:
        extra["record"] = str(record)
        extra["recording"] = recording_check(Path(record), summary.get("published") or {}, config)
    return RunResult(controller=controller, scenario=scenario.name, engine="ros", axles=config.axles,
                     control_period_s=run_record.control_period_s, steps=run_record.steps,
                     wall_time_s=float(summary["wall_time_s"]), record=run_record,
                     metrics=compute_metrics(run_record, MetricContext.from_config(config, scenario)),
                     extra=extra)


def late_references(run_path: Path, corners: Sequence[str]) -> dict:
    """The servo corners' late references in a real-time run (corner_controller, late_reference = hold):
    steps answered with a held reference because their own had not come when their sensors had, in all and
    per corner, and the steps of the first of them. Apart from the deadline misses: such a step was answered
    in time, with an older set-point, as the prototype's CAN servo nodes would; ``complete`` is False when a
    corner left no stats (its count is then unknown, not 0)."""
    per_corner, steps, complete = {}, set(), True
    for corner in corners:
        try:
            stats = json.loads((run_path / f"corner_stats_{corner}.json").read_text())
        except (OSError, ValueError):
            complete = False
            continue
        per_corner[corner] = int(stats.get("late_references", 0))
        steps.update(stats.get("late_reference_steps", ()))
    return {"total": sum(per_corner.values()), "per_corner": per_corner, "steps": sorted(steps),
            "complete": complete}


def scheduling_reports(run_path: Path) -> dict:
    """What each node reported of its real-time scheduling (vehicle_dcc.ros.rt_sched), with a one-line summary
    that names every refusal."""
    from . import rt_sched  # noqa: PLC0415

    reports = {}
    for path in sorted(run_path.glob("sched_*.json")):
        try:
            reports[path.stem[len("sched_"):]] = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
    return {"nodes": reports, "summary": rt_sched.summary(reports),
            "refused": bool(rt_sched.refusals(reports)) or not reports}


def recording_check(bag: Path, published: Mapping[str, Sequence[Sequence[int]]], config: ProjectConfig) -> dict:
    """Per step topic, what the plant knows was published against what the bag holds
    (vehicle_dcc.recording.completeness.compare); ``complete`` is False on any gap or an unreadable bag."""
    from ..errors import BagError  # noqa: PLC0415
    from ..recording.completeness import bag_steps, compare  # noqa: PLC0415
    from .nodes.common import period_ns  # noqa: PLC0415

    try:
        recorded = bag_steps(bag, period_ns(config), list(published))
    except BagError as err:
        return {"complete": False, "missing": {}, "repeated": {}, "summary": f"the bag cannot be read whole: {err}"}
    return compare(published, recorded)
