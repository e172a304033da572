"""The processes of one bus-traffic run: a traffic meter beside the run's graph, and with wire bytes a worker.

:func:`measure_run` runs one (axle count, bus scheme) pair on the ROS graph with a traffic meter
(vehicle_dcc.ros.nodes.traffic_meter) and returns its counts. Without wire bytes it runs here, in
the caller's process (:func:`measure_graph`). With them the run must live in network namespaces of
its own (vehicle_dcc.bus.netns), so its whole orchestration moves there: this module starts itself
as a worker inside the namespace (``python -m vehicle_dcc.ros.traffic_runs --worker SPEC``), handing
it a :class:`RunSpec` file and the wire environment (UDP-only Fast DDS, subnet discovery) in the
worker's own environment, and reads the interface byte counters around it. The worker's
orchestrator and every node it starts then share one transport; no process changes its own
environment. The meter is started and stopped as a :class:`vehicle_dcc.ros.launch.NodeProcess`.

Rclpy and the run's heavier modules are imported where a run starts, so the ``bus-traffic``
command that imports this module stays cheap to load.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..bus import netns
from ..errors import ConfigError, GraphError, VehicleDccError

METER_READY_TIMEOUT_S = 60.0
METER_READY_POLL_S = 0.05
WORKER_MODULE = "vehicle_dcc.ros.traffic_runs"


@dataclass(frozen=True)
class RunSpec:
    """One measured run, as the worker reads it from its spec file.

    ``architecture``: a bus scheme (vehicle_dcc.architectures.BUS_SCHEMES). ``scenario``: the path of a
    scenario YAML (the run's duration already in it). ``run_dir``: the run's logs and files.
    ``wire``: the run's process has the wire environment (:func:`worker_environment`).
    ``warmup_s``: simulated seconds the meter does not count. ``output``: where a worker writes
    :func:`measure_graph`'s result. ``namespaces``: network namespace per host (:func:`hosts_for`)
    with one namespace per ECU, else empty.
    """

    axles: int
    architecture: str
    scenario: str
    timing: str
    run_dir: str
    wire: bool
    warmup_s: float
    output: str
    namespaces: dict[str, str] = field(default_factory=dict)

    def write(self, path: Path) -> Path:
        path.write_text(json.dumps(dataclasses.asdict(self)))
        return path

    @classmethod
    def read(cls, path: str) -> "RunSpec":
        try:
            return cls(**json.loads(Path(path).read_text()))
        except (OSError, ValueError, TypeError) as err:  # an internal flag, but still no traceback for a bad one
            raise ConfigError(f"--worker {path!r}: not a worker spec file ({err})") from err


def hosts_for(axles: int, netns_mode: bool) -> list[str]:
    """The network namespaces of a wire run: one per ECU (``netns_mode``), else one for the whole graph."""
    from ..corners import corner_ids  # noqa: PLC0415

    return ["plant", "central", "monitor", *corner_ids(axles)] if netns_mode else ["host"]


def host_of(kind: str, target: str) -> str:
    """Which ECU namespace a node process of ``kind`` runs in (--netns)."""
    if kind == "corner":
        return target
    if kind in ("mpid", "logger"):
        return "central"
    return "plant"


def worker_environment(base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment of a wire run's worker: ``base`` (default this process's) with the wire settings over it."""
    return {**(os.environ if base is None else base), **netns.wire_environment({})}


def scenario_file(scenario, out_dir: Path) -> Path:
    """``scenario`` written to ``out_dir`` as ``<file stem>_<duration>s.yaml``, for the runs to load."""
    from ..model.scenarios import source_path  # noqa: PLC0415
    from .launch import write_scenario_file  # noqa: PLC0415

    source = source_path(scenario)
    stem = source.stem if source is not None else scenario.name
    return write_scenario_file(scenario, out_dir / f"{stem}_{scenario.duration_s:g}s.yaml")


# --------------------------------------------------------------------------------------------- the meter

def start_meter(axles: int, out: Path, env: dict[str, str], prefix: list[str], log: Path,
                window: tuple[float, float]):
    """Start the traffic meter counting ``window`` (simulated s) into ``out``; return once it has subscribed."""
    from .launch import NodeProcess, stop_nodes  # noqa: PLC0415

    ready = out.with_suffix(".ready")
    ready.unlink(missing_ok=True)
    meter = NodeProcess(name="traffic_meter", kind="meter", target="monitor", log_path=log, argv=[
        *prefix, sys.executable, "-m", "vehicle_dcc.ros.nodes.traffic_meter", "--output", str(out),
        "--axles", str(axles), "--ready-file", str(ready),
        "--window-start", repr(window[0]), "--window-end", repr(window[1])])
    meter.start(env)
    deadline = time.monotonic() + METER_READY_TIMEOUT_S
    while not ready.exists():
        if not meter.alive or time.monotonic() > deadline:
            stop_nodes([meter])
            raise GraphError(f"traffic meter did not start (log {log}): {meter.log_tail()}")
        time.sleep(METER_READY_POLL_S)
    return meter


# --------------------------------------------------------------------------------------------- one run

def measure_graph(spec: RunSpec) -> dict:
    """Run one bus scheme on the ROS graph with a traffic meter; the counts and run facts.

    Runs in this process's network namespace (the worker's, when wire bytes are measured), whose
    environment must then already hold the wire settings: the watcher inside run_ros and every child
    must use the same transport and discovery.
    """
    from ..architectures import for_bus  # noqa: PLC0415
    from ..model.scenarios import load_scenario  # noqa: PLC0415
    from ..params import load_config  # noqa: PLC0415
    from .env import isolated_environment, pick_domain_id  # noqa: PLC0415
    from .launch import stop_nodes  # noqa: PLC0415
    from .orchestrate import run_ros  # noqa: PLC0415

    controller = for_bus(spec.architecture).name
    config = load_config(axles=spec.axles)
    scenario = load_scenario(spec.scenario)
    run_dir = Path(spec.run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    domain_id = pick_domain_id()
    extra_env: dict[str, str] = {}
    if spec.wire:
        extra_env = netns.wire_environment({})
        missing = sorted(k for k, v in extra_env.items() if os.environ.get(k) != v)
        if missing:
            raise GraphError(f"a wire run needs the wire environment in its own process ({', '.join(missing)} "
                             "unset): start it through measure_run")
    namespaces = spec.namespaces

    def prefix(kind: str, target: str) -> list[str]:
        ns = namespaces.get(host_of(kind, target))
        return ["ip", "netns", "exec", ns] if ns else []

    meter_env = isolated_environment(domain_id)
    meter_env.update(extra_env)
    meter_out = run_dir / "traffic_counts.json"
    meter_prefix = ["ip", "netns", "exec", namespaces["monitor"]] if "monitor" in namespaces else []
    window = (spec.warmup_s, scenario.duration_s)
    meter = start_meter(spec.axles, meter_out, meter_env, meter_prefix, run_dir / "traffic_meter.log", window)
    try:
        result = run_ros(config, scenario, controller, timing=spec.timing, run_dir=run_dir, domain_id=domain_id,
                         process_env=extra_env, process_prefix=prefix if namespaces else None,
                         observers=1)  # the meter: without it a slow discovery missed the IMU under load
    finally:
        stop_nodes([meter])
    counts = json.loads(meter_out.read_text())
    return {"topics": counts["topics"], "window_s": window[1] - window[0], "steps": result.steps,
            "sim_time_s": result.sim_time_s,
            "wall_time_s": result.wall_time_s, "completed": result.extra.get("completed"),
            "ride": {k: result.metrics.get(k) for k in ("body_accel_rms", "pitch_ptp", "roll_ptp")
                     if k in result.metrics}}


def run_worker(spec_path: str) -> int:
    """The worker: run the spec file's run here and write :func:`measure_graph`'s result to its output."""
    spec = RunSpec.read(spec_path)
    Path(spec.output).write_text(json.dumps(measure_graph(spec)))
    return 0


def measure_run(axles: int, architecture: str, scenario_path: Path, *, timing: str, wire: bool, netns_mode: bool,
                run_dir: Path, warmup_s: float) -> dict:
    """One (axles, bus scheme) run: ``{"graph": meter counts and run facts, "wire": interface bytes or None}``.

    ``wire``: measure the bytes on the wire in network namespaces of the run's own, one per ECU with
    ``netns_mode`` (their eth0), else one for the whole graph (its lo).
    """
    run_dir.mkdir(parents=True, exist_ok=True)
    spec = RunSpec(axles=axles, architecture=architecture, scenario=str(scenario_path), timing=timing,
                   run_dir=str(run_dir), wire=wire, warmup_s=warmup_s, output=str(run_dir / "worker_result.json"))
    if not wire:
        return {"graph": measure_graph(spec), "wire": None}
    netns.remove_stale()
    hosts = hosts_for(axles, netns_mode)
    with netns.NetnsTopology(hosts, link=netns_mode) as topo:
        spec = dataclasses.replace(spec, namespaces={h: topo.namespace(h) for h in hosts} if netns_mode else {})
        spec_path = spec.write(run_dir / "worker_spec.json")
        worker_host = "central" if netns_mode else "host"
        before = topo.counters()
        proc = subprocess.run([*topo.exec_prefix(worker_host), sys.executable, "-m", WORKER_MODULE, "--worker",
                               str(spec_path)], env=worker_environment(), capture_output=True, text=True)
        delta = netns.counter_delta(before, topo.counters())
    if proc.returncode != 0:
        raise GraphError(f"bus-traffic run axles={axles} {architecture} failed (exit {proc.returncode}): "
                         f"{proc.stderr.strip()[-1500:]}")
    graph = json.loads(Path(spec.output).read_text())
    per_host = {h: {"tx_bytes": d.tx_bytes, "rx_bytes": d.rx_bytes, "tx_packets": d.tx_packets,
                    "rx_packets": d.rx_packets} for h, d in delta.items()}
    return {"graph": graph, "wire": {"interface": "eth0" if netns_mode else "lo", "per_host": per_host,
                                     "tx_bytes": netns.total_tx_bytes(delta.values())}}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=f"python -m {WORKER_MODULE}",
                                     description="Run one bus-traffic measurement from a spec file (the worker "
                                                 "that measure_run starts inside a network namespace).")
    parser.add_argument("--worker", metavar="SPEC", required=True, help="the RunSpec JSON file measure_run wrote")
    args = parser.parse_args(argv)
    try:
        return run_worker(args.worker)
    except VehicleDccError as err:
        print(f"{parser.prog}: error: {err}", file=sys.stderr)
        return 2


__all__ = ["RunSpec", "host_of", "hosts_for", "measure_graph", "measure_run", "run_worker", "scenario_file",
           "start_meter", "worker_environment"]


if __name__ == "__main__":
    sys.exit(main())
