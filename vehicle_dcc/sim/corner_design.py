"""The corner design procedure for the realistic plant: the velocity-compensated DCC corner's gains chosen
on design roads that are not test scenarios, under comfort, road-holding, valve and stability-margin
constraints (``vehicle-dcc design-corner``; docs/corner-design.md).

Why a new procedure: ``design-impedance`` (vehicle_dcc.sim.impedance_design) chooses the impedance on the
ideal impedance and checks that the ideal actuator realises it. On a plant with a spool, a sample of delay,
noisy quantised sensors and friction the question is no longer which impedance is best but which corner
loop realises a good impedance and keeps its margins, so the loop's gains and the impedance are chosen
together, on the realistic plant, with the margins as constraints.

Procedure
---------
1. Design roads (``design_set``): ISO 8608 B at 20, C at 30 and D at 20 km/h (the objective roads), A, C and
   D at 60 km/h (the envelope), each with its own seed from road_families.DESIGN_SEEDS, 5 s; and two
   obstacles (a 0.10 m x 1.0 m raised-cosine bump at 10 km/h, a 0.08 m x 0.8 m triangle at 30 km/h). None
   is a test scenario, none is in the ISO sweep the tests use (other seeds).
2. Candidates: the centre design (the configured ``force_loop`` gains), then ``samples`` log-uniform draws
   around the best design so far (1 to ``PERTURBED_PER_DRAW`` gains moved, each x/÷ ``SPREAD``; alpha drawn
   on 1 - alpha), seeded. Structure (the valve-gain estimate) is taken from the configuration.
3. Objective: the worst ratio to HPS over the design roads at up to 30 km/h (``objective_max_speed_km_h``)
   of body-acceleration PTP, RMS and W_k RMS (the largest of the three, on the worst road): a design must
   not buy comfort on one road with discomfort on another. The 60 km/h roads are the envelope: constraints
   only, at most ``ENVELOPE_RATIO_LIMIT`` x HPS (why: the comment at OBJECTIVE_MAX_SPEED_KM_H). With a 1 ms
   corner loop the 60 km/h roads belong in the objective (60 km/h: every design road).
4. Constraints on every design road: no limit cycle (valve current above 20 Hz at most
   ``HF_CURRENT_DESIGN`` of the rated current, 80 % of the detector's threshold; stroke above 20 Hz at most
   ``HF_STROKE_DESIGN_M``, the threshold, but only where the HPS's own stroke above 20 Hz stays under
   ``ROAD_HF_STROKE_M``: on rough roads at speed it reads the road, not the loop), valve saturated at most
   ``SATURATION_DESIGN`` of the steps, and the stroke inside the travel minus the set-point margin.
   A candidate that would become the best feasible design must also pass the margin screen
   (``margin_screen``): the margins' flat step settles with the force-loop gain at +4 dB, the valve at +6 dB
   and 2 extra samples of delay, one at a time.
5. The feasible candidates are checked for their margins in objective order (vehicle_dcc.sim.margins):
   simulated extra-delay margin >= 2 samples (and, with ``delay_margin_s``, at least that long in time: at a
   1 ms loop 2 samples are only 2 ms, where the 4 ms design's are 8 ms; the screen of item 4 keeps its 2
   samples, so the search itself is the same), valve-gain margin >= 6 dB, force-gain margin >= 4 dB, linear
   phase margin >= 40 deg. The first that passes is the design.
6. Output: an overlay (``--output``) with the force_loop gains and a JSON with every candidate's numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..errors import ConfigError
from .road_families import DESIGN_SEEDS, iso_road, obstacle_road

ISO_DESIGN_PAIRS = (("B", 20.0), ("C", 30.0), ("D", 20.0), ("A", 60.0), ("C", 60.0), ("D", 60.0))
OBSTACLES = (("bump", 0.10, 1.0, 10.0), ("triangle", 0.08, 0.8, 30.0))
DESIGN_DURATION_S = 5.0
# Roads above this speed are the envelope: constraints only (limit cycles, saturation, stroke, and a ratio to
# HPS of at most ENVELOPE_RATIO_LIMIT), not in the objective. At a 4 ms loop with a 5 ms spool and a sample of
# delay the corner cannot damp the ~25 Hz wheel/oil-column mode the way the HPS's 1e5 N s/m damper does, so a
# min-max objective over 60 km/h roads only buys an HPS-like corner (worst ratio 1.12, 0.9 on the bumps;
# docs/corner-design.md); the objective is the ride at the speeds the paper's tests drive.
OBJECTIVE_MAX_SPEED_KM_H = 30.0
ENVELOPE_RATIO_LIMIT = 1.4

# The gains the search moves (section force_loop), with their bounds.
GAINS: dict[str, tuple[float, float]] = {
    "crossover_rad_s": (10.0, 400.0),
    "rate_feedforward": (0.0, 0.99),
    "rate_filter_rad_s": (50.0, 2000.0),
    "force_filter_rad_s": (10.0, 400.0),
    "lead_time_s": (0.0, 0.05),
    "stiffness_n_m": (5.0e4, 6.0e5),
    "damping_n_s_m": (2.0e3, 8.0e4),
    "integral_rate_1_s": (0.0, 2.0),
    "notch_frequency_rad_s": (0.0, 300.0),
    "notch_damping": (0.1, 1.0),
}
SPREAD = 2.0
# Each draw moves this many gains at most (1 to PERTURBED_PER_DRAW, chosen at random), the rest stay at the
# best design so far: with all ten moved at once (x/÷ 2 each) nearly every draw was worse than its centre
# (50 draws from the centre: none better).
PERTURBED_PER_DRAW = 3
# A gain at 0 (a part switched off) is drawn back on half the time, uniformly in this range (default: the
# lowest 5 % of its bounds); the notch is only meaningful around the wheel/oil-column mode (~140-170 rad/s).
SWITCH_ON_RANGE = {"notch_frequency_rad_s": (120.0, 250.0)}

HF_CURRENT_DESIGN = 0.08
HF_STROKE_DESIGN_M = 0.3e-3
ROAD_HF_STROKE_M = 0.1e-3
SATURATION_DESIGN = 0.02
DELAY_MARGIN_SAMPLES = 2
VALVE_GAIN_MARGIN_DB = 6.0
FORCE_GAIN_MARGIN_DB = 4.0
PHASE_MARGIN_DEG = 40.0
# The margin screen every candidate that would become the best feasible one must pass during the search
# (three 6 s flat-road runs, the simulated margins' flat-step road and detector): the force-loop gain at
# the required margin, the valve gain at the required margin and the required extra delay, one at a time.
# The full margins (both roads, bisected, and the linear ones) are still checked at the end.
SCREEN = True


def design_set():
    """The design roads as scenarios (see the module docstring, item 1)."""
    seeds = iter(DESIGN_SEEDS)
    roads = [iso_road(c, v, next(seeds), duration_s=DESIGN_DURATION_S) for c, v in ISO_DESIGN_PAIRS]
    roads += [obstacle_road(kind, h, length, v) for kind, h, length, v in OBSTACLES]
    return roads


def dcc_design_config(config, gains: dict[str, float]):
    """``config`` with the DCC corners on the velocity-compensated loop and ``gains`` (force_loop keys)."""
    return config.replace(force_loop={"dcc_corner_loop": "velocity_compensated", **gains})


@dataclass
class Evaluation:
    gains: dict[str, float]
    objective: float
    worst_road: str
    violations: list[str]
    roads: dict[str, dict[str, float]]
    excess: float = 0.0    # the worst constraint value over its limit, minus 1 (0 when feasible)

    @property
    def feasible(self) -> bool:
        return not self.violations

    @property
    def score(self) -> float:
        """What the search minimises: the objective of a feasible design, else 10 + how far it is off."""
        return self.objective if self.feasible else 10.0 + self.excess

    def as_dict(self) -> dict[str, Any]:
        return {"gains": self.gains, "objective": self.objective, "worst_road": self.worst_road,
                "violations": self.violations, "excess": self.excess, "roads": self.roads}


def hps_baselines(config, roads) -> dict[str, dict[str, float]]:
    from .engine import run_inproc  # noqa: PLC0415

    return {road.name: run_inproc(config, road, "hps").metrics for road in roads}


def road_ratios(metrics: dict[str, Any], hps: dict[str, Any]) -> dict[str, float]:
    return {"ptp": metrics["body_accel_ptp"] / hps["body_accel_ptp"],
            "rms": metrics["body_accel_rms"] / hps["body_accel_rms"],
            "wk_rms": metrics["body_accel_wk_rms"] / hps["body_accel_wk_rms"]}


def evaluate(config, gains: dict[str, float], roads, hps: dict[str, dict[str, float]], *,
             stop_above: float = math.inf,
             objective_max_speed_km_h: float = OBJECTIVE_MAX_SPEED_KM_H) -> Evaluation:
    """Run the DCC with ``gains`` on every design road; ratios, detectors and constraint violations.

    Roads up to ``objective_max_speed_km_h`` are in the objective, faster ones are the envelope. Stops early
    (the rest of the roads unrun) once the objective exceeds ``stop_above`` or a limit cycle shows: such a
    candidate can no longer be chosen.
    """
    from .engine import run_inproc  # noqa: PLC0415
    from .metrics import limit_cycle_metrics  # noqa: PLC0415

    candidate = dcc_design_config(config, gains)
    rated = candidate.actuator.rated_current_a
    low = candidate.actuator.stroke_min_m + candidate.dcc.stroke_margin_m
    high = candidate.actuator.stroke_max_m - candidate.dcc.stroke_margin_m
    worst, worst_road, violations, per_road, excess = 0.0, "", [], {}, 0.0
    for road in roads:
        result = run_inproc(candidate, road, "dcc")
        m = result.metrics
        ratios = road_ratios(m, hps[road.name])
        lc = limit_cycle_metrics(result.record, rated)
        stroke = result.record.signals["stroke_m"]
        entry = {**ratios, **lc, "saturation_fraction": m["saturation_fraction"],
                 "stroke_min_m": float(stroke.min()), "stroke_max_m": float(stroke.max())}
        per_road[road.name] = entry
        value = max(ratios.values())
        if not math.isfinite(value):
            value = math.inf
        if road.speed_m_s * 3.6 > objective_max_speed_km_h + 1e-9:
            if value > ENVELOPE_RATIO_LIMIT:
                violations.append(f"{road.name}: {value:.2f} x HPS, over the envelope's {ENVELOPE_RATIO_LIMIT}")
                excess = max(excess, value / ENVELOPE_RATIO_LIMIT - 1.0)
        elif value > worst:
            worst, worst_road = value, road.name
        # The stroke detector also reads what the road itself drives above 20 Hz: it binds only where the
        # HPS's own stroke there stays below ROAD_HF_STROKE_M (on rough roads at speed the road, not the loop,
        # moves the wheel at 20-30 Hz: 0.26 mm under the HPS on ISO D at 60 km/h).
        stroke_limit = HF_STROKE_DESIGN_M if hps[road.name]["stroke_hf_rms_m"] < ROAD_HF_STROKE_M else math.inf
        excess = max(excess, lc["valve_current_hf_rms_fraction"] / HF_CURRENT_DESIGN - 1.0,
                     lc["stroke_hf_rms_m"] / stroke_limit - 1.0, m["saturation_fraction"] / SATURATION_DESIGN - 1.0)
        if lc["valve_current_hf_rms_fraction"] > HF_CURRENT_DESIGN or lc["stroke_hf_rms_m"] > stroke_limit:
            violations.append(f"{road.name}: limit cycle (valve HF {lc['valve_current_hf_rms_fraction']:.3f}, "
                              f"stroke HF {lc['stroke_hf_rms_m'] * 1e3:.3f} mm)")
        if m["saturation_fraction"] > SATURATION_DESIGN:
            violations.append(f"{road.name}: valve saturated {m['saturation_fraction']:.3f}")
        if entry["stroke_min_m"] < low or entry["stroke_max_m"] > high:
            violations.append(f"{road.name}: stroke outside the travel")
        if worst > stop_above:
            break
    return Evaluation(dict(gains), worst, worst_road, violations, per_road, excess)


def margin_screen(config, gains: dict[str, float]) -> list[str]:
    """The quick margin screen of a candidate (see SCREEN): the list of what it fails (empty: passes)."""
    from ..control.force_loop import scale_force_loop_gain  # noqa: PLC0415
    from .margin_search import judge  # noqa: PLC0415

    candidate = dcc_design_config(config, gains)
    delay = candidate.simulation.command_delay_samples + DELAY_MARGIN_SAMPLES
    cases = (("force gain +%.0f dB" % FORCE_GAIN_MARGIN_DB,
              scale_force_loop_gain(candidate, 10.0 ** (FORCE_GAIN_MARGIN_DB / 20.0))),
             ("valve gain +%.0f dB" % VALVE_GAIN_MARGIN_DB,
              candidate.replace(tolerances={"flow_gain_factor": candidate.tolerances.flow_gain_factor
                                            * 10.0 ** (VALVE_GAIN_MARGIN_DB / 20.0)})),
             ("+%d samples of delay" % DELAY_MARGIN_SAMPLES, candidate.replace(simulation={"command_delay_samples": delay})))
    fails = []
    for name, variant in cases:
        if judge(variant, "dcc", "flat")["limit_cycle"]:
            fails.append(f"margin screen: limit cycle at {name}")
            break
    return fails


def centre_gains(config) -> dict[str, float]:
    fl = config.force_loop
    return {key: float(getattr(fl, key)) for key in GAINS}


def draw_gains(rng: np.random.Generator, centre: dict[str, float], keys=None) -> dict[str, float]:
    """One log-uniform draw around ``centre`` (alpha on 1 - alpha), inside GAINS' bounds; only ``keys`` move
    (default: every gain)."""
    out = {}
    for key, (low, high) in GAINS.items():
        value = centre[key]
        if keys is not None and key not in keys:
            out[key] = float(value)
            continue
        factor = math.exp(rng.uniform(-math.log(SPREAD), math.log(SPREAD)))
        if key == "rate_feedforward":
            value = 1.0 - (1.0 - value) * factor
        elif value == 0.0:
            on_low, on_high = SWITCH_ON_RANGE.get(key, (low, low + (high - low) * 0.05))
            value = 0.0 if rng.uniform() < 0.5 else on_low + (on_high - on_low) * rng.uniform()
        else:
            value *= factor
        out[key] = float(min(max(value, low), high))
    return out


def required_delay_margin_samples(config, delay_margin_s: float | None = None) -> int:
    """The extra samples of delay a design must tolerate: DELAY_MARGIN_SAMPLES, and with ``delay_margin_s`` at
    least that long at the configured corner period (rounded up to whole samples)."""
    if delay_margin_s is None:
        return DELAY_MARGIN_SAMPLES
    period = config.simulation.control_period_s
    return max(DELAY_MARGIN_SAMPLES, math.ceil(delay_margin_s / period - 1e-9))


def margins_check(config, gains: dict[str, float], *, progress: Callable[[str], None] | None = None,
                  delay_margin_s: float | None = None) -> dict[str, Any]:
    """The margins of a design (vehicle_dcc.sim.margins) and which of the four requirements it misses
    (``delay_margin_s``: the delay margin's requirement in time as well, :func:`required_delay_margin_samples`)."""
    from . import margins  # noqa: PLC0415

    candidate = dcc_design_config(config, gains)
    linear = margins.linear_margins(candidate, "dcc")
    simulated = margins.simulated_margins(candidate, "dcc", progress=progress)
    misses = []
    if not linear.get("closed_loop_stable", False):
        misses.append("linear closed loop unstable")
    pm = linear.get("phase_margin_deg")
    if pm is None or pm < PHASE_MARGIN_DEG:
        misses.append(f"linear phase margin {pm}")
    delay = simulated["delay_margin_samples"]   # None: a limit cycle at the nominal delay already
    required = required_delay_margin_samples(candidate, delay_margin_s)
    if delay is None or delay < required:
        misses.append(f"delay margin {delay} samples (required {required})")
    if simulated["valve_gain_margin_db"] < VALVE_GAIN_MARGIN_DB:
        misses.append(f"valve-gain margin {simulated['valve_gain_margin_db']:.1f} dB")
    if simulated.get("force_gain_margin_db", math.inf) < FORCE_GAIN_MARGIN_DB:
        misses.append(f"force-gain margin {simulated['force_gain_margin_db']:.1f} dB")
    return {"linear": linear, "simulated": simulated, "misses": misses}


def search(config, *, samples: int = 60, seed: int = 0, margin_candidates: int = 4,
           objective_max_speed_km_h: float = OBJECTIVE_MAX_SPEED_KM_H, delay_margin_s: float | None = None,
           progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The whole procedure (module docstring): returns the chosen gains and every evaluation."""
    if samples < 0:
        raise ConfigError(f"samples = {samples}: must be >= 0")
    if not (math.isfinite(objective_max_speed_km_h) and objective_max_speed_km_h > 0.0):
        raise ConfigError(f"objective_max_speed_km_h = {objective_max_speed_km_h!r}: must be a positive speed [km/h]")
    if delay_margin_s is not None and not (math.isfinite(delay_margin_s) and delay_margin_s >= 0.0):
        raise ConfigError(f"delay_margin_s = {delay_margin_s!r}: must be a non-negative time [s]")
    say = progress or (lambda _text: None)
    roads = design_set()
    hps = hps_baselines(config, roads)
    rng = np.random.Generator(np.random.PCG64(seed))
    best = evaluate(config, centre_gains(config), roads, hps, objective_max_speed_km_h=objective_max_speed_km_h)
    if SCREEN and best.feasible:
        best.violations += margin_screen(config, best.gains)
        if not best.feasible:
            best.excess = max(best.excess, 0.5)
    evaluations = [best]
    feasible = [best] if best.feasible else []
    for i in range(samples):
        keys = list(rng.choice(list(GAINS), size=int(rng.integers(1, PERTURBED_PER_DRAW + 1)), replace=False))
        candidate = evaluate(config, draw_gains(rng, best.gains, keys), roads, hps,
                             stop_above=min((e.objective for e in feasible), default=math.inf) * 1.1,
                             objective_max_speed_km_h=objective_max_speed_km_h)
        evaluations.append(candidate)
        complete = len(candidate.roads) == len(roads)
        if SCREEN and complete and candidate.feasible and candidate.score < best.score:
            candidate.violations += margin_screen(config, candidate.gains)
            if not candidate.feasible:
                candidate.excess = max(candidate.excess, 0.5)   # ranks behind every feasible design
        if candidate.feasible and complete:
            feasible.append(candidate)
        if complete and candidate.score < best.score:
            best = candidate     # the next draws centre on the best design so far (feasible first)
        say(f"design-corner: {i + 1}/{samples} candidates, {len(feasible)} feasible, best "
            + (f"{best.objective:.3f} ({best.worst_road})" if best.feasible else f"infeasible by {best.excess:.2f}"))
    chosen, checks = None, []
    for candidate in sorted(feasible, key=lambda e: e.objective)[:margin_candidates]:
        check = margins_check(config, candidate.gains, delay_margin_s=delay_margin_s)
        checks.append({"gains": candidate.gains, "objective": candidate.objective, **check})
        if not check["misses"]:
            chosen = candidate
            break
    return {"roads": [r.name for r in roads], "objective_max_speed_km_h": objective_max_speed_km_h,
            "required_delay_margin_samples": required_delay_margin_samples(config, delay_margin_s),
            "control_period_s": config.simulation.control_period_s,
            "chosen": chosen.as_dict() if chosen else None,
            "margin_checks": checks, "evaluations": [e.as_dict() for e in evaluations]}


def overlay_text(gains: dict[str, float], note: str) -> str:
    lines = ["# Velocity-compensated DCC corner designed by vehicle-dcc design-corner (docs/corner-design.md).",
             f"# {note}", "/**:", "  ros__parameters:", "    force_loop:",
             "      dcc_corner_loop: velocity_compensated"]
    lines += [f"      {key}: {value:.6g}" for key, value in gains.items()]
    return "\n".join(lines) + "\n"


__all__ = ["GAINS", "design_set", "evaluate", "hps_baselines", "margins_check", "overlay_text",
           "required_delay_margin_samples", "search"]
