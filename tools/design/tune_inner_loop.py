"""The systematic procedure that chose the first implementation's tuned NFITSMC (config/dcc_tuned.yaml).

It never looks at a road scenario or at the paper's Table 2/3: the only inputs are stroke-tracking
tests on the full nonlinear truck standing on a flat road and a standstill stability check of the
DCC force loop. Run: ``.venv/bin/python tools/design/tune_inner_loop.py [--samples N] [--refine M]``
(5-20 minutes on one core with the defaults, depending on load: most draws fail the first grid point and stop early;
deterministic: fixed seeds).

Test bench. Corner l1 servo-tracks x_d = A sin(2 pi f t) for 3 s, then x_d = 0 for 1.5 s, while the
other five corners hold x_d = 0 (the same six inner loops as in M-PID and DCC). Grid: A in
{5, 10, 20, 40} mm x f in {0.5, 1, 2, 3} Hz. Points whose peak rate A 2 pi f exceeds 0.3 m/s (half
the valve's no-load rate at 10 mA) are reported but not scored (40 mm at 2 and 3 Hz, 20 mm at 3 Hz).

Criterion. J = mean over the scored points of RMS(x1 - x_d) / A over t in [1, 3) s. Feasible only if,
at every scored point, (a) the valve of l1 is saturated <= 2 % of the tracking steps, (b) in the
last 0.75 s (after the sine stopped) every corner's stroke stays within 2 mm and its current within
0.5 mA peak-to-peak (no large oscillation, the failure of the first tuned set), (b') standstill:
after the 10 mm, 1 Hz sine all six servos hold x_d = 0 on the standing truck for 10 s more, and over the
last 2 s every stroke is within 0.2 mm peak-to-peak and has not stopped decaying (its PTP at most half of
that 4 s earlier, or below 0.01 mm: the noise floor). (b) alone let a ~2 mm, 24 Hz limit cycle of the
second tuned set pass (the 4 ms sample destabilizes the velocity-error feedback at the wheel/oil mode;
the fractional rate term's falling gain outside its linear zone bounds it at ~2 mm), and (c) the DCC with
these inner-loop gains on ``block_l1`` cut to 6 s (a 50 mm block ramped in under l1 of the standing
truck) ends with body acceleration RMS < 0.05 m/s^2 and every stroke within 1 mm peak-to-peak over
the last 1.5 s, both with the nominal b0 and with b0 / 1.5 (an inner loop 1.5x more aggressive than
designed: gain margin).

Search space (the paper's structure; docs/interpretation.md "Controllers"). The stroke plant is
velocity-type (tools/design/identify_b0.py: K_v ~ 60 (m/s)/A), so the NFITSMC gains are drawn as
loop-shaping quantities and mapped back: with g = K_v / b0 (the law's current-to-rate gain),
k1 (integral corner of k1 * integral, 1/s), c_v = k1 g (velocity-error loop gain of the k1 s term),
w_p = g sigma1 |10 mm|^(alpha1 - 1) (position-loop bandwidth at 10 mm), sigma2 g, and c_k = k2 g / phi
(velocity gain of the boundary-layer reaching term, k2 = 1.6 as the paper) give
b0 = K_v k1 / c_v, sigma1 = w_p 0.1 / g, sigma2 = (sigma2 g) / g, phi = k2 g / c_k. Categorical:
FDO off or L in {10, 30} with Levant's gains; the fractional terms' linear zone (off, or 1 mm /
10 mm, 0.01 / 0.1 m/s); the x_d prefilter 30, 60 or 150 rad/s. Stage 1: ``--samples`` log-uniform
draws (seed 3). Stage 2: ``--refine`` log-normal perturbations (x exp(N(0, 0.35))) of the best
feasible point so far (seed 4). The best feasible point is printed as a YAML overlay.
"""
from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
import json
import math
import random
import time

import numpy as np

from vehicle_dcc.sim.engine import run_inproc
from vehicle_dcc.params import load_config
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.sim.servo_bench import run_sine

RATE_GAIN_M_S_A = 60.0      # K_v from tools/design/identify_b0.py (1 mA step on the standing truck)
PAPER_K2 = 1.6
POINTS = [(a, f) for a in (0.005, 0.01, 0.02, 0.04) for f in (0.5, 1.0, 2.0, 3.0)]
SCORED = [(a, f) for a, f in POINTS if a * 2.0 * math.pi * f <= 0.3]
STANDSTILL_HOLD_S = 10.0    # criterion (b'): six servos hold 0 this long after the sine
STANDSTILL_PTP_M = 0.2e-3   # ... and end within this stroke peak-to-peak


