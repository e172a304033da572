"""Print the comparison tables of docs/results.md and the README from fresh in-process runs.

Run from the repository root: ``.venv/bin/python tools/results_tables.py > /tmp/tables.md``. Every
number comes from ``vehicle-dcc compare``'s code path (vehicle_dcc.sim.engine.run_inproc / run_ideal), 20 s
per scenario, with the built-in defaults and with the paper's literal reading
(config/paper_simulation.yaml); the graph engine gives the same numbers bit for bit. The paper's
numbers are its experiments (Tables 2 and 3: HPS / M-PID / DCC), quoted, not computed.
"""
from __future__ import annotations

from vehicle_dcc.sim.engine import CONTROLLERS, run_ideal, run_inproc
from vehicle_dcc.params import load_config
from vehicle_dcc.model.scenarios import load_scenario

SCENARIOS = ("convex7", "convex10", "unpaved30", "bump10")
PAPER = {  # (HPS, M-PID, DCC) body vertical acceleration, experiments
    "convex7": {"ptp": (2.747, 2.649, 2.435), "rms": (0.452, 0.396, 0.387), "where": "Table 2, 7 km/h"},
    "convex10": {"ptp": (6.94, 6.04, 5.85), "rms": (0.81, 0.77, 0.64), "where": "Table 2, 10 km/h"},
    "unpaved30": {"ptp": (7.17, 6.26, 5.95), "rms": (0.897, 0.816, 0.739), "where": "Table 3"},
}
NAMES = {"hps": "HPS", "mpid": "M-PID", "dcc": "DCC", "ideal": "ideal (DCC target)"}


def _pct(value: float, base: float) -> str:
    return f" ({100.0 * (value - base) / base:+.1f} %)"


def runs(config, scenario):
    out = {c: run_inproc(config, scenario, c).metrics for c in CONTROLLERS}
    out["ideal"] = run_ideal(config, scenario).metrics
    return out


def table(metrics: dict) -> list[str]:
    names = list(metrics)
    base = metrics["hps"]
    rows = [("accel PTP [m/s²]", "body_accel_ptp", "{:.3f}", True), ("accel RMS [m/s²]", "body_accel_rms", "{:.3f}", True),
            ("accel W_k RMS [m/s²]", "body_accel_wk_rms", "{:.3f}", True),
            ("accel VDV [m/s^1.75]", "body_accel_vdv", "{:.3f}", True),
            ("pitch PTP [deg]", "pitch_ptp_deg", "{:.3f}", True), ("roll PTP [deg]", "roll_ptp_deg", "{:.3f}", False)]
    lines = ["| quantity | " + " | ".join(NAMES[n] for n in names) + " |", "|---" * (len(names) + 1) + "|"]
    for label, key, fmt, pct in rows:
        cells = []
        for n in names:
            cell = fmt.format(metrics[n][key])
            if pct and n != "hps" and base[key] > 1e-9:
                cell += _pct(metrics[n][key], base[key])
            cells.append(cell)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    for corner in ("l1", "r1"):
        cells = [f"{metrics[n]['actuator_force_ptp_n'][corner] / 1e3:.1f}" for n in names]
        lines.append(f"| actuator force PTP {corner} [kN] | " + " | ".join(cells) + " |")
    lines.append("| valve saturated [fraction] | " + " | ".join(
        "–" if n in ("hps", "ideal") else f"{metrics[n]['saturation_fraction']:.3f}" for n in names) + " |")
    return lines


def summary_table(title: str, summary) -> None:
    print(f"### {title}\n")
    print("| scenario | HPS | M-PID | DCC | ideal | paper: HPS / M-PID / DCC (PTP; RMS) |")
    print("|---|---|---|---|---|---|")
    for name, d in summary:
        h = d["hps"]
        cells = [f"{h['body_accel_ptp']:.2f} / {h['body_accel_rms']:.3f}"]
        for c in ("mpid", "dcc", "ideal"):
            m = d[c]
            cells.append(f"{m['body_accel_ptp']:.2f} / {m['body_accel_rms']:.3f} "
                         f"({100 * (m['body_accel_ptp'] / h['body_accel_ptp'] - 1):+.0f} %, "
                         f"{100 * (m['body_accel_rms'] / h['body_accel_rms'] - 1):+.0f} %)")
        p = PAPER.get(name)
        paper_cell = (f"{' / '.join(map(str, p['ptp']))}; {' / '.join(map(str, p['rms']))}" if p else "–")
        print(f"| {name} | " + " | ".join(cells) + f" | {paper_cell} |")
    print()


def main() -> None:
    default = load_config()
    paper = load_config("config/paper_simulation.yaml")
    # The paper's impedance (K_d 3000, B_d 80: k_eff 6e5, b_eff 1.6e4) on the recommended servo and DCC path.
    paper_impedance = default.replace(dcc={"stiffness": 3000.0, "damping": 80.0})
    summary = []
    for name in SCENARIOS:
        scenario = load_scenario(name)
        print(f"### {name}\n")
        if name in PAPER:
            p = PAPER[name]
            print(f"Paper ({p['where']}, experiment): PTP {p['ptp'][0]} / {p['ptp'][1]}{_pct(p['ptp'][1], p['ptp'][0])} / "
                  f"{p['ptp'][2]}{_pct(p['ptp'][2], p['ptp'][0])}; RMS {p['rms'][0]} / {p['rms'][1]}"
                  f"{_pct(p['rms'][1], p['rms'][0])} / {p['rms'][2]}{_pct(p['rms'][2], p['rms'][0])} (HPS / M-PID / DCC)\n")
        else:
            print("Paper: no table (Section 4 simulation, Figs. 6-7 only)\n")
        d = runs(default, scenario)
        print("Built-in defaults (recommended):\n")
        print("\n".join(table(d)) + "\n")
        print("Paper's literal reading (`--params config/paper_simulation.yaml`):\n")
        print("\n".join(table(runs(paper, scenario))) + "\n")
        summary.append((name, d))
    summary_table("Summary: built-in defaults (body acceleration PTP / RMS [m/s²], change against HPS)", summary)
    summary_table("Summary: the paper's impedance (6e5 N/m, 1.6e4 N s/m) on the recommended servo and DCC path",
                  [(name, runs(paper_impedance, load_scenario(name))) for name in SCENARIOS])
    summary_table("Summary: the paper's literal reading (config/paper_simulation.yaml)",
                  [(name, runs(paper, load_scenario(name))) for name in SCENARIOS])

if __name__ == "__main__":
    main()
