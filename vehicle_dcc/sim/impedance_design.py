"""The DCC impedance design procedure: (K_d, B_d) chosen on design roads that are not test scenarios.

The DCC's impedance rule emulates per corner a spring k_eff = K_d/(K_f unit) and a damper
b_eff = B_d/(K_f unit) plus a slow force integral (vehicle_dcc.control.ideal). The paper says only
that K_d and B_d are chosen "for vibration isolation". This procedure (``vehicle-dcc design-impedance``) chooses them the way a
suspension engineer would: a comfort objective under the constraints below, evaluated on the ideal
impedance (the law realised perfectly, fast and in process), and the chosen point then checked on
the real DCC.

Procedure
---------
1. Design roads (``DESIGN_ROADS``), neither of them a test scenario (config/scenarios/*.yaml, whose
   random roads use seeds 30 and 1):
   * ``design_iso_c30``: ISO 8608 class C random road at 30 km/h for 60 s, independent tracks, seed 2026
     (the rough-road ride case);
   * ``design_bump_b10``: ISO 8608 class B road at 10 km/h, seed 2027, with a 0.1 m high, 1.0 m long
     raised-cosine bump under both tracks at 10 m, 20 s (the discrete-obstacle case: stroke, wheel load).
2. Grid over (k_eff, b_eff), log-spaced (default ``DEFAULT_STIFFNESS`` 5e4 ... 1e6 N/m, which holds
   the HPS's 1.5e5 and the paper's 6e5, times ``DEFAULT_DAMPING`` 5e3 ... 2e5 N s/m, which holds the
   paper's 1.6e4 and the HPS's 1e5). K_f and K_I stay at their configured values, so
   K_d = k_eff K_f unit and B_d = b_eff K_f unit. Each point runs the ideal impedance on both roads.
3. Objective: the largest ratio, over the design roads, of the ideal's body-acceleration comfort
   measure to the HPS's (config.passive) on the same road. The measure is the ISO 2631-1 W_k-weighted
   RMS (``body_accel_wk_rms``) when vehicle_dcc.sim.metrics provides it, else the plain RMS; the JSON says
   which. Ratios, so a rough road does not outweigh a smooth one; the worst road, so the choice does
   not buy comfort on one road with discomfort on the other.
4. Constraints, each on every design road (``LIMITS``):
   * (1) stroke: the peak stroke stays inside the actuator travel minus the DCC's set-point margin
     ``dcc.stroke_margin_m`` minus ``STROKE_EXTRA_MARGIN_M`` = 20 mm, i.e. within
     [stroke_min + 30 mm, stroke_max - 30 mm] = [-150, +60] mm with the built-in actuator. Why: the
     end stops are a hard impact, and the real DCC tracks x_d with a few mm of error, clamps x_d at the
     set-point margin, and meets rougher roads and heavier loads than the design roads;
   * (2) body bounce at least ``BOUNCE_FLOOR_HZ`` = 0.8 Hz, from k_eff in series with the tire,
     f = sqrt(k_eff k_t / (k_eff + k_t) / m_s) / 2 pi (m_s: the sprung mass per corner). Why: below
     about 0.8 Hz the body moves into the 0.1-0.5 Hz motion-sickness band (ISO 2631-1 Annex D, W_f),
     the softer spring gives proportionally more pitch under braking and roll in curves (k_eff is also
     the roll and pitch stiffness here: there is no anti-roll bar), and the stroke a slow load change
     takes before the 0.2 rad/s force integral corrects it grows as 1/k_eff. Without this floor the
     comfort objective simply picks the softest spring of the grid (the stroke limit alone does not
     bind on these roads);
   * (3) dynamic tire load: the wheel never leaves the road (the least tire force stays > 0), and the
     RMS dynamic tire force (tire force minus the static wheel load (m_s + m_u) g, worst corner) stays
     below ``TIRE_RMS_FRACTION`` = 1/3 of the static wheel load. Why: grip and steering need contact;
     with a roughly Gaussian dynamic load, 3 sigma below the static load keeps lift-off to about 0.1 %
     of the time (the usual road-holding criterion), and a low-damped wheel hop shows here first;
   * (4) valve saturation at most ``SATURATION_LIMIT`` = 1 % of the steps, on every design road, when
     the real DCC (``run_inproc(config_with_overlay, road, "dcc")``: servo, valve, hydraulics) runs
     the point; also its stroke must stay inside the travel minus ``dcc.stroke_margin_m``. Why: a
     saturated valve no longer realises the impedance (the ideal is then no guide) and a corner that
     saturates often is at its flow limit;
   * (5) realisable: on every design road the real DCC's body-acceleration RMS is within
     ``REALISATION_RMS_TOLERANCE`` = 15 % and its PTP within ``REALISATION_PTP_TOLERANCE`` = 25 % of the
     ideal's (the tolerance the project holds the DCC to). Why: the ideal is a design model; a point the
     servo and valve cannot realise on this plant at a 4 ms sample is not a design. Soft dampers bind
     here: the force loop's gain per sample grows as K_h T / b_eff (docs/stroke-servo.md).
   The feasible points are checked in objective order, at most ``--candidates`` of them (default 10);
   the first that passes (4) and (5) is chosen.
5. Output: an overlay parameter file (``--output``, default config/impedance_designed.yaml) with
   dcc.stiffness and dcc.damping, commented with how it was made; ``--json`` with the grid, every
   point's numbers and violations, the DCC checks and the choice.

The map (``--plots DIR``) is the ideal-impedance map of issue 11: over the same grid, the worst ratio
against HPS (max over convex7, convex10, unpaved30 and bump10 of the ideal's body-acceleration PTP and
RMS divided by the HPS's), with the chosen point and the paper's (6e5, 1.6e4) marked. It uses the test
scenarios only to DISPLAY the outcome; nothing in the choice reads them. docs/impedance-design.md
has the procedure, the numbers and the result.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

DEFAULT_STIFFNESS = (5.0e4, 7.5e4, 1.0e5, 1.5e5, 2.0e5, 3.0e5, 4.0e5, 6.0e5, 8.0e5, 1.0e6)      # k_eff [N/m]
DEFAULT_DAMPING = (5.0e3, 7.5e3, 1.0e4, 1.2e4, 1.6e4, 2.0e4, 3.0e4, 4.0e4, 6.0e4, 1.0e5, 2.0e5)  # b_eff [N s/m]
DEFAULT_CANDIDATES = 10
PAPER_POINT = (6.0e5, 1.6e4)   # the paper's K_d 3000, B_d 80 with K_f 5, read in N and mm

STROKE_EXTRA_MARGIN_M = 0.02   # (1) beyond dcc.stroke_margin_m [m]
BOUNCE_FLOOR_HZ = 0.8          # (2)
TIRE_RMS_FRACTION = 1.0 / 3.0  # (3) RMS dynamic tire force / static wheel load
SATURATION_LIMIT = 0.01        # (4) fraction of steps with a saturated valve, real DCC
REALISATION_RMS_TOLERANCE = 0.15   # (5) |DCC / ideal - 1| of the body-acceleration RMS, every design road
REALISATION_PTP_TOLERANCE = 0.25   # (5) ... and of its PTP

MAP_SCENARIOS = ("convex7", "convex10", "unpaved30", "bump10")   # display only

DESIGN_ROADS: dict[str, dict[str, Any]] = {
    "design_iso_c30": {
        "description": "design road (not a test scenario): ISO 8608 class C, independent tracks, 30 km/h, 60 s, "
                       "seed 2026",
        "speed_km_h": 30.0, "duration_s": 60.0,
        "road": {"resolution_m": 0.01, "components": [
            {"type": "iso8608", "iso_class": "C", "seed": 2026, "start_m": 0.0, "fade_in_m": 5.0}]},
    },
    "design_bump_b10": {
        "description": "design road (not a test scenario): ISO 8608 class B at 10 km/h, seed 2027, with a 0.1 m x "
                       "1.0 m raised-cosine bump under both tracks at 10 m, 20 s",
        "speed_km_h": 10.0, "duration_s": 20.0,
        "road": {"resolution_m": 0.01, "components": [
            {"type": "iso8608", "iso_class": "B", "seed": 2027, "start_m": 0.0, "fade_in_m": 5.0},
            {"type": "bump", "start_m": 10.0, "length_m": 1.0, "height_m": 0.1}]},
    },
}


def design_roads():
    """The design roads as scenarios (vehicle_dcc.model.scenarios.scenario_from_mapping)."""
    from ..model.scenarios import scenario_from_mapping  # noqa: PLC0415

    return [scenario_from_mapping(doc, default_name=name, where=f"design road {name}")
            for name, doc in DESIGN_ROADS.items()]


@dataclass(frozen=True)
class Limits:
    """The constraint numbers for one configuration (see the module docstring, items 1-4)."""

    stroke_low_m: float
    stroke_high_m: float
    bounce_floor_hz: float
    tire_rms_limit_n: float
    saturation_limit: float
    dcc_stroke_low_m: float
    dcc_stroke_high_m: float

    def as_dict(self) -> dict[str, float]:
        return dict(self.__dict__)


def limits_for(config) -> Limits:
    actuator, margin = config.actuator, config.dcc.stroke_margin_m
    vehicle = config.vehicle
    wheel_load = (vehicle.corner_static_mass_kg + vehicle.unsprung_mass_kg) * vehicle.gravity_m_s2
    return Limits(stroke_low_m=actuator.stroke_min_m + margin + STROKE_EXTRA_MARGIN_M,
                  stroke_high_m=actuator.stroke_max_m - margin - STROKE_EXTRA_MARGIN_M,
                  bounce_floor_hz=BOUNCE_FLOOR_HZ, tire_rms_limit_n=TIRE_RMS_FRACTION * wheel_load,
                  saturation_limit=SATURATION_LIMIT, dcc_stroke_low_m=actuator.stroke_min_m + margin,
                  dcc_stroke_high_m=actuator.stroke_max_m - margin)


def bounce_frequency_hz(config, stiffness_n_m: float) -> float:
    """Body bounce frequency: k_eff in series with the tire, on the sprung mass per corner [Hz]."""
    kt = config.vehicle.tire_stiffness_n_m
    series = stiffness_n_m * kt / (stiffness_n_m + kt)
    return math.sqrt(series / config.vehicle.corner_static_mass_kg) / (2.0 * math.pi)


def heave_mode_hz(config, stiffness_n_m: float) -> float:
    """For information: the undamped mode of the full linear vehicle (vehicle_dcc.model.modes) with the most heave,
    its corners set to k_eff. Lower than :func:`bounce_frequency_hz` (0.72 against 0.80 Hz at 1.5e5 N/m)
    because the axles are not symmetric about the CG (sum of x_i != 0), which couples heave with pitch."""
    from ..model.modes import undamped_modes  # noqa: PLC0415

    modes = undamped_modes(config.replace(passive={"spring_stiffness_n_m": stiffness_n_m}))
    return next((hz for name, hz in modes if name.startswith("heave")), math.nan)


def point_config(config, stiffness_n_m: float, damping_n_s_m: float):
    """``config`` with the DCC gains that emulate (k_eff, b_eff) with its own K_f."""
    from ..control.ideal import impedance_gains  # noqa: PLC0415

    kd, bd = impedance_gains(config, stiffness_n_m, damping_n_s_m)
    return config.replace(dcc={"stiffness": kd, "damping": bd})




def comfort_key(metrics: dict[str, Any]) -> str:
    """The objective's metric: the W_k-weighted RMS where the metrics have it (finite), else the RMS."""
    value = metrics.get("body_accel_wk_rms")
    return "body_accel_wk_rms" if isinstance(value, float) and math.isfinite(value) else "body_accel_rms"


