"""Figures comparing HPS, M-PID, DCC (and the ideal impedance), laid out like the paper's Figures 6, 7, 11-14.

matplotlib with the Agg backend (no display). Each function takes ``{controller: RunRecord}`` and
writes one file; :func:`write_comparison_plots` writes them all into a directory.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ..architectures import title
from ..errors import ConfigError

# HPS, M-PID, DCC and the ideal impedance in distinct colours AND line styles (readable in grey print);
# HPS is drawn first and wider so the DCC on top does not hide it.
# Line style per run (colour, dash, width); the label is the architecture table's (architectures.title).
STYLE = {"hps": ("black", "--", 1.8), "mpid": ("tab:blue", "-.", 1.2), "dcc": ("tab:red", "-", 1.1),
         "ideal": ("tab:green", ":", 1.4)}
FORMATS = ("png", "svg", "pdf")
DPI = 200
FLAT_PTP = 1e-9   # a signal that moves less than this in every run is drawn as a note, not a line


def _pyplot():
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    return plt


def _series(record, key, column):
    data = record.signals[key]
    return data[:, column] if column is not None else data


def _is_flat(records, key, column=None) -> bool:
    return all(float(np.ptp(_series(r, key, column))) < FLAT_PTP for r in records.values())


def _lines(ax, records, key, *, column=None, scale=1.0, window=None):
    """One line per run; a panel whose signal is flat in every run gets a note instead of lines."""
    ax.grid(True, alpha=0.3)
    if _is_flat(records, key, column):
        ax.text(0.5, 0.5, "flat in every run (symmetric road)", transform=ax.transAxes, ha="center",
                va="center", color="0.4")
        return
    for name, record in records.items():
        color, style, width = STYLE.get(name, (None, "-", 1.0))
        label = title(name)
        t = record.signals["time_s"]
        y = _series(record, key, column) * scale
        if window is not None:
            keep = (t >= window[0]) & (t <= window[1])
            t, y = t[keep], y[keep]
        ax.plot(t, y, linestyle=style, color=color, label=label, linewidth=width)
    if window is not None:
        ax.set_xlim(*window)


def _legend(axes) -> None:
    """The legend on the first panel that has lines (a flat first panel holds only its note)."""
    for ax in axes.flat:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=8)
            return


def event_window(records, *, key="body_accel_m_s2", before_s=0.5, after_s=1.5) -> tuple[float, float] | None:
    """The part of the run where something happens: where any run's |signal| reaches 10 % of its
    largest value, widened by ``before_s`` / ``after_s``; None when that is most of the run anyway."""
    starts, ends, t_end = [], [], 0.0
    for record in records.values():
        t = record.signals["time_s"]
        y = np.abs(record.signals[key])
        t_end = max(t_end, float(t[-1]))
        if not np.any(y > 0.0):
            continue
        busy = t[y >= 0.1 * float(np.max(y))]
        starts.append(float(busy[0]))
        ends.append(float(busy[-1]))
    if not starts:
        return None
    window = (max(0.0, min(starts) - before_s), min(t_end, max(ends) + after_s))
    return window if window[1] - window[0] < 0.6 * t_end else None


def _save(fig, plt, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def body_motion_figure(records, path: Path, title: str) -> Path:
    """Fig. 6: heave, pitch, roll and their accelerations at the centre of mass; with a zoom on the event."""
    plt = _pyplot()
    window = event_window(records)
    columns = 3 if window else 2
    rows = [("heave_m", 1e3, "heave [mm]", "body_accel_m_s2", 1.0, "vertical acc. [m/s²]"),
            ("pitch_rad", math.degrees(1.0), "pitch [deg]", "pitch_accel_rad_s2", 1.0, "pitch acc. [rad/s²]"),
            ("roll_rad", math.degrees(1.0), "roll [deg]", "roll_accel_rad_s2", 1.0, "roll acc. [rad/s²]")]
    # A motion that is flat in every run (roll on a symmetric road) is dropped and named in the title.
    dropped = [r[2].split(" [")[0] for r in rows if _is_flat(records, r[0]) and _is_flat(records, r[3])]
    rows = [r for r in rows if r[2].split(" [")[0] not in dropped] or rows
    fig, axes = plt.subplots(len(rows), columns, figsize=(5.2 * columns, 2.7 * len(rows) + 0.6), squeeze=False)
    for row, (k1, s1, l1, k2, s2, l2) in enumerate(rows):
        _lines(axes[row, 0], records, k1, scale=s1)
        axes[row, 0].set_ylabel(l1)
        _lines(axes[row, 1], records, k2, scale=s2)
        axes[row, 1].set_ylabel(l2)
        if window:
            _lines(axes[row, 2], records, k2, scale=s2, window=window)
            axes[row, 2].set_ylabel(f"{l2}, zoom")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    if window:
        axes[0, 2].set_title(f"event window {window[0]:.1f}-{window[1]:.1f} s", fontsize=9)
    _legend(axes)
    note = f" ({', '.join(dropped)}: 0 in every run, not drawn)" if dropped and len(rows) < 3 else ""
    fig.suptitle(f"{title}: body motion and acceleration (cf. paper Fig. 6){note}")
    return _save(fig, plt, path)


def _left_equals_right(records, key, axle) -> bool:
    return all(np.array_equal(r.signals[key][:, 2 * axle], r.signals[key][:, 2 * axle + 1]) for r in records.values())


def wheel_force_figure(records, path: Path, title: str) -> Path:
    """Fig. 7: vertical tire force of every wheel (one column when left = right on every axle)."""
    plt = _pyplot()
    corners = next(iter(records.values())).corners
    axles = len(corners) // 2
    symmetric = all(_left_equals_right(records, "tire_force_n", a) for a in range(axles))
    columns = 1 if symmetric else 2
    fig, axes = plt.subplots(axles, columns, figsize=(8.5 if symmetric else 11, 2.6 * axles), sharex=True,
                             squeeze=False)
    for i, corner in enumerate(corners):
        if symmetric and i % 2:
            continue
        ax = axes[i // 2, 0 if symmetric else i % 2]
        _lines(ax, records, "tire_force_n", column=i, scale=1e-3)
        ax.set_ylabel(f"{corner} = {corners[i + 1]} tire force [kN]" if symmetric else f"{corner} tire force [kN]")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    _legend(axes)
    note = " (left = right on every axle: symmetric road)" if symmetric else ""
    fig.suptitle(f"{title}: wheel vertical forces (cf. paper Fig. 7){note}")
    return _save(fig, plt, path)


def front_actuator_figure(records, path: Path, title: str) -> Path:
    """Figs. 11/13: actuator output force and stroke of the two front corners (one column if equal)."""
    plt = _pyplot()
    corners = next(iter(records.values())).corners
    symmetric = _left_equals_right(records, "actuator_force_n", 0) and _left_equals_right(records, "stroke_m", 0)
    columns = 1 if symmetric else 2
    fig, axes = plt.subplots(2, columns, figsize=(8.5 if symmetric else 11, 6), sharex=True, squeeze=False)
    for col in range(columns):
        corner = f"{corners[0]} = {corners[1]}" if symmetric else corners[col]
        _lines(axes[0, col], records, "actuator_force_n", column=col, scale=1e-3)
        axes[0, col].set_ylabel(f"{corner} actuator force [kN]")
        _lines(axes[1, col], records, "stroke_m", column=col, scale=1e3)
        axes[1, col].set_ylabel(f"{corner} stroke [mm]")
        axes[1, col].set_xlabel("time [s]")
    _legend(axes)
    fig.suptitle(f"{title}: front actuators (cf. paper Figs. 11, 13)")
    return _save(fig, plt, path)


def pitch_accel_figure(records, path: Path, title: str) -> Path:
    """Figs. 12/14: pitch angle and vertical acceleration of the body, full run and event zoom."""
    plt = _pyplot()
    window = event_window(records)
    columns = 2 if window else 1
    fig, axes = plt.subplots(2, columns, figsize=(7 * columns, 6), squeeze=False)
    for col, win in enumerate([None, window][:columns]):
        _lines(axes[0, col], records, "pitch_rad", scale=math.degrees(1.0), window=win)
        axes[0, col].set_ylabel("pitch [deg]")
        _lines(axes[1, col], records, "body_accel_m_s2", window=win)
        axes[1, col].set_ylabel("vertical acc. [m/s²]")
        axes[1, col].set_xlabel("time [s]")
    if window:
        axes[0, 1].set_title(f"event window {window[0]:.1f}-{window[1]:.1f} s", fontsize=9)
    _legend(axes)
    fig.suptitle(f"{title}: pitch and vertical acceleration (cf. paper Figs. 12, 14)")
    return _save(fig, plt, path)


def file_stem(name: str) -> str:
    """``name`` as the start of a file name inside the figure directory: no directory part, no separator.

    A scenario name comes from a bag or a user's YAML; joined as it is, an absolute path would put the
    figures outside ``--plots`` (pathlib drops the directory before an absolute part).
    """
    stem = re.sub(r"[^A-Za-z0-9_.+-]+", "_", name.replace("\\", "/").rsplit("/", 1)[-1]).strip("._")
    return stem or "run"


def write_comparison_plots(records, directory, scenario: str, fmt: str = "png") -> list[Path]:
    """All comparison figures for one scenario into ``directory`` (created), as ``fmt`` (png, svg, pdf).

    Every file goes into ``directory`` itself, named ``<scenario>_<figure>.<fmt>`` (see :func:`file_stem`).
    """
    if fmt not in FORMATS:
        raise ConfigError(f"figure format {fmt!r}: one of {', '.join(FORMATS)}")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    stem = file_stem(scenario)
    return [
        body_motion_figure(records, directory / f"{stem}_body_motion.{fmt}", scenario),
        wheel_force_figure(records, directory / f"{stem}_wheel_forces.{fmt}", scenario),
        front_actuator_figure(records, directory / f"{stem}_front_actuators.{fmt}", scenario),
        pitch_accel_figure(records, directory / f"{stem}_pitch_accel.{fmt}", scenario),
    ]


def servo_response_figures(config, report: dict, directory: Path) -> list[Path]:
    """The servo bench's two figures: 10 mm / 1 Hz tracking on l1, and the 2 mm frequency response
    (gain, phase and error ratio against the 30 % line), nominal and every robustness variant."""
    from ..sim.servo_bench import BANDWIDTH_ERROR_LIMIT, run_sine  # noqa: PLC0415

    plt = _pyplot()
    directory = Path(directory)
    paths = []
    run = run_sine(config, 0.01, 1.0)
    fig, (ax, ax_e) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax.plot(run.time_s, run.reference_m * 1e3, "k--", linewidth=1.0, label="reference x_d")
    ax.plot(run.time_s, run.strokes_m[:, 0] * 1e3, color="tab:red", linewidth=1.0, label="stroke l1")
    ax.set_ylabel("stroke [mm]")
    ax.legend(loc="upper right")
    ax.grid(True, alpha=0.3)
    ax_e.plot(run.time_s, (run.strokes_m[:, 0] - run.reference_m) * 1e3, color="tab:red", linewidth=1.0)
    ax_e.axvspan(0.0, 1.0, color="0.9", label="start transient (not scored)")
    ax_e.set_ylabel("error x - x_d [mm]")
    ax_e.set_xlabel("time [s]")
    ax_e.legend(loc="upper right")
    ax_e.grid(True, alpha=0.3)
    fig.suptitle(f"Stroke servo ({report['inner_loop']}): l1 tracks 10 mm at 1 Hz, five corners hold 0")
    fig.tight_layout()
    paths.append(directory / "servo_tracking.png")
    fig.savefig(paths[-1], dpi=DPI)
    plt.close(fig)

    fig, (ax_g, ax_p, ax_r) = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    cases = [("nominal", report)] + list(report["robustness"].items())
    for (name, r), style in zip(cases, ["-", "--", ":", "-.", (0, (5, 1, 1, 1))]):
        pts = r["frequency_response"]
        f = [p["frequency_hz"] for p in pts]
        width = 1.8 if name == "nominal" else 1.0
        ax_g.semilogx(f, [20.0 * math.log10(max(p["gain"], 1e-6)) for p in pts], linestyle=style, linewidth=width,
                      label=name)
        ax_p.semilogx(f, [p["phase_deg"] for p in pts], linestyle=style, linewidth=width)
        ax_r.semilogx(f, [100.0 * p["error_ratio"] for p in pts], linestyle=style, linewidth=width)
    ax_r.axhline(100.0 * BANDWIDTH_ERROR_LIMIT, color="k", linewidth=0.8)
    ax_r.text(0.52, 100.0 * BANDWIDTH_ERROR_LIMIT + 3, "30 % bandwidth limit", fontsize=8)
    for ax in (ax_g, ax_p, ax_r):
        ax.axvline(report["locked_body_heave_hz"], color="0.6", linewidth=0.8)
        ax.grid(True, which="both", alpha=0.3)
    ax_g.text(report["locked_body_heave_hz"] * 1.03, ax_g.get_ylim()[0] + 0.5, "locked body heave", fontsize=8,
              color="0.4")
    ax_g.set_ylabel("|x / x_d| [dB]")
    ax_p.set_ylabel("phase [deg]")
    ax_r.set_ylabel("error amplitude [% of 2 mm]")
    ax_r.set_ylim(0.0, 150.0)
    ax_r.set_xlabel("frequency [Hz]")
    ax_g.legend(loc="lower left", fontsize=8)
    fig.suptitle(f"Stroke servo frequency response, 2 mm sine on l1\nbandwidth {report['bandwidth_hz']:.2f} Hz "
                 f"(strict), {report['bandwidth_above_body_mode_hz']:.2f} Hz above the body mode")
    fig.tight_layout()
    paths.append(directory / "servo_frequency_response.png")
    fig.savefig(paths[-1], dpi=DPI)
    plt.close(fig)
    return paths


__all__ = ["body_motion_figure", "event_window", "file_stem", "front_actuator_figure", "pitch_accel_figure",
           "servo_response_figures", "wheel_force_figure", "write_comparison_plots"]
