"""Measure the bus traffic of decentralized (DCC) and centralized (M-PID) control for each axle count.

Both architectures run on the ROS 2 node graph (vehicle_dcc.ros.orchestrate.run_ros) for every
--axles count. A traffic meter counts every message per topic (messages/s and serialized CDR
bytes/s per simulated second, as `ros2 topic bw` counts) and classifies each topic as a
corner-local link or the shared vehicle bus, control-critical apart from monitoring. With the
default --wire, the run lives in network namespaces of its own and Fast DDS runs on UDP only,
so the kernel's interface byte counters give the real bytes on the wire, discovery and
heartbeats included: one namespace whose loopback carries the whole graph, or with --netns one
namespace per corner ECU plus plant, central controller and monitor, joined by veth to a
bridge. The CAN columns are the prototype-style mapping of vehicle_dcc.bus.can (DBC in
config/can/vehicle_dcc.dbc): frames per control cycle and worst-case load with bit stuffing.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from ..bus import can as can_bus
from ..bus import netns
from ..bus.traffic import counts_from_json, summarize
from ..corners import MAX_AXLES, MIN_AXLES
from ..errors import ConfigError, GraphError
from ..report.plots import FORMATS

NAME = "bus-traffic"
HELP = "measure messages, bytes, wire bytes and CAN load of DCC vs centralized control per axle count"

ARCHITECTURE_CONTROLLER = {"dcc": "dcc", "centralized": "mpid"}
METER_READY_TIMEOUT_S = 60.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--axles", type=int, nargs="+", default=[2, 3, 4, 5, 6],
                        help=f"axle counts to run ({MIN_AXLES}..{MAX_AXLES}; default 2 3 4 5 6)")
    parser.add_argument("--architectures", nargs="+", choices=tuple(ARCHITECTURE_CONTROLLER),
                        default=list(ARCHITECTURE_CONTROLLER), help="default: both")
    parser.add_argument("--scenario", default="unpaved30", help="scenario name or YAML (default unpaved30)")
    parser.add_argument("--duration", type=float, default=3.0, metavar="S",
                        help="simulated seconds per run (default 3.0; the scenario's own duration is replaced)")
    parser.add_argument("--warmup", type=float, default=1.0, metavar="S",
                        help="simulated seconds at the start whose messages the meter does not count, while it "
                             "matches late publishers (default 1.0)")
    parser.add_argument("--timing", choices=("lockstep", "realtime"), default="lockstep",
                        help="plant timing (default lockstep); realtime makes wall-clock-periodic DDS traffic "
                             "(discovery, heartbeats) weigh as on the vehicle")
    wire = parser.add_mutually_exclusive_group()
    wire.add_argument("--netns", action="store_true",
                      help="one network namespace per corner ECU, plant, central node and monitor (implies --wire)")
    wire.add_argument("--no-wire", action="store_true",
                      help="skip the wire measurement (no namespaces; runs need no root)")
    parser.add_argument("--can-load-limit-pct", type=float, default=can_bus.DEFAULT_LOAD_LIMIT_PCT,
                        help=f"worst-case CAN load the centralized scheme must stay under "
                             f"(default {can_bus.DEFAULT_LOAD_LIMIT_PCT:g} %%)")
    parser.add_argument("--can-bitrate", type=int, default=can_bus.BITRATE_BIT_S, help="CAN bit rate (default 500000)")
    parser.add_argument("--json", metavar="FILE", help="write the results JSON here")
    parser.add_argument("--plots", metavar="DIR", help="write bus_traffic.<format> here")
    parser.add_argument("--format", choices=FORMATS, default="png", dest="fmt",
                        help="figure file format (default png)")
    parser.add_argument("--run-dir", metavar="DIR", help="keep per-run logs and files here (default: temporary)")
    parser.add_argument("--worker", metavar="SPEC", help=argparse.SUPPRESS)


# --------------------------------------------------------------------------------------------- inputs

def scenario_with_duration(scenario_arg: str, duration_s: float, out_dir: Path) -> Path:
    """A copy of the scenario YAML with ``duration_s`` replaced (the plant node loads scenarios by path)."""
    from ..model.scenarios import load_scenario  # noqa: PLC0415
    from ..params import load_yaml  # noqa: PLC0415

    if not (math.isfinite(duration_s) and 0.0 < duration_s <= 3600.0):
        raise ConfigError(f"--duration {duration_s!r}: must be in (0, 3600] s")
    source = load_scenario(scenario_arg).source
    path = Path(source.removeprefix("scenario file "))
    doc = load_yaml(path.read_text(), where=str(path))
    doc["duration_s"] = float(duration_s)
    doc.setdefault("name", path.stem)
    out = out_dir / f"{path.stem}_{duration_s:g}s.yaml"
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    load_scenario(out)  # validates
    return out


def hosts_for(axles: int, netns_mode: bool) -> list[str]:
    from ..corners import corner_ids  # noqa: PLC0415

    return ["plant", "central", "monitor", *corner_ids(axles)] if netns_mode else ["host"]


def host_of(kind: str, target: str) -> str:
    """Which ECU namespace a node process of ``kind`` runs in (--netns)."""
    if kind == "corner":
        return target
    if kind in ("mpid", "logger"):
        return "central"
    return "plant"


# --------------------------------------------------------------------------------------------- one run

def _start_meter(axles: int, out: Path, env: dict[str, str], prefix: list[str], log: Path,
                 window: tuple[float, float]) -> subprocess.Popen:
    from ..ros.launch import terminate_with_parent  # noqa: PLC0415

    ready = out.with_suffix(".ready")
    ready.unlink(missing_ok=True)
    with open(log, "ab") as log_file:
        proc = subprocess.Popen([*prefix, sys.executable, "-m", "vehicle_dcc.ros.nodes.traffic_meter", "--output",
                                 str(out), "--axles", str(axles), "--ready-file", str(ready),
                                 "--window-start", repr(window[0]), "--window-end", repr(window[1])],
                                env=env, stdout=log_file, stderr=subprocess.STDOUT, start_new_session=True,
                                preexec_fn=terminate_with_parent)
    deadline = time.monotonic() + METER_READY_TIMEOUT_S
    while not ready.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            _stop_meter(proc)
            raise GraphError(f"traffic meter did not start (log {log}): {log.read_text(errors='replace')[-500:]}")
        time.sleep(0.05)
    return proc


def _stop_meter(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def measure_graph(spec: dict) -> dict:
    """Run one architecture on the ROS graph with a traffic meter; the counts and run facts.

    Runs in the caller's network namespace (the worker's, when wire bytes are measured).
    ``spec``: axles, architecture, scenario (YAML path), timing, run_dir, wire (bool), hosts
    (namespace name per host, for --netns) .
    """
    from ..model.scenarios import load_scenario  # noqa: PLC0415
    from ..params import load_config  # noqa: PLC0415
    from ..ros.env import isolated_environment, pick_domain_id  # noqa: PLC0415
    from ..ros.orchestrate import run_ros  # noqa: PLC0415

    config = load_config(axles=spec["axles"])
    # Scenario.source reads "scenario file <path>", which run_ros hands to the plant node as the
    # scenario argument; the plant needs the bare path.
    scenario = dataclasses.replace(load_scenario(spec["scenario"]), source=str(spec["scenario"]))
    run_dir = Path(spec["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)
    domain_id = pick_domain_id()
    extra_env: dict[str, str] = {}
    if spec["wire"]:
        # The watcher inside run_ros and every child must use the same transport and discovery.
        wire_env = netns.wire_environment({})
        os.environ.update(wire_env)
        extra_env = wire_env
    namespaces = spec.get("namespaces") or {}

    def prefix(kind: str, target: str) -> list[str]:
        ns = namespaces.get(host_of(kind, target))
        return ["ip", "netns", "exec", ns] if ns else []

    meter_env = isolated_environment(domain_id)
    meter_env.update(extra_env)
    meter_out = run_dir / "traffic_counts.json"
    meter_prefix = ["ip", "netns", "exec", namespaces["monitor"]] if "monitor" in namespaces else []
    window = (spec["warmup_s"], scenario.duration_s)
    meter = _start_meter(spec["axles"], meter_out, meter_env, meter_prefix, run_dir / "traffic_meter.log", window)
    try:
        result = run_ros(config, scenario, ARCHITECTURE_CONTROLLER[spec["architecture"]], timing=spec["timing"],
                         run_dir=run_dir, domain_id=domain_id, process_env=extra_env,
                         process_prefix=prefix if namespaces else None,
                         observers=1)  # the meter: without it a slow discovery missed the IMU under load
    finally:
        _stop_meter(meter)
    counts = json.loads(meter_out.read_text())
    return {"topics": counts["topics"], "window_s": window[1] - window[0], "steps": result.steps,
            "sim_time_s": result.sim_time_s,
            "wall_time_s": result.wall_time_s, "completed": result.extra.get("completed"),
            "ride": {k: result.metrics.get(k) for k in ("body_accel_rms", "pitch_ptp", "roll_ptp")
                     if k in result.metrics}}


def _worker(spec_path: str) -> int:
    try:
        spec = json.loads(Path(spec_path).read_text())
    except (OSError, ValueError) as err:  # an internal flag, but still no traceback for a bad one
        raise ConfigError(f"--worker {spec_path!r}: not a worker spec file ({err})") from err
    out = measure_graph(spec)
    Path(spec["output"]).write_text(json.dumps(out))
    return 0


def measure_run(axles: int, architecture: str, scenario_path: Path, *, timing: str, wire: bool, netns_mode: bool,
                run_dir: Path, warmup_s: float) -> dict:
    """One (axles, architecture) run: meter counts, and with ``wire`` the interface byte counters."""
    run_dir.mkdir(parents=True, exist_ok=True)
    spec = {"axles": axles, "architecture": architecture, "scenario": str(scenario_path), "timing": timing,
            "run_dir": str(run_dir), "wire": wire, "warmup_s": warmup_s, "output": str(run_dir / "worker_result.json")}
    if not wire:
        graph = measure_graph(spec)
        return {"graph": graph, "wire": None}
    netns.remove_stale()
    hosts = hosts_for(axles, netns_mode)
    with netns.NetnsTopology(hosts, link=netns_mode) as topo:
        spec["namespaces"] = {h: topo.namespace(h) for h in hosts} if netns_mode else {}
        spec_path = run_dir / "worker_spec.json"
        spec_path.write_text(json.dumps(spec))
        worker_host = "central" if netns_mode else "host"
        before = topo.counters()
        proc = subprocess.run([*topo.exec_prefix(worker_host), sys.executable, "-m", __name__, "--worker",
                               str(spec_path)], capture_output=True, text=True)
        delta = netns.counter_delta(before, topo.counters())
    if proc.returncode != 0:
        raise GraphError(f"bus-traffic run axles={axles} {architecture} failed (exit {proc.returncode}): "
                         f"{proc.stderr.strip()[-1500:]}")
    graph = json.loads(Path(spec["output"]).read_text())
    per_host = {h: {"tx_bytes": d.tx_bytes, "rx_bytes": d.rx_bytes, "tx_packets": d.tx_packets,
                    "rx_packets": d.rx_packets} for h, d in delta.items()}
    return {"graph": graph, "wire": {"interface": "eth0" if netns_mode else "lo", "per_host": per_host,
                                     "tx_bytes": netns.total_tx_bytes(delta.values())}}


def run_entry(axles: int, architecture: str, measured: dict, *, cycle_s: float, bitrate: int) -> dict:
    """One entry of ``runs`` in the JSON (issue 7 item 4)."""
    graph = measured["graph"]
    sim_s = graph["sim_time_s"]
    if not sim_s > 0.0:
        raise GraphError(f"run axles={axles} {architecture} simulated no steps")
    entry = {"axles": axles, "architecture": architecture}
    # Message rates over the meter's window (after the warm-up); wire bytes over the whole run.
    # A topic the meter matched only after the window opened (DDS discovery under CPU load) is
    # rated over the part of the window it was subscribed for: from its first stamp to the end.
    window_start = sim_s - graph["window_s"]
    late = {t: sim_s - c["first_stamp_s"] for t, c in graph["topics"].items()
            if c.get("first_stamp_s") is not None and c["messages"] > 0 and c["first_stamp_s"] > window_start + 1e-9}
    summary = summarize(counts_from_json(graph["topics"]), architecture, graph["window_s"], late)
    if late:
        print(f"bus-traffic: note: axles={axles} {architecture}: the meter matched {len(late)} topic(s) after the "
              f"window opened; rated over their shorter windows (min {min(late.values()):.2f} s)", file=sys.stderr)
    entry["meter_late_topics"] = sorted(late)
    entry.update({k: v for k, v in summary.items() if k not in ("architecture", "duration_s", "per_topic")})
    wire = measured["wire"]
    entry["wire_bytes_per_s"] = wire["tx_bytes"] / sim_s if wire else None
    if wire:
        entry["wire"] = dict(wire, bytes_per_wall_s=wire["tx_bytes"] / graph["wall_time_s"])
        if "central" in wire["per_host"]:
            c = wire["per_host"]["central"]
            entry["central_host_wire_bytes_per_s"] = (c["tx_bytes"] + c["rx_bytes"]) / sim_s
    load = can_bus.bus_load(architecture, axles, cycle_s=cycle_s, bitrate_bit_s=bitrate)
    entry.update(load.as_dict())
    entry.update({"steps": graph["steps"], "sim_time_s": sim_s, "wall_time_s": graph["wall_time_s"],
                  "ride": graph.get("ride", {}), "per_topic": summary["per_topic"]})
    return entry


# --------------------------------------------------------------------------------------------- output

def _fmt(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def table(result: dict) -> str:
    head = (f"{'axles':>5} {'arch':<12} {'bus msg/s':>10} {'bus B/s':>10} {'ctrl B/s':>10} {'wire B/s':>10} "
            f"{'CAN fr/cyc':>10} {'CAN load%':>9} {'mon. load%':>10}")
    lines = [head, "-" * len(head)]
    for r in result["runs"]:
        lines.append(f"{r['axles']:>5} {r['architecture']:<12} {r['bus_msgs_per_s']:>10.1f} {r['bus_bytes_per_s']:>10.0f} "
                     f"{r['control_bus_bytes_per_s']:>10.0f} {_fmt(r['wire_bytes_per_s'], '10.0f'):>10} "
                     f"{r['can_frames_per_cycle']:>10d} {r['can_load_pct']:>9.1f} {r['can_monitoring_load_pct']:>10.1f}")
    lines.append(f"centralized fits a {result['can_bitrate_bit_s'] // 1000} kbit/s bus at a "
                 f"{result['can_cycle_s'] * 1e3:g} ms cycle under {result['can_load_limit_pct']:g} % worst-case load "
                 f"up to {result['centralized_max_axles']} axle(s) (with local position loops, references only: "
                 f"{result['centralized_refs_only_max_axles']})")
    return "\n".join(lines)


def plot(result: dict, out_dir: Path, fmt: str = "png") -> Path:
    """Write :func:`bus_figure` as ``out_dir/bus_traffic.<fmt>`` (png, svg or pdf, as compare's figures)."""
    from ..report.plots import DPI  # noqa: PLC0415

    if fmt not in FORMATS:
        raise ConfigError(f"figure format {fmt!r}: one of {', '.join(FORMATS)}")
    fig = bus_figure(result)  # selects the Agg backend before pyplot is imported here
    import matplotlib.pyplot as plt  # noqa: PLC0415

    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"bus_traffic.{fmt}"
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def bus_figure(result: dict):
    """The bus figure: shared-bus payload, UDP wire bytes and CAN load against the axle count.

    Axle counts are whole numbers (ticks at the counts that ran, never 2.2), every y axis starts at
    0 (a wire-bytes axis that starts at 40 kB/s makes a 10 % difference look like 3x), the legends
    sit under the panels instead of over the lines, and the 100 % line is labelled as the bus capacity.
    """
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, axes = plt.subplots(1, 3, figsize=(14, 5.2))
    styles = {"dcc": ("tab:green", "o"), "centralized": ("tab:red", "s")}
    for arch, (color, marker) in styles.items():
        runs = [r for r in result["runs"] if r["architecture"] == arch]
        if not runs:
            continue
        x = [r["axles"] for r in runs]
        # clip_on=False: the DCC's zero control traffic sits on the 0 line, its markers drawn whole
        axes[0].plot(x, [r["control_bus_bytes_per_s"] / 1e3 for r in runs], marker=marker, color=color,
                     label=f"{arch}: control-critical", clip_on=False)
        axes[0].plot(x, [r["bus_bytes_per_s"] / 1e3 for r in runs], marker=marker, color=color, ls="--",
                     label=f"{arch}: control + monitoring", clip_on=False)
        if all(r["wire_bytes_per_s"] is not None for r in runs):
            axes[1].plot(x, [r["wire_bytes_per_s"] / 1e3 for r in runs], marker=marker, color=color, label=arch, clip_on=False)
        axes[2].plot(x, [r["can_load_pct"] for r in runs], marker=marker, color=color, label=f"{arch}: control", clip_on=False)
        axes[2].plot(x, [r["can_total_load_pct"] for r in runs], marker=marker, color=color, ls="--",
                     label=f"{arch}: + monitoring", clip_on=False)
    axes[2].axhline(result["can_load_limit_pct"], color="k", lw=1, ls=":",
                    label=f"load limit {result['can_load_limit_pct']:g} %")
    axes[2].axhline(100.0, color="k", lw=1.2, label="bus capacity (100 %)")
    axes[2].annotate("100 % = bus full", xy=(0.01, 100.0), xycoords=("axes fraction", "data"),
                     xytext=(0, 3), textcoords="offset points", fontsize=8)
    axes[0].set(title="ROS graph: shared-bus payload", xlabel="axles", ylabel="kB per simulated s")
    axes[1].set(title=f"UDP wire bytes ({result.get('wire_mode') or 'not measured'})", xlabel="axles",
                ylabel="kB per simulated s")
    axes[2].set(title=f"CAN {result['can_bitrate_bit_s'] // 1000} kbit/s, worst-case stuffing",
                xlabel="axles", ylabel="load per cycle [%]")
    axle_counts = sorted({r["axles"] for r in result["runs"]})
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_xticks(axle_counts)
        if axle_counts:
            ax.set_xlim(axle_counts[0] - 0.3, axle_counts[-1] + 0.3)
        ax.set_ylim(bottom=0.0)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
        else:
            ax.text(0.5, 0.5, "not measured", transform=ax.transAxes, ha="center", va="center", color="0.4")
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------------------------- command

def run(args: argparse.Namespace) -> int:
    if args.worker:
        return _worker(args.worker)
    for axles in args.axles:
        if not MIN_AXLES <= axles <= MAX_AXLES:
            raise ConfigError(f"--axles {axles}: each count must be {MIN_AXLES}..{MAX_AXLES}")
    if not 0.0 < args.can_load_limit_pct <= 100.0:
        raise ConfigError(f"--can-load-limit-pct {args.can_load_limit_pct}: must be in (0, 100]")
    if not 0.0 <= args.warmup < args.duration:
        raise ConfigError(f"--warmup {args.warmup}: must be in [0, --duration {args.duration})")
    wire = not args.no_wire
    if wire:
        reason = netns.available()
        if reason:
            raise ConfigError(f"wire measurement needs network namespaces ({reason}); use --no-wire")
    from ..params import load_config  # noqa: PLC0415

    cycle_s = load_config().simulation.control_period_s
    base = Path(args.run_dir) if args.run_dir else Path(tempfile.mkdtemp(prefix="vehicle_dcc_bus_"))
    base.mkdir(parents=True, exist_ok=True)
    scenario_path = scenario_with_duration(args.scenario, args.duration, base)
    runs = []
    for axles in args.axles:
        for arch in args.architectures:
            print(f"bus-traffic: {axles} axles, {arch} ...", file=sys.stderr, flush=True)
            measured = measure_run(axles, arch, scenario_path, timing=args.timing, wire=wire, netns_mode=args.netns,
                                   run_dir=base / f"{axles}axle_{arch}", warmup_s=args.warmup)
            runs.append(run_entry(axles, arch, measured, cycle_s=cycle_s, bitrate=args.can_bitrate))
    limit = args.can_load_limit_pct
    result = {
        "runs": runs,
        "centralized_max_axles": can_bus.max_axles_within(limit, cycle_s=cycle_s, bitrate_bit_s=args.can_bitrate),
        "centralized_refs_only_max_axles": can_bus.max_axles_within(
            limit, cycle_s=cycle_s, bitrate_bit_s=args.can_bitrate, corner_status_up=False),
        "can_load_limit_pct": limit,
        "can_bitrate_bit_s": args.can_bitrate,
        "can_cycle_s": cycle_s,
        "scenario": str(scenario_path),
        "timing": args.timing,
        "wire_mode": ("netns per ECU, eth0 tx bytes" if args.netns else "one namespace, lo tx bytes") if wire
        else None,
        "rates_per": "simulated second",
    }
    print(table(result))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=1))
    if args.plots:
        print(f"plot: {plot(result, Path(args.plots), args.fmt)}")
    return 0


if __name__ == "__main__":
    # Worker entry: `python -m vehicle_dcc.commands.bus_traffic --worker SPEC` inside a namespace.
    worker_parser = argparse.ArgumentParser()
    add_arguments(worker_parser)
    sys.exit(run(worker_parser.parse_args()))