def road_summary(result, config) -> dict[str, float]:
    """What the constraints and the objective read from one run."""
    import numpy as np  # noqa: PLC0415

    s, m = result.record.signals, result.metrics
    vehicle = config.vehicle
    wheel_load = (vehicle.corner_static_mass_kg + vehicle.unsprung_mass_kg) * vehicle.gravity_m_s2
    dynamic = s["tire_force_n"] - wheel_load
    out = {"body_accel_ptp": m["body_accel_ptp"], "body_accel_rms": m["body_accel_rms"],
           "stroke_min_m": float(np.min(s["stroke_m"])), "stroke_max_m": float(np.max(s["stroke_m"])),
           "tire_force_min_n": float(np.min(s["tire_force_n"])),
           "tire_dynamic_rms_n": float(np.max(np.sqrt(np.mean(dynamic * dynamic, axis=0)))),
           "saturation_fraction": m["saturation_fraction"]}
    if "body_accel_wk_rms" in m:
        out["body_accel_wk_rms"] = m["body_accel_wk_rms"]
    return out


def violations(summary: dict[str, float], limits: Limits, *, bounce_hz: float | None = None,
               dcc: bool = False) -> list[str]:
    """The constraints one road's summary breaks, as short texts naming the number (empty: feasible).

    Ideal runs (``dcc=False``) check (1) stroke with the extra margin and (3) tire load; ``bounce_hz``
    adds (2). Real-DCC runs (``dcc=True``) check (4): saturation, and the stroke inside the travel minus
    the set-point margin.
    """
    out = []
    if bounce_hz is not None and bounce_hz < limits.bounce_floor_hz:
        out.append(f"bounce {bounce_hz:.3f} Hz < {limits.bounce_floor_hz:g} Hz")
    if dcc:
        if summary["saturation_fraction"] > limits.saturation_limit:
            out.append(f"saturation {100 * summary['saturation_fraction']:.2f} % > "
                       f"{100 * limits.saturation_limit:g} %")
        low, high = limits.dcc_stroke_low_m, limits.dcc_stroke_high_m
    else:
        low, high = limits.stroke_low_m, limits.stroke_high_m
        if summary["tire_force_min_n"] <= 0.0:
            out.append("wheel leaves the road (tire force 0)")
        if summary["tire_dynamic_rms_n"] > limits.tire_rms_limit_n:
            out.append(f"dynamic tire load RMS {summary['tire_dynamic_rms_n'] / 1e3:.1f} kN > "
                       f"{limits.tire_rms_limit_n / 1e3:.1f} kN")
    if summary["stroke_min_m"] < low:
        out.append(f"stroke {1e3 * summary['stroke_min_m']:.1f} mm < {1e3 * low:.0f} mm")
    if summary["stroke_max_m"] > high:
        out.append(f"stroke {1e3 * summary['stroke_max_m']:.1f} mm > {1e3 * high:.0f} mm")
    return out


