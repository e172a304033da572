"""Ablation of the velocity-compensated DCC corner (vehicle_dcc/control/force_loop.py): the four test roads
with parts of the law taken out, on the realistic plant (config/vehicle_dcc.yaml) and the ideal one
(config/ideal_actuator.yaml on top).

Variants (each on top of the configuration's own force_loop section, with dcc_corner_loop velocity_compensated):
  design            the law as configured
  no_force_lowpass  force_loop.force_filter_rad_s 0 (the ~22 Hz wheel/oil-column mode back in the loop)
  alpha_0           force_loop.rate_feedforward 0 (no stroke-rate feed-forward: the oil column uncancelled)
  alpha_1           force_loop.rate_feedforward 1 (all of it cancelled: no residual damping)
  no_lead           force_loop.lead_time_s 0
  study_lead        the study's lead, tau_L 8.2 ms, N 3.18
  no_gain_estimate  force_loop.valve_gain_adaptation_s 0 (the datasheet valve gain, no on-line estimate)
  stroke_servo      the old corner: impedance rule -> stroke set-point -> flow-linearised stroke servo
Per road and variant: body-acceleration peak-to-peak and RMS as ratios to the HPS on the same plant, the
valve's saturation fraction, and the valve current's r.m.s. above 20 Hz as a fraction of rated (the
limit-cycle detector, vehicle_dcc.sim.metrics.limit_cycle_metrics; worst corner).

Run: ``nice -n 10 .venv/bin/python tools/design/ablate_force_loop.py --out docs/data/ablation.json``
(about 60 in-process runs of 20 s; a few minutes on one core). Prints a markdown table per plant.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import default_config_dir, load_config
from vehicle_dcc.sim.engine import run_inproc
from vehicle_dcc.sim.metrics import limit_cycle_metrics

ROADS = ("convex7", "convex10", "unpaved30", "bump10")
VC = "velocity_compensated"
VARIANTS = {
    "design": {"force_loop": {"dcc_corner_loop": VC}},
    "no_force_lowpass": {"force_loop": {"dcc_corner_loop": VC, "force_filter_rad_s": 0.0}},
    "alpha_0": {"force_loop": {"dcc_corner_loop": VC, "rate_feedforward": 0.0}},
    "alpha_1": {"force_loop": {"dcc_corner_loop": VC, "rate_feedforward": 1.0}},
    "no_lead": {"force_loop": {"dcc_corner_loop": VC, "lead_time_s": 0.0}},
    "study_lead": {"force_loop": {"dcc_corner_loop": VC, "lead_time_s": 8.2e-3, "lead_ratio": 3.18}},
    "no_gain_estimate": {"force_loop": {"dcc_corner_loop": VC, "valve_gain_adaptation_s": 0.0}},
    "stroke_servo": {"force_loop": {"dcc_corner_loop": "stroke_servo"}},
}


def plant_configs(which: str) -> dict:
    plants = {"realistic": load_config(), "ideal": load_config(default_config_dir() / "ideal_actuator.yaml")}
    return plants if which == "both" else {which: plants[which]}


def run_one(config, scenario, controller: str) -> dict:
    result = run_inproc(config, scenario, controller)
    m = result.metrics
    hf = limit_cycle_metrics(result.record, config.actuator.rated_current_a)["valve_current_hf_rms_fraction"]
    return {"body_accel_ptp": m["body_accel_ptp"], "body_accel_rms": m["body_accel_rms"],
            "saturation_fraction": m["saturation_fraction"], "valve_current_hf_rms_fraction": hf}


def ablate(plant: str, base, roads, variants, log=print) -> dict:
    out = {"hps": {}, "variants": {}}
    for road in roads:
        scenario = load_scenario(road)
        hps = run_one(base, scenario, "hps")
        out["hps"][road] = {"body_accel_ptp": hps["body_accel_ptp"], "body_accel_rms": hps["body_accel_rms"]}
        for name in variants:
            raw = run_one(base.replace(**VARIANTS[name]), scenario, "dcc")
            out["variants"].setdefault(name, {})[road] = {
                "ptp_ratio": raw["body_accel_ptp"] / hps["body_accel_ptp"],
                "rms_ratio": raw["body_accel_rms"] / hps["body_accel_rms"],
                "saturation_fraction": raw["saturation_fraction"],
                "valve_current_hf_rms_fraction": raw["valve_current_hf_rms_fraction"],
            }
            log(f"  {plant} {road} {name}: {out['variants'][name][road]}")
    return out


def markdown(plant: str, result: dict, roads) -> str:
    lines = [f"### {plant} plant: ratio to HPS (PTP / RMS body acceleration), saturation, HF valve current",
             "", "| variant | " + " | ".join(roads) + " |", "|---|" + "---|" * len(roads)]
    for name, per_road in result["variants"].items():
        cells = []
        for road in roads:
            r = per_road[road]
            cells.append(f"{r['ptp_ratio']:.2f} / {r['rms_ratio']:.2f}, sat {100 * r['saturation_fraction']:.1f} %, "
                         f"HF {100 * r['valve_current_hf_rms_fraction']:.1f} %")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path, help="JSON file to write")
    parser.add_argument("--plant", choices=("both", "realistic", "ideal"), default="both")
    parser.add_argument("--roads", nargs="+", default=list(ROADS), help="scenarios (default: the four test roads)")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    args = parser.parse_args(argv)
    start = time.process_time()
    results = {}
    for plant, base in plant_configs(args.plant).items():
        results[plant] = ablate(plant, base, args.roads, args.variants, log=lambda s: print(s, file=sys.stderr))
        results[plant]["force_loop"] = base.force_loop.__dict__ | {"dcc_corner_loop": VC}
    doc = {"description": "tools/design/ablate_force_loop.py: DCC corner-law ablation; ratios to the HPS on the same "
                          "plant; HF = valve current r.m.s. above 20 Hz over rated, worst corner",
           "roads": list(args.roads), "plants": results}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    for plant, result in results.items():
        print(markdown(plant, result, args.roads) + "\n")
    print(f"({time.process_time() - start:.0f} s CPU; written {args.out})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
