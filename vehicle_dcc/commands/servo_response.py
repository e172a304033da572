"""Measure the stroke servo on the standing truck: sine tracking, bandwidth, standstill, robustness.

Corner l1 tracks 5-40 mm sines at 0.5-3 Hz while the other five corners hold 0 (the inner loop of
``servo.inner_loop``, the same one DCC and M-PID use; the servo-mode base impedance is switched off
so the position servo itself is measured). Then a 2 mm frequency sweep (0.5-20 Hz in 0.25 Hz steps)
gives the bandwidth, a 10 s hold after the 10 mm, 1 Hz sine gives each corner's standstill stroke
peak-to-peak, and the whole set is repeated with one extra sample of delay, the plant's bulk modulus
x 0.7 and its flow gain x 0.7 and x 1.3. Definitions: vehicle_dcc/sim/servo_bench.py. In process,
deterministic, about a minute.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._runner import output_directory, text_table, write_json

NAME = "servo-response"
HELP = "measure the stroke servo on the standing truck (tracking, bandwidth, standstill, robustness)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", action="append", metavar="FILE",
                        help="parameter file layered over the built-in one (repeatable, later wins)")
    parser.add_argument("--json", metavar="FILE", help="write every figure as JSON here")
    parser.add_argument("--plots", metavar="DIR", help="write the tracking and frequency-response figures here")


def _fmt(report: dict) -> list[str]:
    from ..sim.servo_bench import sine_error  # noqa: PLC0415

    return [f"{sine_error(report, 0.01, 1.0) * 1e3:.3f}", f"{sine_error(report, 0.02, 2.0) * 1e3:.3f}",
            f"{report['bandwidth_hz']:.2f}", f"{report['bandwidth_above_body_mode_hz']:.2f}",
            f"{report['standstill_max_ptp_m'] * 1e3:.4f}" + ("" if report["standstill_decaying"] else " (not decaying)"),
            f"{100.0 * report['saturated_fraction_within_valve_rate']:.1f}"]


def format_table(report: dict) -> str:
    header = ["case", "10mm/1Hz RMS [mm]", "20mm/2Hz RMS [mm]", "BW [Hz]", "BW above body mode [Hz]",
              "standstill PTP [mm]", "saturated [%]"]
    rows = [["nominal", *_fmt(report)]] + [[name, *_fmt(r)] for name, r in report["robustness"].items()]
    return text_table(f"stroke servo: {report['inner_loop']}", header, rows)


def run(args: argparse.Namespace) -> int:
    from ..params import load_config  # noqa: PLC0415
    from ..sim.servo_bench import full_report  # noqa: PLC0415

    config = load_config(*(args.params or []))
    if args.plots:
        output_directory(args.plots, "--plots")
    interactive = sys.stderr.isatty()

    def progress(text: str) -> None:
        if interactive:
            print(f"\rservo-response: {text:<60}", end="", file=sys.stderr, flush=True)

    report = full_report(config, progress=progress)
    if interactive:
        print("\r" + " " * 80 + "\r", end="", file=sys.stderr, flush=True)
    print(format_table(report))
    write_json(args.json, report)
    if args.plots:
        from ..report.plots import servo_response_figures  # noqa: PLC0415

        for path in servo_response_figures(config, report, Path(args.plots)):
            print(f"wrote {path}")
    return 0