def realisation_violations(dcc: dict[str, float], ideal: dict[str, float]) -> list[str]:
    """Constraint (5): the real DCC's body-acceleration RMS and PTP against the ideal's on one road."""
    out = []
    for key, tolerance in (("body_accel_rms", REALISATION_RMS_TOLERANCE), ("body_accel_ptp", REALISATION_PTP_TOLERANCE)):
        ratio = dcc[key] / ideal[key]
        if abs(ratio - 1.0) > tolerance:
            out.append(f"DCC/ideal {key} {ratio:.3f} outside 1 +/- {tolerance:g}")
    return out


Progress = Callable[[str], None]


def _quiet(_: str) -> None:
    return None


def _runs(run_many, tasks, progress: Progress, what: str) -> list[dict[str, Any]]:
    """The outcomes of ``tasks`` through ``run_many`` (vehicle_dcc.sim.batch; a study executor from the
    command), every one required to succeed, with a progress line per finished run."""
    from .batch import require_success, run_serial  # noqa: PLC0415

    run_many = run_many or run_serial
    return require_success(run_many(tasks, lambda done, total: progress(f"{what} {done}/{total} runs")), tasks)


def design(config, stiffness: tuple[float, ...], damping: tuple[float, ...], *, candidates: int = DEFAULT_CANDIDATES,
           progress: Progress = _quiet, run_many=None) -> dict[str, Any]:
    """Carry out the procedure (module docstring); returns the JSON-ready result with ``chosen`` (or None).

    Every run goes through ``run_many(tasks, on_done)`` (vehicle_dcc.sim.batch.run_serial by default;
    the command passes a study executor's, so the grid runs on Dask): the HPS and the whole ideal grid in
    one batch, then the real-DCC checks one candidate (its design roads) at a time, best first.
    """
    from .batch import RunTask  # noqa: PLC0415

    limits = limits_for(config)
    roads = design_roads()
    summary = "impedance_design"
    grid = [(k, b) for k in stiffness for b in damping]
    tasks = [RunTask.make("hps", config, road, summary=summary) for road in roads]
    tasks += [RunTask.make("ideal", point_config(config, k, b), road, summary=summary) for k, b in grid for road in roads]
    outcomes = iter(_runs(run_many, tasks, progress, "HPS and ideal grid"))
    hps = {road.name: next(outcomes)["summary"] for road in roads}
    key = comfort_key(next(iter(hps.values())))
    points = []
    for k, b in grid:
        bounce = bounce_frequency_hz(config, k)
        heave = heave_mode_hz(config, k)
        per_road, broken = {}, []
        for road in roads:
            road_sum = next(outcomes)["summary"]
            per_road[road.name] = road_sum
            broken += [f"{road.name}: {v}" for v in violations(road_sum, limits, bounce_hz=None)]
        if bounce < limits.bounce_floor_hz:
            broken.insert(0, f"bounce {bounce:.3f} Hz < {limits.bounce_floor_hz:g} Hz")
        objective = max(per_road[r][key] / hps[r][key] for r in per_road)
        points.append({"stiffness_n_m": k, "damping_n_s_m": b, "bounce_hz": bounce, "heave_mode_hz": heave,
                       "objective": objective,
                       "feasible_ideal": not broken, "violations": broken, "roads": per_road})
    ranking = sorted((i for i, p in enumerate(points) if p["feasible_ideal"]), key=lambda i: points[i]["objective"])
    checks, chosen = [], None
    for rank, i in enumerate(ranking[:max(candidates, 0)]):
        point = points[i]
        k, b = point["stiffness_n_m"], point["damping_n_s_m"]
        cfg = point_config(config, k, b)
        what = (f"real DCC check {rank + 1}/{min(candidates, len(ranking))} (k_eff {k:.3g} N/m, b_eff {b:.3g} "
                "N s/m):")
        road_runs = _runs(run_many, [RunTask.make("dcc", cfg, road, summary=summary) for road in roads], progress, what)
        per_road, broken = {}, []
        for road, outcome in zip(roads, road_runs):
            road_sum = outcome["summary"]
            per_road[road.name] = road_sum
            broken += [f"{road.name}: {v}" for v in violations(road_sum, limits, dcc=True)]
            broken += [f"{road.name}: {v}" for v in realisation_violations(road_sum, point["roads"][road.name])]
        checks.append({"stiffness_n_m": k, "damping_n_s_m": b, "passed": not broken, "violations": broken,
                       "roads": per_road})
        if not broken:
            chosen = {"stiffness_n_m": k, "damping_n_s_m": b, "dcc_stiffness": cfg.dcc.stiffness,
                      "dcc_damping": cfg.dcc.damping, "bounce_hz": point["bounce_hz"],
                      "objective": point["objective"], "ideal": point["roads"], "dcc": per_road}
            break
    return {
        "procedure": "vehicle_dcc.commands.design_impedance (docs/impedance-design.md)",
        "design_roads": {name: doc["description"] for name, doc in DESIGN_ROADS.items()},
        "objective": {"metric": key, "definition": f"max over the design roads of ideal {key} / HPS {key}"},
        "limits": limits.as_dict(),
        "gains": {"force_gain": config.dcc.force_gain, "force_integral_gain": config.dcc.force_integral_gain,
                  "impedance_stroke_unit_m": config.dcc.impedance_stroke_unit_m},
        "stiffness_grid_n_m": list(stiffness), "damping_grid_n_s_m": list(damping),
        "hps": hps, "grid": points, "ranking": [[points[i]["stiffness_n_m"], points[i]["damping_n_s_m"]]
                                                for i in ranking],
        "dcc_checks": checks, "chosen": chosen,
    }


