"""What a faster local loop buys the DCC: the shipped corner at 4, 2 and 1 ms control periods.

In the DCC nothing crosses a bus, so a corner board may run its loop faster than the centralized scheme's
4 ms CAN cycle. The corner loop period is ``simulation.control_period_s`` (both engines; the RK4 step stays
0.4 ms: ``substeps`` = period / 0.4 ms, rounded; ProjectConfig.at_control_period). The loop's gains are
continuous-time quantities discretised exactly at each period (control/force_loop.py), so the same design runs unchanged; the command
delay stays one sample, i.e. shrinks with the period. Writes docs/data/corner_period.json: ratios to HPS of
body-acceleration PTP / RMS / W_k RMS, the limit-cycle detectors and saturation for the four test roads and two
60 km/h ISO roads (``periods``) and for the ISO A-D x 10-60 km/h sweep the tests use (``sweep``:
road_families.iso_sweep, the realism issue's "below HPS on every ISO road" target); the same and the margins
and the parameter-spread campaign for the corner designed for a 1 ms loop, config/dcc_corner_1ms.yaml, at its
1 ms (``designed_1ms``); the DCC's stability margins, linear and simulated, as `vehicle-dcc margins`
measures them (``margins``: docs/margins.md; a delay margin is in samples of that period, the table gives
milliseconds too); and the flat-road step's valve current that the limit-cycle rule reads, over the whole
band and below margin_search.JUDGEMENT_BAND_HZ (``flat_road_current``). tools/results_tables.py prints them.

    .venv/bin/python tools/design/corner_period.py --out docs/data/corner_period.json
"""
from __future__ import annotations

import argparse
import json
import sys

from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.sim import margin_search
from vehicle_dcc.sim.engine import run_inproc
from vehicle_dcc.sim.margins import margins_report
from vehicle_dcc.sim.road_families import iso_road, iso_sweep

PERIODS_S = (0.004, 0.002, 0.001)


def roads():
    return [load_scenario(n) for n in ("convex7", "convex10", "unpaved30", "bump10")] + [
        iso_road("A", 60.0, 7000, duration_s=6.0), iso_road("D", 60.0, 7001, duration_s=6.0)]


def measure(period_s: float) -> dict:
    out = against_hps(load_config().at_control_period(period_s), roads())
    for name, r in out.items():
        print(f"{period_s * 1e3:g} ms {name}: {r['ptp_ratio']:.3f} / {r['rms_ratio']:.3f}", file=sys.stderr, flush=True)
    return out


def _ratios(hps: dict, dcc: dict) -> dict:
    return {"ptp_ratio": dcc["body_accel_ptp"] / hps["body_accel_ptp"],
            "rms_ratio": dcc["body_accel_rms"] / hps["body_accel_rms"],
            "wk_rms_ratio": dcc["body_accel_wk_rms"] / hps["body_accel_wk_rms"],
            "valve_current_hf_rms_fraction": dcc["valve_current_hf_rms_fraction"],
            "stroke_hf_rms_m": dcc["stroke_hf_rms_m"], "hps_stroke_hf_rms_m": hps["stroke_hf_rms_m"],
            "saturation_fraction": dcc["saturation_fraction"]}


def against_hps(config, scenarios) -> dict:
    """Per scenario, the DCC against HPS with ``config`` (:func:`_ratios`)."""
    return {road.name: _ratios(run_inproc(config, road, "hps").metrics, run_inproc(config, road, "dcc").metrics)
            for road in scenarios}


def sweep(period_s: float) -> dict:
    """The DCC against HPS on every road of the ISO sweep (road_families.iso_sweep), at this period."""
    out = against_hps(load_config().at_control_period(period_s), iso_sweep())
    worst = max(out.values(), key=lambda r: max(r["ptp_ratio"], r["rms_ratio"], r["wk_rms_ratio"]))
    print(f"{period_s * 1e3:g} ms sweep: worst {worst['ptp_ratio']:.3f} / {worst['rms_ratio']:.3f} / "
          f"{worst['wk_rms_ratio']:.3f}", file=sys.stderr, flush=True)
    return out


DESIGNED_1MS = "dcc_corner_1ms"   # config/dcc_corner_1ms.yaml: design-corner's output for a 1 ms loop


