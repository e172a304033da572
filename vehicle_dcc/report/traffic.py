"""The bus-traffic figure: shared-bus payload, UDP wire bytes and CAN load against the axle count.

It draws the results ``vehicle-dcc bus-traffic`` writes (its JSON: ``runs`` of one axle count and
bus scheme each, with the CAN limit and bit rate beside them), with matplotlib's Agg backend as
:mod:`vehicle_dcc.report.plots` does; nothing here measures or runs anything.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError
from .plots import DPI, FORMATS, _pyplot

# Colour and marker per bus scheme (vehicle_dcc.architectures.BUS_SCHEMES), in drawing order.
STYLES = {"dcc": ("tab:green", "o"), "centralized": ("tab:red", "s")}
FILE_STEM = "bus_traffic"


def bus_figure(result: dict):
    """The bus figure of ``result`` (the bus-traffic JSON), as a matplotlib figure the caller closes.

    Axle counts are whole numbers (ticks at the counts that ran, never 2.2), every y axis starts at
    0 (a wire-bytes axis that starts at 40 kB/s makes a 10 % difference look like 3x), the legends
    sit under the panels instead of over the lines, and the 100 % line is labelled as the bus capacity.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(14, 5.2))
    for arch, (color, marker) in STYLES.items():
        runs = [r for r in result["runs"] if r["architecture"] == arch]
        if not runs:
            continue
        x = [r["axles"] for r in runs]
        # clip_on=False: the DCC's zero control traffic sits on the 0 line, its markers drawn whole
        axes[0].plot(x, [r["control_bus_bytes_per_s"] / 1e3 for r in runs], marker=marker, color=color,
                     label=f"{arch}: control-critical", clip_on=False)
        axes[0].plot(x, [r["bus_bytes_per_s"] / 1e3 for r in runs], marker=marker, color=color, ls="--",
                     label=f"{arch}: control + monitoring", clip_on=False)
        if all(r["wire_bytes_per_s"] is not None for r in runs):
            axes[1].plot(x, [r["wire_bytes_per_s"] / 1e3 for r in runs], marker=marker, color=color, label=arch,
                         clip_on=False)
        axes[2].plot(x, [r["can_load_pct"] for r in runs], marker=marker, color=color, label=f"{arch}: control",
                     clip_on=False)
        axes[2].plot(x, [r["can_total_load_pct"] for r in runs], marker=marker, color=color, ls="--",
                     label=f"{arch}: + monitoring", clip_on=False)
    axes[2].axhline(result["can_load_limit_pct"], color="k", lw=1, ls=":",
                    label=f"load limit {result['can_load_limit_pct']:g} %")
    axes[2].axhline(100.0, color="k", lw=1.2, label="bus capacity (100 %)")
    axes[2].annotate("100 % = bus full", xy=(0.01, 100.0), xycoords=("axes fraction", "data"),
                     xytext=(0, 3), textcoords="offset points", fontsize=8)
    axes[0].set(title="ROS graph: shared-bus payload", xlabel="axles", ylabel="kB per simulated s")
    axes[1].set(title=f"UDP wire bytes ({result.get('wire_mode') or 'not measured'})", xlabel="axles",
                ylabel="kB per simulated s")
    axes[2].set(title=f"CAN {result['can_bitrate_bit_s'] // 1000} kbit/s, worst-case stuffing",
                xlabel="axles", ylabel="load per cycle [%]")
    axle_counts = sorted({r["axles"] for r in result["runs"]})
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_xticks(axle_counts)
        if axle_counts:
            ax.set_xlim(axle_counts[0] - 0.3, axle_counts[-1] + 0.3)
        ax.set_ylim(bottom=0.0)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
        else:
            ax.text(0.5, 0.5, "not measured", transform=ax.transAxes, ha="center", va="center", color="0.4")
    fig.tight_layout()
    return fig


def plot(result: dict, out_dir: Path, fmt: str = "png") -> Path:
    """Write :func:`bus_figure` as ``out_dir/bus_traffic.<fmt>`` (png, svg or pdf, as compare's figures)."""
    if fmt not in FORMATS:
        raise ConfigError(f"figure format {fmt!r}: one of {', '.join(FORMATS)}")
    fig = bus_figure(result)
    plt = _pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{FILE_STEM}.{fmt}"
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


__all__ = ["STYLES", "bus_figure", "plot"]
