"""What a faster local loop buys the DCC: the shipped corner at 4, 2 and 1 ms control periods.

In the DCC nothing crosses a bus, so a corner board may run its loop faster than the centralized scheme's
4 ms CAN cycle. The corner loop period is ``simulation.control_period_s`` (both engines; the RK4 step stays
0.4 ms: ``substeps`` = period / 0.4 ms, rounded). The loop's gains are continuous-time quantities
discretised exactly at each period (control/force_loop.py), so the same design runs unchanged; the command
delay stays one sample, i.e. shrinks with the period. Writes docs/data/corner_period.json (ratios to HPS of
body-acceleration PTP / RMS / W_k RMS, the limit-cycle detectors, saturation) for the four test roads and two
60 km/h ISO roads; tools/results_tables.py prints it.

    .venv/bin/python bench/corner_period.py --out docs/data/corner_period.json
"""
from __future__ import annotations

import argparse
import json
import sys

from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.sim.engine import run_inproc
from vehicle_dcc.sim.road_families import iso_road

PERIODS_S = (0.004, 0.002, 0.001)
INTEGRATION_STEP_S = 0.0004


def roads():
    return [load_scenario(n) for n in ("convex7", "convex10", "unpaved30", "bump10")] + [
        iso_road("A", 60.0, 7000, duration_s=6.0), iso_road("D", 60.0, 7001, duration_s=6.0)]


def measure(period_s: float) -> dict:
    config = load_config().replace(simulation={"control_period_s": period_s,
                                               "substeps": max(1, round(period_s / INTEGRATION_STEP_S))})
    out = {}
    for road in roads():
        hps = run_inproc(config, road, "hps").metrics
        m = run_inproc(config, road, "dcc").metrics
        out[road.name] = {"ptp_ratio": m["body_accel_ptp"] / hps["body_accel_ptp"],
                          "rms_ratio": m["body_accel_rms"] / hps["body_accel_rms"],
                          "wk_rms_ratio": m["body_accel_wk_rms"] / hps["body_accel_wk_rms"],
                          "valve_current_hf_rms_fraction": m["valve_current_hf_rms_fraction"],
                          "stroke_hf_rms_m": m["stroke_hf_rms_m"], "saturation_fraction": m["saturation_fraction"]}
        print(f"{period_s * 1e3:g} ms {road.name}: {out[road.name]['ptp_ratio']:.3f} / {out[road.name]['rms_ratio']:.3f}",
              file=sys.stderr, flush=True)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="JSON file to write")
    args = parser.parse_args()
    data = {"what": "bench/corner_period.py: the shipped DCC corner at each control period, ratios to HPS",
            "periods": {f"{p * 1e3:g} ms": measure(p) for p in PERIODS_S}}
    with open(args.out, "w") as f:
        json.dump(data, f, indent=1, sort_keys=True)
        f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