def impedance_map(config, stiffness: tuple[float, ...], damping: tuple[float, ...], *,
                  progress: Progress = _quiet, run_many=None) -> dict[str, Any]:
    """Worst ratio against HPS on the test scenarios over the grid (DISPLAY ONLY; never used to choose).
    The runs go through ``run_many`` as :func:`design`'s do, in one batch."""
    from ..model.scenarios import load_scenario  # noqa: PLC0415
    from .batch import RunTask  # noqa: PLC0415

    scenarios = [load_scenario(name) for name in MAP_SCENARIOS]
    tasks = [RunTask.make("hps", config, sc) for sc in scenarios]
    tasks += [RunTask.make("ideal", point_config(config, k, b), sc) for k in stiffness for b in damping
              for sc in scenarios]
    outcomes = iter(_runs(run_many, tasks, progress, "map (test scenarios, display only)"))
    hps = {sc.name: next(outcomes)["metrics"] for sc in scenarios}
    worst = []
    for _k in stiffness:
        row = []
        for _b in damping:
            ratios = []
            for sc in scenarios:
                m = next(outcomes)["metrics"]
                ratios += [m["body_accel_ptp"] / hps[sc.name]["body_accel_ptp"],
                           m["body_accel_rms"] / hps[sc.name]["body_accel_rms"]]
            row.append(max(ratios))
        worst.append(row)
    return {"scenarios": list(MAP_SCENARIOS), "quantity": "max over scenarios of ideal/HPS body accel PTP and RMS",
            "use": "display only: the design never reads the test scenarios",
            "stiffness_n_m": list(stiffness), "damping_n_s_m": list(damping), "worst_ratio": worst}


