"""``vehicle-dcc study report``: a study table's ratios to HPS, per controller and scenario family, and its figures.

Every non-HPS row is paired with the HPS row of the same case (its ``hps_key``: the same scenario, plant
variant and plant parameters), and its body-acceleration PTP, RMS and W_k-weighted RMS (ISO 2631-1) are
divided by the HPS's. Printed per (plant variant when there are several, controller, scenario family):
the number of runs, the median and the worst (largest) of each ratio.

Figures (``plots``):

- ``ratios_box.png``: box plots of the three ratios per controller and family (1 = HPS);
- ``comfort_scatter.png``: W_k RMS against the suspension working space (the worst corner's largest
  stroke excursion) and against the hydraulic supply power, one point per run, where those metrics exist;
- ``metric_over_axis.png``: a chosen metric (or its ratio to HPS, ``NAME/hps``) against a parameter axis
  (a Monte Carlo axis, by default the first that varies) or a road input (``speed_km_h`` ...), one point
  per run, and its distribution.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from .table import iter_rows, read_results

RATIOS = (("body_accel_ptp", "PTP"), ("body_accel_rms", "RMS"), ("body_accel_wk_rms", "W_k RMS"))
WORKING_SPACE = "stroke_max_excursion_m_worst"
POWER = "supply_power_kw_total"
COLOURS = {"hps": "tab:gray", "mpid": "tab:orange", "dcc": "tab:blue", "ideal": "tab:green"}
MARKERS = "o^sDvP*X"   # one per scenario family (cycled past eight)


def _series(rows: list[dict]) -> list[tuple[str, str, str, str, list[dict]]]:
    """(controller, family, colour, marker, rows) per controller and scenario family, in a stable order."""
    order = list(COLOURS)
    families = sorted({r.get("family") or "" for r in rows})
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["controller"], r.get("family") or ""), []).append(r)
    out = []
    for (c, f) in sorted(groups, key=lambda g: (order.index(g[0]) if g[0] in order else 9, g[1])):
        out.append((c, f, COLOURS.get(c, "tab:purple"), MARKERS[families.index(f) % len(MARKERS)], groups[(c, f)]))
    return out


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _ratio(row: dict, hps: dict, name: str) -> float:
    a, b = row.get(f"metric.{name}"), hps.get(f"metric.{name}")
    return a / b if _finite(a) and _finite(b) and b != 0.0 else math.nan


def load_rows(path) -> list[dict[str, Any]]:
    table = read_results(path)
    if table is None:
        raise ConfigError(f"study report {str(path)!r}: no study table there")
    return list(iter_rows(table))


def paired(rows: list[dict]) -> list[dict]:
    """The non-HPS rows that ran, each with ``ratio.<metric>`` to its HPS row (NaN without one)."""
    hps = {r["key"]: r for r in rows if r.get("controller") == "hps" and r.get("error") is None}
    out = []
    for r in rows:
        if r.get("controller") == "hps" or r.get("error") is not None:
            continue
        partner = hps.get(r.get("hps_key"))
        out.append({**r, **{f"ratio.{name}": _ratio(r, partner, name) if partner else math.nan
                            for name, _ in RATIOS}})
    return out


def _group_name(row: dict, with_overlay: bool) -> tuple:
    return ((row.get("overlay") or "builtin",) if with_overlay else ()) + (row["controller"], row.get("family") or "")


def summary_table(rows: list[dict]) -> tuple[list[str], list[list[str]]]:
    pairs = paired(rows)
    with_overlay = len({r.get("overlay") for r in rows}) > 1
    groups: dict[tuple, list[dict]] = {}
    for r in pairs:
        groups.setdefault(_group_name(r, with_overlay), []).append(r)
    header = (["plant"] if with_overlay else []) + ["controller", "family", "runs"]
    for _, label in RATIOS:
        header += [f"{label} median", f"{label} worst"]
    body = []
    for group in sorted(groups):
        members = groups[group]
        line = [*group, str(len(members))]
        for name, _ in RATIOS:
            values = np.array([m[f"ratio.{name}"] for m in members], dtype=float)
            values = values[np.isfinite(values)]
            line += ([f"{np.median(values):.3f}", f"{values.max():.3f}"] if values.size else ["-", "-"])
        body.append(line)
    return header, body


def _text_table(header: list[str], body: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in [header, *body]) for i in range(len(header))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths)), "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in body]
    return "\n".join(lines)


def _pyplot():
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    return plt


def ratio_boxes(rows: list[dict], path: Path) -> Path | None:
    pairs = paired(rows)
    if not pairs:
        return None
    plt = _pyplot()
    with_overlay = len({r.get("overlay") for r in rows}) > 1
    groups: dict[tuple, list[dict]] = {}
    for r in pairs:
        groups.setdefault(_group_name(r, with_overlay), []).append(r)
    names = sorted(groups, key=lambda g: (g[:-2], g[-1], g[-2]))   # family by family, controllers side by side
    width = max(7.0, 0.55 * len(names) + 2.5)
    fig, axes = plt.subplots(len(RATIOS), 1, figsize=(width, 2.6 * len(RATIOS) + 1.2), sharex=True)
    for ax, (metric, label) in zip(np.atleast_1d(axes), RATIOS):
        data = [np.array([m[f"ratio.{metric}"] for m in groups[g]], dtype=float) for g in names]
        data = [d[np.isfinite(d)] for d in data]
        positions = np.arange(1, len(names) + 1)
        keep = [i for i, d in enumerate(data) if d.size]
        boxes = ax.boxplot([data[i] for i in keep], positions=positions[keep], widths=0.6, patch_artist=True,
                           showfliers=True, flierprops={"markersize": 3})
        for patch, i in zip(boxes["boxes"], keep):
            patch.set_facecolor(COLOURS.get(names[i][-2], "tab:purple"))
            patch.set_alpha(0.55)
        ax.axhline(1.0, color="k", linewidth=0.8, linestyle="--")
        ax.set_ylabel(f"{label} / HPS")
        ax.grid(axis="y", alpha=0.3)
    ax = np.atleast_1d(axes)[-1]
    ax.set_xticks(np.arange(1, len(names) + 1))
    ax.set_xticklabels(["\n".join((*g[:-2], g[-2], g[-1])) if len(names) <= 12 else " ".join(g) for g in names],
                       rotation=0 if len(names) <= 12 else 60, ha="center" if len(names) <= 12 else "right",
                       fontsize=8)
    total = sum(len(v) for v in groups.values())
    fig.suptitle(f"Body acceleration against HPS on the same case ({total} runs; below the dashed line = better "
                 "than HPS)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def comfort_scatter(rows: list[dict], path: Path) -> Path | None:
    done = [r for r in rows if r.get("error") is None and _finite(r.get("metric.body_accel_wk_rms"))]
    panels = [(f"metric.{WORKING_SPACE}", "suspension working space: largest stroke excursion, worst corner [mm]", 1e3),
              (f"metric.{POWER}", "hydraulic supply power, all corners [kW]", 1.0)]
    panels = [p for p in panels if any(_finite(r.get(p[0])) for r in done)]
    if not done or not panels:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(6.0 * len(panels), 4.8), squeeze=False)
    series = _series(done)
    for ax, (column, label, scale) in zip(axes[0], panels):
        for c, family, colour, marker, members in series:
            pts = [(r[column] * scale, r["metric.body_accel_wk_rms"]) for r in members if _finite(r.get(column))]
            if pts:
                x, y = zip(*pts)
                ax.scatter(x, y, s=16, alpha=0.7, color=colour, marker=marker, edgecolors="none",
                           label=f"{c} {family} ({len(pts)})" if len(series) <= 16 else None)
        ax.set_xlabel(label)
        ax.set_ylabel("W_k-weighted RMS body acceleration [m/s²]")
        ax.grid(alpha=0.3)
        if len(series) <= 16:
            ax.legend(fontsize=7, ncol=2 if len(series) > 6 else 1)
    fig.suptitle("Comfort against working space and power, one point per run (lower left is better)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


SCENARIO_AXES = ("speed_km_h", "height_m", "length_m", "duration_s")   # inputs of the road families


def _axis_column(rows: list[dict], axis: str | None) -> str | None:
    columns = [c for c in (rows[0] if rows else {}) if c.startswith("param.")]
    if axis is not None:
        if axis in SCENARIO_AXES and any(r.get(axis) is not None for r in rows):
            return axis
        column = axis if axis.startswith("param.") else f"param.{axis}"
        if column not in columns:
            known = ", ".join([c.removeprefix("param.") for c in columns] + list(SCENARIO_AXES))
            raise ConfigError(f"--axis {axis!r}: no such parameter axis in the table (axes: {known})")
        return column
    varying = [c for c in columns if len({r.get(c) for r in rows if r.get(c) is not None}) > 1]
    drawn = [c for c in varying if any(r.get("draw") is not None for r in rows if r.get(c) is not None)]
    return (drawn or varying or [None])[0]


def _metric_values(rows: list[dict], metric: str) -> tuple[list[dict], str, str]:
    """(rows with the value as ``_value``, its label) for ``metric`` or ``metric/hps``."""
    name, _, against = metric.partition("/")
    if against not in ("", "hps"):
        raise ConfigError(f"--metric {metric!r}: a metric name, or NAME/hps for its ratio to HPS")
    if not any(f"metric.{name}" in r for r in rows):
        known = sorted({c.removeprefix("metric.") for r in rows[:1] for c in r if c.startswith("metric.")})
        raise ConfigError(f"--metric {metric!r}: no metric {name!r} in the table (e.g. "
                          f"{', '.join(k for k in known if '.' not in k)[:300]})")
    if against:
        hps = {r["key"]: r for r in rows if r.get("controller") == "hps" and r.get("error") is None}
        out = []
        for r in rows:
            if r.get("controller") != "hps" and r.get("error") is None and r.get("hps_key") in hps:
                out.append({**r, "_value": _ratio(r, hps[r["hps_key"]], name)})
        return out, f"{name} / HPS", name
    return [{**r, "_value": r.get(f"metric.{name}")} for r in rows if r.get("error") is None], name, name


def metric_over_axis(rows: list[dict], path: Path, metric: str, axis: str | None) -> Path | None:
    column = _axis_column(rows, axis)
    values, label, _ = _metric_values(rows, metric)
    if column is None:
        return None
    values = [r for r in values if _finite(r["_value"]) and r.get(column) is not None]
    if not values:
        return None
    plt = _pyplot()
    fig, (ax, hist) = plt.subplots(1, 2, figsize=(11.0, 4.6), gridspec_kw={"width_ratios": [2.3, 1.0]}, sharey=True)
    all_y = np.array([r["_value"] for r in values], dtype=float)
    bins = np.linspace(all_y.min(), all_y.max(), int(np.clip(len(values) // 4, 6, 30)) + 1) \
        if all_y.max() > all_y.min() else 10
    series = _series(values)
    for c, family, colour, marker, members in series:
        pts = sorted((float(r[column]), float(r["_value"])) for r in members)
        x, y = np.array(pts).T
        ax.scatter(x, y, s=16, alpha=0.6, color=colour, marker=marker, edgecolors="none",
                   label=f"{c} {family} ({len(pts)})" if len(series) <= 16 else None)
        if len(np.unique(x)) >= 8:   # the trend: a running median over eight quantile bins of the axis
            edges = np.quantile(x, np.linspace(0, 1, 9))
            mids, meds = [], []
            for lo, hi in zip(edges[:-1], edges[1:]):
                sel = (x >= lo) & (x <= hi)
                if sel.any():
                    mids.append(0.5 * (lo + hi))
                    meds.append(np.median(y[sel]))
            ax.plot(mids, meds, color=colour, linewidth=1.6, linestyle="-" if marker == MARKERS[0] else "--")
        hist.hist(y, bins=bins, orientation="horizontal", color=colour, histtype="step", linewidth=1.5,
                  linestyle="-" if marker == MARKERS[0] else "--")
    if "/" in metric:
        for a in (ax, hist):
            a.axhline(1.0, color="k", linewidth=0.8, linestyle="--")
    ax.set_xlabel(column.removeprefix("param."))
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    if len(series) <= 16:
        ax.legend(fontsize=7)
    hist.set_xlabel("runs")
    hist.grid(alpha=0.3)
    fig.suptitle(f"{label} over {column.removeprefix('param.')} ({len(values)} runs; lines: running median)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def report(path, *, plots: Path | None = None, metric: str = "body_accel_wk_rms",
           axis: str | None = None) -> tuple[str, list[Path]]:
    """The printed report and the figures written (module docstring)."""
    rows = load_rows(path)
    failed = [r for r in rows if r.get("error") is not None]
    studies = sorted({str(r.get("study")) for r in rows})
    lines = [f"study {', '.join(studies)}: {len(rows)} runs in {path}, {len(failed)} failed"]
    for r in failed[:5]:
        lines.append(f"  failed: {r.get('controller')} {r.get('scenario')}: {r.get('error')}")
    header, body = summary_table(rows)
    if body:
        lines += ["", "ratio to HPS on the same case (median / worst over the runs):", _text_table(header, body)]
    else:
        lines.append("no run has an HPS row to compare with (add hps to the spec's controllers)")
    _metric_values(rows, metric)          # a bad --metric or --axis is an error even without --plots
    _axis_column(rows, axis)
    written: list[Path] = []
    if plots is not None:
        for made in (ratio_boxes(rows, plots / "ratios_box.png"), comfort_scatter(rows, plots / "comfort_scatter.png"),
                     metric_over_axis(rows, plots / "metric_over_axis.png", metric, axis)):
            if made is not None:
                written.append(made)
    return "\n".join(lines), written


__all__ = ["comfort_scatter", "metric_over_axis", "paired", "ratio_boxes", "report", "summary_table"]
