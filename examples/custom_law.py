#!/usr/bin/env python3
"""A corner law of your own, in your own file: registered, run in process and on the ROS 2 graph.

The law here is the simplest one a hydraulic strut can run: a proportional stroke hold. Each corner
commands a valve current proportional to how far its stroke has left the static position, so the strut
behaves like a stiff spring around its ride height:

    i = clip(-K_p * (x - x_0), -i_rated, +i_rated)      [A]

with x the stroke [m] from the corner's stroke sensor, x_0 = 0 the static stroke, and K_p [A/m] chosen
from the valve so that the stroke loop's bandwidth is ``--bandwidth-hz``: a current i moves the piston at
about K_q * sqrt(p_s / 2) / A_cap * i, so K_p = 2 pi f_b A_cap / (K_q sqrt(p_s / 2)).

Nothing in the vehicle_dcc package changes for it. This file:
1. defines the law (a class with ``update_values``: numbers in, a current out, telemetry in attributes);
2. registers it with ``vehicle_dcc.control.registry.register_corner_law`` and an architecture that runs
   it at every corner with ``vehicle_dcc.architectures.register_architecture``;
3. runs it in process (``run_inproc``) and, with ``--ros``, on the ROS graph (``run_ros``: six
   corner_controller processes, each importing this file again to find the law), and checks that both
   records are the same bit for bit (every signal the plant records; the corners' own telemetry goes to
   their telemetry topics, not to the plant).

    python examples/custom_law.py                 # in process, convex10 for 2 s
    python examples/custom_law.py --ros           # also on the ROS graph, compared bit for bit

Exit status 0 when every run finished (and, with --ros, the records agree); 1 otherwise.
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from vehicle_dcc.architectures import Architecture, register_architecture
from vehicle_dcc.control.registry import CornerLawBase, register_corner_law
from vehicle_dcc.errors import VehicleDccError
from vehicle_dcc.params import ProjectConfig

LAW = "stroke_hold"
BANDWIDTH_HZ = 2.0


class StrokeHold(CornerLawBase):
    """Proportional stroke hold of one corner (module docstring)."""

    def __init__(self, corner: str, config: ProjectConfig, bandwidth_hz: float = BANDWIDTH_HZ) -> None:
        actuator = config.actuator
        # piston speed per ampere near the static pressures: the valve's flow gain at half the supply
        velocity_per_amp = actuator.flow_gain_m3_s_a_sqrt_pa * math.sqrt(0.5 * actuator.supply_pressure_pa) \
            / actuator.cap_area_m2
        self.corner = corner
        self.cap_area_m2, self.rod_area_m2 = actuator.cap_area_m2, actuator.rod_area_m2
        self.gain_a_m = 2.0 * math.pi * bandwidth_hz / velocity_per_amp
        self.rated_a = actuator.rated_current_a

    def update_values(self, step, cap_pressure_pa, rod_pressure_pa, stroke_m, stroke_rate_m_s, reference=None):
        raw = -self.gain_a_m * stroke_m
        current = min(max(raw, -self.rated_a), self.rated_a)
        self.current_a = current
        self.saturated = current != raw
        # telemetry (CornerTelemetry.msg): the strut force from the two chamber pressures
        self.actuator_force_n = cap_pressure_pa * self.cap_area_m2 - rod_pressure_pa * self.rod_area_m2
        return current


# Registered when this file is imported: by this script, and by each node process the orchestrator starts
# (it hands them this file's path, see vehicle_dcc.architectures.user_modules_environment).
register_corner_law(LAW, StrokeHold, description="proportional stroke hold (examples/custom_law.py)")
register_architecture(Architecture(LAW, "stroke hold", corner_law=LAW, central_law=None, suspension="active",
                                   bus="dcc"))


def _parse(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="convex10", help="built-in scenario name or YAML file (default convex10)")
    parser.add_argument("--duration", type=float, default=2.0, metavar="S",
                        help="simulated seconds of the run (default 2.0)")
    parser.add_argument("--ros", action="store_true",
                        help="also run on the ROS 2 graph and compare both records bit for bit")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.duration) and args.duration > 0.0):
        parser.error(f"--duration {args.duration}: must be a number of seconds > 0")
    return args


def main(argv=None) -> int:
    args = _parse(argv)
    from vehicle_dcc import load_config, load_scenario, run_inproc  # noqa: PLC0415
    from vehicle_dcc.model.scenarios import with_duration  # noqa: PLC0415

    try:
        config = load_config()
        scenario = with_duration(load_scenario(args.scenario), args.duration, config.simulation.control_period_s)
        runs = {"hps": run_inproc(config, scenario, "hps"), LAW: run_inproc(config, scenario, LAW)}
        for name, run in runs.items():
            m = run.metrics
            print(f"in process, {name:12s}: body acceleration RMS {m['body_accel_rms']:.4f} m/s^2, "
                  f"PTP {m['body_accel_ptp']:.4f} m/s^2, {run.steps} steps")
        if not args.ros:
            return 0
        from vehicle_dcc import run_ros  # noqa: PLC0415

        graph = run_ros(config, scenario, LAW)
    except VehicleDccError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    from vehicle_dcc.sim.engine import TELEMETRY_ONLY_FIELDS  # noqa: PLC0415

    # Every signal the plant records, byte for byte. The corners' internal telemetry (TELEMETRY_ONLY_FIELDS)
    # never reaches the plant on the graph: it travels on each corner's telemetry topic (a bag has it).
    ours, theirs = runs[LAW].record.signals, graph.record.signals
    differing = sorted(k for k in ours if k not in TELEMETRY_ONLY_FIELDS and (
        k not in theirs or ours[k].shape != theirs[k].shape
        or not np.array_equal(ours[k].view(np.uint8), theirs[k].view(np.uint8))))
    print(f"on the ROS graph, {LAW}: {graph.steps} steps, {graph.real_time_factor:.2f}x real time; "
          + ("the record is bit-identical to the in-process run" if not differing
             else f"signals differ from the in-process run: {', '.join(differing)}"))
    return 0 if not differing else 1


if __name__ == "__main__":
    sys.exit(main())
