"""``vehicle-dcc design-impedance``: run the impedance design procedure and write its overlay.

The procedure, its design roads, objective and constraints are vehicle_dcc.sim.impedance_design;
this module is the command around it: arguments, progress line, output files and the map figure.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..sim.impedance_design import (DEFAULT_CANDIDATES, DEFAULT_DAMPING, DEFAULT_STIFFNESS, PAPER_POINT, Progress,
                                    design, impedance_map, overlay_text, point_ratios)
from ._executor import add_executor_arguments, check_executor_arguments, executor_for
from ._runner import output_directory

NAME = "design-impedance"
HELP = "design the DCC impedance (K_d, B_d) on non-test design roads under ride constraints; write an overlay"

DEFAULT_OUTPUT = "config/impedance_designed.yaml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", action="append", metavar="FILE",
                        help="parameter file layered over the built-in one (repeatable, later wins); K_f, K_I, "
                             "the actuator and the HPS come from here")
    parser.add_argument("--stiffness", metavar="LIST", help="comma-separated k_eff grid [N/m] (default "
                        + ",".join(f"{v:g}" for v in DEFAULT_STIFFNESS) + ")")
    parser.add_argument("--damping", metavar="LIST", help="comma-separated b_eff grid [N s/m] (default "
                        + ",".join(f"{v:g}" for v in DEFAULT_DAMPING) + ")")
    parser.add_argument("--candidates", type=int, default=DEFAULT_CANDIDATES, metavar="N",
                        help=f"check at most N feasible points on the real DCC, best first (default {DEFAULT_CANDIDATES})")
    parser.add_argument("--output", default=DEFAULT_OUTPUT, metavar="FILE",
                        help=f"write the overlay parameter file here (default {DEFAULT_OUTPUT})")
    parser.add_argument("--json", metavar="FILE", help="write the grid, every point's numbers and the choice here")
    parser.add_argument("--plots", metavar="DIR",
                        help="write the ideal-impedance map (worst ratio against HPS on the test scenarios, display "
                             "only) into this directory")
    add_executor_arguments(parser)   # the runs go through the study engine (vehicle_dcc.study.runner)




def parse_grid(text: str | None, default: tuple[float, ...], flag: str, unit: str) -> tuple[float, ...]:
    """A comma-separated list of positive finite numbers (sorted, unique), or ``default``."""
    if text is None:
        return default
    values = []
    for item in text.split(","):
        item = item.strip()
        try:
            value = float(item)
        except ValueError:
            raise ConfigError(f"{flag} {text!r}: {item!r} is not a number (give comma-separated values in "
                              f"{unit})") from None
        if not (math.isfinite(value) and value > 0.0):
            raise ConfigError(f"{flag} {text!r}: {item!r} must be a positive finite number in {unit}")
        values.append(value)
    return tuple(sorted(set(values)))


def _check_writable(path: str, flag: str) -> None:
    """Fail before the (minutes-long) run if ``path`` clearly cannot be written."""
    if not str(path).strip():
        raise ConfigError(f"{flag} {path!r}: an empty path")
    target = Path(path)
    if target.is_dir():
        raise ConfigError(f"{flag} {path!r}: is a directory, expected a file name")
    parent = target.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise ConfigError(f"{flag} {path!r}: cannot write there ({parent} is not a writable directory)")


def _write(path: str, text: str, flag: str) -> None:
    try:
        target = Path(path)
        if target.parent and not target.parent.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text)
    except OSError as err:
        raise ConfigError(f"{flag} {path!r}: cannot write: {err.strerror}") from err


def map_figure(result: dict[str, Any], path: Path) -> Path:
    """The ideal-impedance map as a PNG: worst ratio against HPS over (k_eff, b_eff)."""
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415
    import numpy as np  # noqa: PLC0415
    from matplotlib.colors import TwoSlopeNorm  # noqa: PLC0415

    mp = result["map"]
    k = np.array(mp["stiffness_n_m"])
    b = np.array(mp["damping_n_s_m"])
    z = np.array(mp["worst_ratio"])

    def edges(v):
        lv = np.log10(v)
        if len(lv) == 1:
            return 10 ** np.array([lv[0] - 0.1, lv[0] + 0.1])
        mid = (lv[:-1] + lv[1:]) / 2
        return 10 ** np.concatenate([[lv[0] - (mid[0] - lv[0])], mid, [lv[-1] + (lv[-1] - mid[-1])]])

    fig, ax = plt.subplots(figsize=(9.5, 6.5))
    vmax = max(float(np.nanmax(z)), 1.05)
    norm = TwoSlopeNorm(vmin=min(float(np.nanmin(z)), 0.95), vcenter=1.0, vmax=vmax)
    mesh = ax.pcolormesh(edges(b), edges(k), z, cmap="RdYlGn_r", norm=norm, shading="flat")
    if len(k) > 1 and len(b) > 1:
        ax.contour(b, k, z, levels=[1.0], colors="k", linewidths=1.2)
    from matplotlib.patches import Rectangle  # noqa: PLC0415

    k_edges, b_edges = edges(k), edges(b)
    infeasible = {(p["stiffness_n_m"], p["damping_n_s_m"]) for p in result["grid"] if not p["feasible_ideal"]}
    hatched = False
    for i, kv in enumerate(k):
        for j, bv in enumerate(b):
            bad = (kv, bv) in infeasible
            # the value sits between the cell's centre and its upper edge, clear of the markers
            ax.text(bv, math.sqrt(kv * k_edges[i + 1]), f"{z[i, j]:.2f}", ha="center", va="center", fontsize=6.5,
                    color="0.3" if bad else "black", fontweight="normal" if bad else "bold")
            if bad:
                ax.add_patch(Rectangle((b_edges[j], k_edges[i]), b_edges[j + 1] - b_edges[j],
                                       k_edges[i + 1] - k_edges[i], fill=False, hatch="///", edgecolor="0.3",
                                       linewidth=0.0, label=None if hatched else
                                       "hatched: breaks a design constraint on the design roads"))
                hatched = True

    def value_at(kv, bv):
        hits = [z[i, j] for i, ki in enumerate(k) for j, bj in enumerate(b) if ki == kv and bj == bv]
        return f", worst ratio {hits[0]:.2f}" if hits else ""

    if result.get("chosen"):
        c = result["chosen"]
        ax.scatter([c["damping_n_s_m"]], [c["stiffness_n_m"]], marker="*", s=200, color="blue", edgecolors="white",
                   zorder=5, label=f"chosen ({c['stiffness_n_m']:.3g} N/m, {c['damping_n_s_m']:.3g} N s/m"
                                   f"{value_at(c['stiffness_n_m'], c['damping_n_s_m'])})")
    ax.scatter([PAPER_POINT[1]], [PAPER_POINT[0]], marker="X", s=130, color="black", edgecolors="white", zorder=5,
               label=f"paper, N/mm reading (6e5 N/m, 1.6e4 N s/m{value_at(*PAPER_POINT)})")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("b_eff = B_d/(K_f unit) [N s/m]")
    ax.set_ylabel("k_eff = K_d/(K_f unit) [N/m]")
    ax.set_title("Ideal impedance vs HPS: worst of body-accel PTP and RMS ratio over convex7, convex10, unpaved30, "
                 "bump10\n(< 1 beats HPS on all four; black line = 1). Test scenarios used only to DISPLAY: the "
                 "point was chosen on the design roads", fontsize=9)
    fig.colorbar(mesh, ax=ax, label="worst ideal/HPS ratio")
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _stderr_line() -> Progress:
    width = [0]

    def show(text: str) -> None:
        line = f"design-impedance: {text}"
        pad = max(width[0] - len(line), 0)
        width[0] = len(line)
        print("\r" + line + " " * pad, end="", file=sys.stderr, flush=True)
    return show


def run(args: argparse.Namespace) -> int:
    from ..params import load_config  # noqa: PLC0415

    stiffness = parse_grid(args.stiffness, DEFAULT_STIFFNESS, "--stiffness", "N/m")
    damping = parse_grid(args.damping, DEFAULT_DAMPING, "--damping", "N s/m")
    if args.candidates < 1:
        raise ConfigError(f"--candidates {args.candidates}: must be at least 1")
    for flag, path in (("--output", args.output), ("--json", args.json)):
        if path is not None:
            _check_writable(path, flag)
    check_executor_arguments(args)
    plots = output_directory(args.plots, "--plots") if args.plots else None
    config = load_config(*(args.params or []))
    progress = _stderr_line()
    with executor_for(args) as executor:
        run_many = executor.run_many
        try:
            result = design(config, stiffness, damping, candidates=args.candidates, progress=progress,
                            run_many=run_many)
            if plots is not None:
                result["map"] = impedance_map(config, stiffness, damping, progress=progress, run_many=run_many)
                marked = {"paper": PAPER_POINT}
                if result["chosen"] is not None:
                    marked["chosen"] = (result["chosen"]["stiffness_n_m"], result["chosen"]["damping_n_s_m"])
                result["map"]["marked_points"] = {
                    name: {"stiffness_n_m": k, "damping_n_s_m": b,
                           "ratios": point_ratios(config, k, b, run_many=run_many, progress=progress)}
                    for name, (k, b) in marked.items()}
        finally:
            print(file=sys.stderr)
    chosen = result["chosen"]
    if args.json:
        _write(args.json, json.dumps(result, indent=2) + "\n", "--json")
    if plots is not None:
        print(f"wrote {map_figure(result, plots / 'impedance_map.png')}")
    if chosen is None:
        feasible = len(result["ranking"])
        raise ConfigError(f"no grid point passes: {feasible} of {len(result['grid'])} meet constraints 1-3 on the "
                          f"ideal, and none of the {len(result['dcc_checks'])} checked passes the real DCC (see --json)")
    _write(args.output, overlay_text(result, config), "--output")
    key = result["objective"]["metric"]
    print(f"chosen k_eff = {chosen['stiffness_n_m']:g} N/m, b_eff = {chosen['damping_n_s_m']:g} N s/m "
          f"(K_d = {chosen['dcc_stiffness']:.6g}, B_d = {chosen['dcc_damping']:.6g}); bounce {chosen['bounce_hz']:.3f} Hz; "
          f"objective (worst ideal/HPS {key} on the design roads) {chosen['objective']:.3f}")
    for road, ideal in chosen["ideal"].items():
        dcc = chosen["dcc"][road]
        print(f"  {road}: ideal {key} {ideal[key]:.3f} m/s^2 (HPS {result['hps'][road][key]:.3f}), PTP "
              f"{ideal['body_accel_ptp']:.2f}, stroke {1e3 * ideal['stroke_min_m']:.0f}/{1e3 * ideal['stroke_max_m']:+.0f} mm, "
              f"tire RMS {ideal['tire_dynamic_rms_n'] / 1e3:.1f} kN; real DCC {key} {dcc[key]:.3f}, saturation "
              f"{100 * dcc['saturation_fraction']:.2f} %")
    print(f"wrote {args.output}")
    return 0
