"""A documented gain search for the paper's law on the velocity-type model (``servo.inner_loop: nfitsmc_velocity``).

Issue 11 item 2 asks whether the NFITSMC + FDO, reduced to x1' = f + b0 u with the FDO on the stroke
alone, has a stable, useful design on this plant. The search uses only the servo bench
(vehicle_dcc/sim/servo_bench.py: the standing truck, l1 tracks a sine, five corners hold 0); no road.

Space (log-uniform unless said): b0 in [30, 150] (m/s)/A around the identified K_v ~ 60-70; the position
loop rate w_p = sigma1 * eps^(alpha1 - 1) in [2, 80] /s at the linear-zone edge eps (so sigma1 follows),
eps in {1 mm, 10 mm} (or 0: the pure fractional power), k1 in [0.1, 60] /s, k2 in [1e-4, 0.05] m/s with
phi in [1e-3, 0.05] m, FDO Lipschitz bound L in {1e-9 (off), 1, 10, 100, 1000} with Levant's gains
(2, 1.5, 1.1). alpha1 = 0.5 (the paper's). Seed 11, ``--samples`` draws.

Score: feasible if the 10 mm / 1 Hz sine has <= 1 % saturation and the standstill after it is
<= 0.02 mm peak-to-peak and decaying (the issue's criteria); among the feasible, the lowest 10 mm / 1 Hz
RMS error. Prints every feasible draw and the best as a YAML overlay; ``--json`` writes all draws.
Run: .venv/bin/python tools/design/search_nfitsmc_velocity.py --samples 200 --json out/nfitsmc_velocity.json
"""
from __future__ import annotations

import argparse
import json
import math
import random
import sys

from vehicle_dcc.sim import servo_bench
from vehicle_dcc.params import load_config


def draw(rng: random.Random) -> dict:
    def logu(lo, hi):
        return math.exp(rng.uniform(math.log(lo), math.log(hi)))

    eps = rng.choice([0.0, 0.001, 0.01])
    wp = logu(2.0, 80.0)
    edge = eps if eps > 0.0 else 0.01
    return {"smc_b0": logu(30.0, 150.0), "smc_sigma1": wp * edge ** 0.5, "smc_linear_zone_m": eps,
            "smc_k1": logu(0.1, 60.0), "smc_k2": logu(1e-4, 0.05), "smc_boundary_layer": logu(1e-3, 0.05),
            "observer_lipschitz": rng.choice([1e-9, 1.0, 10.0, 100.0, 1000.0]),
            "observer_gains": [2.0, 1.5, 1.1], "smc_alpha1": 0.5, "smc_linear_zone_m_s": 0.0}


def evaluate(base, gains: dict) -> dict:
    config = base.replace(dcc=gains, servo={"inner_loop": "nfitsmc_velocity"})
    point = servo_bench.sine_point(config, 0.01, 1.0)
    out = {"gains": gains, "rms_10mm_1hz_m": point["rms_error_m"], "saturated": point["saturated_fraction"]}
    if not math.isfinite(point["rms_error_m"]) or point["saturated_fraction"] > 0.01:
        out["feasible"] = False
        return out
    still = servo_bench.standstill(config)
    out.update(standstill_max_ptp_m=still["standstill_max_ptp_m"], decaying=still["standstill_decaying"])
    out["feasible"] = still["standstill_max_ptp_m"] <= 0.02e-3 and still["standstill_decaying"]
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=200)
    parser.add_argument("--json", metavar="FILE")
    args = parser.parse_args(argv)
    if args.samples < 1:
        parser.error(f"--samples {args.samples}: must be at least 1")
    base = load_config()
    rng = random.Random(11)
    results = []
    for i in range(args.samples):
        r = evaluate(base, draw(rng))
        results.append(r)
        feasible = [x for x in results if x["feasible"]]
        best = min((x["rms_10mm_1hz_m"] for x in feasible), default=math.nan)
        print(f"\r[{i + 1}/{args.samples}] feasible {len(feasible)}, best 10 mm/1 Hz RMS {best * 1e3:.3f} mm",
              end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    feasible = sorted((x for x in results if x["feasible"]), key=lambda x: x["rms_10mm_1hz_m"])
    print(f"{len(feasible)} of {len(results)} draws feasible")
    for x in feasible[:10]:
        print(f"  RMS {x['rms_10mm_1hz_m'] * 1e3:.3f} mm, standstill {x['standstill_max_ptp_m'] * 1e3:.4f} mm: "
              f"{json.dumps(x['gains'])}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