def designed_1ms() -> dict:
    """The corner designed for a 1 ms loop at its 1 ms: the four test roads and the ISO sweep against HPS,
    its margins (as `vehicle-dcc margins`) and the parameter-spread campaign's summary (as `vehicle-dcc
    spread`, 100 draws, rows left out)."""
    from vehicle_dcc.params import builtin_overlay
    from vehicle_dcc.sim.spread import campaign

    config = load_config(builtin_overlay(DESIGNED_1MS))
    roads = against_hps(config, [load_scenario(n) for n in ("convex7", "convex10", "unpaved30", "bump10")])
    sweep_out = against_hps(config, iso_sweep())
    entry = margins_report(config, ("dcc",))["controllers"]["dcc"]
    entry["control_period_s"] = config.simulation.control_period_s
    spread = {k: v for k, v in campaign(config, 100).items() if k != "rows"}
    print(f"designed for 1 ms: test roads " + ", ".join(f"{n} {r['ptp_ratio']:.3f}/{r['rms_ratio']:.3f}"
                                                       for n, r in roads.items())
          + f"; spread limit cycles {spread['limit_cycles']}", file=sys.stderr, flush=True)
    return {"overlay": f"config/{DESIGNED_1MS}.yaml", "roads": roads, "sweep": sweep_out, "margins": entry,
            "spread": spread}


def margins(period_s: float) -> dict:
    """The DCC's margins at this period (margins_report's entry: linear and simulated)."""
    config = load_config().at_control_period(period_s)
    entry = margins_report(config, ("dcc",))["controllers"]["dcc"]
    entry["control_period_s"] = period_s
    lin, sim = entry["linear"], entry["simulated"]
    print(f"{period_s * 1e3:g} ms margins: linear GM {lin['gain_margin_db']:.2f} dB, delay {lin['delay_margin_samples']:.2f} "
          f"samples; simulated delay {sim['delay_margin_samples']} samples, valve {sim['valve_gain_margin_db']:.1f} dB, "
          f"force {sim['force_gain_margin_db']:.1f} dB", file=sys.stderr, flush=True)
    return entry


def flat_road_current(period_s: float) -> dict:
    """The nominal DCC's valve current on the margins' flat-road step, as the decay rule reads it (fractions of
    the rated current, worst corner): standing before the step, the second after it, the last second; over the
    whole band the period samples and below JUDGEMENT_BAND_HZ; and the rule's verdict on each."""
    config = load_config().at_control_period(period_s)
    rated = config.actuator.rated_current_a
    record = run_inproc(config, margin_search.flat_step_scenario(), "dcc").record
    current = record.signals["current_a"]
    end = record.steps * period_s
    out = {"judgement_band_hz": margin_search.JUDGEMENT_BAND_HZ}
    for band, signal in (("all", current), ("in_band", margin_search.band_limited_current(current, period_s))):
        standing = margin_search.window_rms(signal, period_s, 0.0, margin_search.STEP_TIME_S)
        early = margin_search.window_rms(signal, period_s, margin_search.STEP_TIME_S, margin_search.DECAY_WINDOW_S)
        late = margin_search.window_rms(signal, period_s, end - margin_search.DECAY_WINDOW_S, margin_search.DECAY_WINDOW_S)
        out[band] = {"standing_rms_fraction": standing / rated, "after_step_rms_fraction": early / rated,
                     "last_second_rms_fraction": late / rated, "late_over_early": late / early,
                     "decay_rule_limit_cycle": bool(late >= margin_search.NOT_DECAYING_RATIO * early
                                                    and late > margin_search.NOT_DECAYING_FLOOR_FRACTION * rated)}
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="JSON file to write")
    args = parser.parse_args()
    data = {"what": "tools/design/corner_period.py: the shipped DCC corner at each control period: ratios to HPS, "
                    "stability margins, the flat-road step's valve current",
            "periods": {f"{p * 1e3:g} ms": measure(p) for p in PERIODS_S},
            "sweep": {f"{p * 1e3:g} ms": sweep(p) for p in PERIODS_S},
            "margins": {f"{p * 1e3:g} ms": margins(p) for p in PERIODS_S},
            "flat_road_current": {f"{p * 1e3:g} ms": flat_road_current(p) for p in PERIODS_S},
            "designed_1ms": designed_1ms()}
    with open(args.out, "w") as f:
        json.dump(data, f, indent=1, sort_keys=True)
        f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