def point_ratios(config, stiffness_n_m: float, damping_n_s_m: float, *, run_many=None,
                 progress: Progress = _quiet) -> dict[str, dict[str, float]]:
    """The ideal's PTP and RMS ratios against HPS on each map scenario at one point (for the report)."""
    from ..model.scenarios import load_scenario  # noqa: PLC0415
    from .batch import RunTask  # noqa: PLC0415

    cfg = point_config(config, stiffness_n_m, damping_n_s_m)
    scenarios = [load_scenario(name) for name in MAP_SCENARIOS]
    tasks = [task for sc in scenarios for task in (RunTask.make("hps", config, sc), RunTask.make("ideal", cfg, sc))]
    outcomes = iter(_runs(run_many, tasks, progress, "marked point"))
    out = {}
    for sc in scenarios:
        h, m = next(outcomes)["metrics"], next(outcomes)["metrics"]
        out[sc.name] = {"ptp_ratio": m["body_accel_ptp"] / h["body_accel_ptp"],
                        "rms_ratio": m["body_accel_rms"] / h["body_accel_rms"]}
    return out


def overlay_text(result: dict[str, Any], config) -> str:
    """The overlay parameter file (ROS parameter file form) with a header saying how it was made."""
    chosen = result["chosen"]
    key = result["objective"]["metric"]
    lines = [
        "# Designed DCC impedance, written by `vehicle-dcc design-impedance` (vehicle_dcc/commands/design_impedance.py;",
        "# procedure and reasons in docs/impedance-design.md). Layer it over the built-in parameters:",
        "#   vehicle-dcc compare --scenario convex10 --params config/impedance_designed.yaml",
        f"# Emulated per corner: k_eff = {chosen['stiffness_n_m']:g} N/m, b_eff = {chosen['damping_n_s_m']:g} N s/m "
        f"(K_d = k_eff K_f unit, B_d = b_eff K_f unit with",
        f"# K_f = {config.dcc.force_gain:g}, unit = {config.dcc.impedance_stroke_unit_m:g} m; K_I = "
        f"{config.dcc.force_integral_gain:g} unchanged). Body bounce {chosen['bounce_hz']:.3f} Hz.",
        "# Chosen on design roads that are not test scenarios: " + ", ".join(result["design_roads"]) + ".",
        f"# Objective: min over the grid of max over those roads of ideal {key} / HPS {key} = "
        f"{chosen['objective']:.3f}.",
        "# Constraints: stroke within [{:.0f}, {:.0f}] mm (travel minus margins), bounce >= {:g} Hz, wheel on the "
        "road and".format(1e3 * result["limits"]["stroke_low_m"], 1e3 * result["limits"]["stroke_high_m"],
                          result["limits"]["bounce_floor_hz"]),
        "# RMS dynamic tire load <= {:.1f} kN, and the real DCC saturating <= {:g} % of the steps.".format(
            result["limits"]["tire_rms_limit_n"] / 1e3, 100 * result["limits"]["saturation_limit"]),
        f"# Grid: k_eff {len(result['stiffness_grid_n_m'])} values "
        f"{min(result['stiffness_grid_n_m']):g}..{max(result['stiffness_grid_n_m']):g} N/m, b_eff "
        f"{len(result['damping_grid_n_s_m'])} values {min(result['damping_grid_n_s_m']):g}.."
        f"{max(result['damping_grid_n_s_m']):g} N s/m; {len(result['dcc_checks'])} real-DCC check(s).",
        "/**:",
        "  ros__parameters:",
        "    dcc:",
        f"      stiffness: {_yaml_number(chosen['dcc_stiffness'])}   # K_d [N per impedance stroke unit]",
        f"      damping: {_yaml_number(chosen['dcc_damping'])}   # B_d [N s per impedance stroke unit]",
    ]
    return "\n".join(lines) + "\n"


def _yaml_number(value: float) -> str:
    """A float as YAML reads it back as a float in every YAML version (a plain decimal, never 1e+05)."""
    return repr(float(f"{value:.9g}"))