def track(config, amplitude_m: float, frequency_hz: float, sine_s: float = 3.0, total_s: float = 4.5):
    """(RMS error [m], saturated fraction, late stroke PTP [m], late current PTP [A]) of one grid point.

    The bench is vehicle_dcc.sim.servo_bench.run_sine: l1 tracks the sine, the other five corners hold 0."""
    run = run_sine(config, amplitude_m, frequency_hz, sine_s=sine_s, total_s=total_s)
    tracking = (run.time_s >= 1.0) & (run.time_s < sine_s)
    late = run.time_s >= total_s - 0.75
    errors = run.strokes_m[tracking, 0] - run.reference_m[tracking]
    return (math.sqrt(float(np.mean(np.square(errors)))), float(np.mean(run.saturated[tracking])),
            float(np.max(np.ptp(run.strokes_m[late], axis=0))), float(np.max(np.ptp(run.currents_a[late], axis=0))))


def servo_standstill(config, hold_s: float = STANDSTILL_HOLD_S) -> tuple[float, float]:
    """(max stroke PTP [m] over the last 2 s, the same 4 s earlier) of six servos holding 0 after the
    10 mm, 1 Hz sine on l1 (3 s): a real standstill criterion, not a snapshot."""
    total_s = 3.0 + hold_s
    strokes = run_sine(config, 0.01, 1.0, sine_s=3.0, total_s=total_s).strokes_m
    window = int(round(2.0 / config.simulation.control_period_s))
    last = float(np.max(np.ptp(strokes[-window:], axis=0)))
    earlier = float(np.max(np.ptp(strokes[-3 * window:-2 * window], axis=0)))
    return last, earlier


def at_standstill(last_ptp_m: float, earlier_ptp_m: float) -> bool:
    """Criterion (b'): small and still decaying (or at the noise floor)."""
    return last_ptp_m <= STANDSTILL_PTP_M and (last_ptp_m <= 0.5 * earlier_ptp_m or last_ptp_m <= 1e-5)


def dcc_standstill(config, seconds: float = 6.0) -> tuple[float, float]:
    """(body accel RMS [m/s^2], max stroke PTP [m]) over the last 1.5 s of block_l1 with the DCC."""
    result = run_inproc(config, dataclasses.replace(load_scenario("block_l1"), duration_s=seconds), "dcc")
    s = result.record.signals
    late = s["time_s"] >= seconds - 1.5
    accel = s["body_accel_m_s2"][late]
    return float(np.sqrt(np.mean(accel * accel))), float(np.max(np.ptp(s["stroke_m"][late], axis=0)))


def evaluate(config) -> dict:
    """Score one gain set; stops at the first scored point that breaks a constraint."""
    table, ok, standstill = {}, True, None
    for point in [(0.01, 1.0)] + [p for p in POINTS if p != (0.01, 1.0)]:
        table[point] = track(config, *point)
        rms, sat, stroke_ptp, current_ptp = table[point]
        if point in SCORED and (sat > 0.02 or stroke_ptp > 2e-3 or current_ptp > 0.5e-3):
            ok = False
            break
        if point == (0.01, 1.0):
            standstill = servo_standstill(config)
            if not at_standstill(*standstill):
                ok = False
                break
    scored = [p for p in SCORED if p in table]
    out = {"J": float(np.mean([table[p][0] / p[0] for p in scored])), "feasible": False,
           "servo_standstill_mm": [round(v * 1e3, 4) for v in standstill] if standstill else None,
           "table": {f"{a * 1e3:g} mm {f:g} Hz": [round(v * s, 4) for v, s in zip(table[(a, f)], (1e3, 1, 1e3, 1e3))]
                     for a, f in table}}
    if ok:
        nominal = dcc_standstill(config)
        margin = dcc_standstill(config.replace(dcc={"smc_b0": config.dcc.smc_b0 / 1.5}))
        out["dcc_standstill"] = [nominal[0], nominal[1] * 1e3, margin[0], margin[1] * 1e3]
        out["feasible"] = nominal[0] < 0.05 and margin[0] < 0.05 and nominal[1] < 1e-3 and margin[1] < 1e-3
    return out


