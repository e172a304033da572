"""Where the DCC loses to the HPS at highway speed: body-acceleration RMS per frequency band, DCC over HPS.

On the ISO sweep (docs/results.md) the shipped corner is below HPS at 10-30 km/h and above it in PTP and
RMS at 40-60 km/h. This splits the body acceleration (the sweep's own roads, same seeds, realistic plant)
into frequency bands with Welch's method and prints DCC / HPS of each band's RMS, at the shipped 4 ms
corner period and at 1 ms (ProjectConfig.at_control_period, as tools/design/corner_period.py): the loss sits
mostly above ~16 Hz, at the ~20-30 Hz wheel/oil-column mode the 4 ms delay chain cannot damp, and a 30 km/h
road has no content above 23.6 Hz. Writes docs/data/high_speed_bands.json; tools/results_tables.py prints it (docs/controllers.md).

    .venv/bin/python tools/design/high_speed_bands.py --out docs/data/high_speed_bands.json
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from scipy.signal import welch

from vehicle_dcc.params import load_config
from vehicle_dcc.sim.engine import run_inproc
from vehicle_dcc.sim.road_families import iso_sweep

BANDS_HZ = ((0.5, 2.0), (2.0, 8.0), (8.0, 12.0), (12.0, 16.0), (16.0, 20.0), (20.0, 25.0), (25.0, 32.0),
            (32.0, 50.0))
ROADS = ("iso_A_60kmh", "iso_C_60kmh", "iso_D_60kmh", "iso_C_30kmh")   # the sweep's roads of these names
PERIODS_S = (0.004, 0.001)
SETTLE_S = 1.0        # the road's fade-in and the start transient left out
SEGMENT_S = 2.0       # Welch segments: 0.5 Hz resolution at any sample rate


def band_rms(accel: np.ndarray, period_s: float) -> list[float]:
    """RMS of ``accel`` [m/s^2] in each of BANDS_HZ, from its one-sided Welch density."""
    fs = 1.0 / period_s
    f, psd = welch(accel[int(round(SETTLE_S * fs)):], fs=fs, nperseg=int(round(SEGMENT_S * fs)))
    df = f[1] - f[0]
    return [float(np.sqrt(np.sum(psd[(f >= lo) & (f < hi)]) * df)) for lo, hi in BANDS_HZ]


def measure(period_s: float) -> dict:
    config = load_config().at_control_period(period_s)
    out = {}
    for road in iso_sweep():
        if not road.name.startswith(ROADS):
            continue
        runs = {c: run_inproc(config, road, c) for c in ("hps", "dcc")}
        bands = {c: band_rms(r.record.signals["body_accel_m_s2"], period_s) for c, r in runs.items()}
        m, h = runs["dcc"].metrics, runs["hps"].metrics
        out[road.name] = {
            "band_rms_ratio": [d / p for d, p in zip(bands["dcc"], bands["hps"])],
            "band_rms_hps_m_s2": bands["hps"],
            "ptp_ratio": m["body_accel_ptp"] / h["body_accel_ptp"],
            "rms_ratio": m["body_accel_rms"] / h["body_accel_rms"]}
        print(f"{period_s * 1e3:g} ms {road.name}: PTP {out[road.name]['ptp_ratio']:.2f}, bands "
              + " ".join(f"{r:.2f}" for r in out[road.name]["band_rms_ratio"]), file=sys.stderr, flush=True)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="JSON file to write")
    args = parser.parse_args(argv)
    data = {"what": "tools/design/high_speed_bands.py: DCC / HPS body-acceleration RMS per band, realistic plant, "
                    "ISO sweep roads",
            "bands_hz": [list(b) for b in BANDS_HZ],
            "periods": {f"{p * 1e3:g} ms": measure(p) for p in PERIODS_S}}
    with open(args.out, "w") as f:
        json.dump(data, f, indent=1, sort_keys=True)
        f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
