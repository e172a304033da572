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
import json
import sys
import tempfile
from pathlib import Path

from ..architectures import BUS_SCHEMES
from ..bus import can as can_bus
from ..bus import netns
from ..bus.traffic import counts_from_json, summarize
from ..corners import MAX_AXLES, MIN_AXLES
from ..errors import ConfigError, GraphError
from ..report.plots import FORMATS
from ..report.traffic import plot
from ..ros.traffic_runs import measure_run, run_worker, scenario_file

NAME = "bus-traffic"
HELP = "measure messages, bytes, wire bytes and CAN load of DCC vs centralized control per axle count"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--axles", type=int, nargs="+", default=[2, 3, 4, 5, 6],
                        help=f"axle counts to run ({MIN_AXLES}..{MAX_AXLES}; default 2 3 4 5 6)")
    parser.add_argument("--architectures", nargs="+", choices=BUS_SCHEMES,
                        default=list(BUS_SCHEMES), help="default: both")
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


# --------------------------------------------------------------------------------------------- results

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


# --------------------------------------------------------------------------------------------- command

def _check(args: argparse.Namespace) -> None:
    """Each bad value as one error line naming it."""
    for axles in args.axles:
        if not MIN_AXLES <= axles <= MAX_AXLES:
            raise ConfigError(f"--axles {axles}: each count must be {MIN_AXLES}..{MAX_AXLES}")
    if not 0.0 < args.can_load_limit_pct <= 100.0:
        raise ConfigError(f"--can-load-limit-pct {args.can_load_limit_pct}: must be in (0, 100]")
    if not 0.0 <= args.warmup < args.duration:
        raise ConfigError(f"--warmup {args.warmup}: must be in [0, --duration {args.duration})")
    if not args.no_wire:
        reason = netns.available()
        if reason:
            raise ConfigError(f"wire measurement needs network namespaces ({reason}); use --no-wire")


def run(args: argparse.Namespace) -> int:
    if args.worker:
        return run_worker(args.worker)
    _check(args)
    from ..model.scenarios import load_scenario, with_duration  # noqa: PLC0415
    from ..params import load_config  # noqa: PLC0415

    wire = not args.no_wire
    cycle_s = load_config().simulation.control_period_s
    scenario = with_duration(load_scenario(args.scenario), args.duration, cycle_s)
    base = Path(args.run_dir) if args.run_dir else Path(tempfile.mkdtemp(prefix="vehicle_dcc_bus_"))
    base.mkdir(parents=True, exist_ok=True)
    scenario_path = scenario_file(scenario, base)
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