def gains_of(design: dict) -> dict:
    """Map the loop-shaping design quantities to DccParams fields (see the module docstring)."""
    g = design["cv"] / design["k1"]
    gains = {"smc_b0": RATE_GAIN_M_S_A * design["k1"] / design["cv"], "smc_k1": design["k1"],
             "smc_sigma1": design["wp"] * 0.1 / g, "smc_sigma2": design["s2g"] / g, "smc_k2": PAPER_K2,
             "smc_boundary_layer": PAPER_K2 * g / design["ck"], "observer_gains": (2.0, 1.5, 1.1),
             "observer_lipschitz": design["L"], "reference_filter_rad_s": design["wf"],
             "smc_linear_zone_m": design["zone_m"], "smc_linear_zone_m_s": design["zone_m_s"]}
    return gains


CATEGORICAL = {"L": [1e-9, 10.0, 30.0], "wf": [30.0, 60.0, 150.0],
               "zone": [(0.0, 0.0), (1e-3, 1e-2), (1e-2, 1e-2), (1e-2, 1e-1)]}
RANGES = {"k1": (0.1, 20.0), "cv": (0.003, 0.5), "wp": (3.0, 40.0), "s2g": (0.001, 0.1), "ck": (0.005, 0.3)}


def draw(rng: random.Random) -> dict:
    design = {k: math.exp(rng.uniform(math.log(lo), math.log(hi))) for k, (lo, hi) in RANGES.items()}
    design["L"] = rng.choice(CATEGORICAL["L"])
    design["wf"] = rng.choice(CATEGORICAL["wf"])
    design["zone_m"], design["zone_m_s"] = rng.choice(CATEGORICAL["zone"])
    return design


def perturb(rng: random.Random, design: dict) -> dict:
    new = {k: v * math.exp(rng.gauss(0.0, 0.35)) for k, v in design.items() if k in RANGES}
    new["L"] = rng.choice(CATEGORICAL["L"]) if rng.random() < 0.2 else design["L"]
    new["wf"] = rng.choice(CATEGORICAL["wf"]) if rng.random() < 0.2 else design["wf"]
    new["zone_m"], new["zone_m_s"] = (rng.choice(CATEGORICAL["zone"]) if rng.random() < 0.2
                                      else (design["zone_m"], design["zone_m_s"]))
    return new


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samples", type=int, default=600)
    parser.add_argument("--refine", type=int, default=400)
    parser.add_argument("--log", help="append every evaluated point as a JSON line to this file")
    args = parser.parse_args()
    # The first implementation's structure, where this search ran: the paper's NFITSMC, no force filter, rigid
    # servo-mode corners, the paper's impedance gains (config/paper_simulation.yaml); only the inner loop's
    # gains are searched. (The built-in defaults now run the flow-linearised servo: docs/controllers.md.)
    base = load_config(Path(__file__).resolve().parents[2] / "config" / "paper_simulation.yaml")
    log = open(args.log, "a") if args.log else None
    best = None
    started = time.perf_counter()

    def consider(design, stage):
        nonlocal best
        result = evaluate(base.replace(dcc=gains_of(design)))
        result.update(stage=stage, design=design)
        if log:
            log.write(json.dumps(result) + "\n")
            log.flush()
        if result["feasible"] and (best is None or result["J"] < best["J"]):
            best = result
            print(f"[{time.perf_counter() - started:6.0f} s] {stage}: feasible J = {result['J']:.3f}", flush=True)

    rng = random.Random(3)
    for _ in range(args.samples):
        consider(draw(rng), "search")
    rng = random.Random(4)
    for _ in range(args.refine if best is not None else 0):
        consider(perturb(rng, best["design"]), "refine")
    if best is None:
        print("no feasible gain set found")
        return 1
    print(f"best J = {best['J']:.3f} (mean RMS error / amplitude over the scored points)")
    print("tracking per point [RMS mm, saturated fraction, late stroke PTP mm, late current PTP mA]:")
    for point, values in best["table"].items():
        print(f"  {point:>12s}: {values}")
    print(f"servo standstill [stroke PTP mm, last 2 s and 4 s earlier]: {best['servo_standstill_mm']}")
    print(f"DCC standstill [accel RMS, stroke PTP mm] nominal and b0/1.5: {best['dcc_standstill']}")
    print("overlay (/**: ros__parameters: dcc:):")
    for key, value in gains_of(best["design"]).items():
        print(f"  {key}: {list(value) if isinstance(value, tuple) else float(f'{value:.4g}')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
