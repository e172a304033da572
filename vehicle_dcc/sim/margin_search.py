"""Simulated stability margins of a corner loop: limit-cycle detection and the margin searches.

Short in-process runs (:func:`vehicle_dcc.sim.engine.run_inproc`) on a flat road with a 10 mm step under
wheel l1 and on an ISO 8608 class C road at 50 km/h find the largest extra command delay, valve-gain
factor (``tolerances.flow_gain_factor``, plant only) and force-loop-gain factor (the DCC's, through
:func:`vehicle_dcc.control.force_loop.scale_force_loop_gain`) with no limit cycle (:func:`limit_cycle`),
by bisection: integers for the delay, a doubling then bisection in log space for the gains. The
linearised counterpart is vehicle_dcc/sim/margins.py; docs/margins.md has the definitions.
"""
from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from ..errors import ConfigError
from ..params import ProjectConfig

CONTROLLERS = ("dcc", "mpid")

# Limit-cycle detection (simulated margins)
HF_CURRENT_FRACTION_LIMIT = 0.10    # valve current r.m.s. above 20 Hz over the rated current
HF_STROKE_LIMIT_M = 0.3e-3          # stroke r.m.s. above 20 Hz
DECAY_WINDOW_S = 1.0                # flat road: the current's r.m.s. in the last window vs. the first
NOT_DECAYING_RATIO = 0.5            # ... after the step: a late r.m.s. at least this fraction = not decaying
NOT_DECAYING_FLOOR_FRACTION = 0.02  # ... and above this fraction of the rated current (over sensor noise)
GROWTH_RATIO = 3.0                  # rough road: last window's current r.m.s. over an early window's
STEP_TIME_S = 0.5                   # flat road: the 10 mm step rises under l1 here
STEP_HEIGHT_M = 0.010
STEP_RAMP_S = 0.02
SIM_DURATION_S = 6.0
ROUGH_SPEED_KM_H = 50.0
MAX_GAIN_FACTOR = 16.0              # searches stop at +/- 24 dB
GAIN_BISECTIONS = 5                 # factor resolution 2^(4 / 2^5): ~0.75 dB


def flat_step_scenario(duration_s: float = SIM_DURATION_S):
    """The standing truck; a 10 mm step rises under wheel l1 at STEP_TIME_S over STEP_RAMP_S."""
    from ..model.road import Block, RoadSpec  # noqa: PLC0415
    from ..model.scenarios import Scenario  # noqa: PLC0415

    block = Block(start_m=-0.5, length_m=1.0, height_left_m=STEP_HEIGHT_M, height_right_m=0.0,
                  ramp_start_s=STEP_TIME_S, ramp_time_s=STEP_RAMP_S)
    return Scenario(name="margins_flat_step", description="standing truck, 10 mm step under l1",
                    speed_m_s=0.0, duration_s=duration_s, road=RoadSpec(components=(block,), resolution_m=0.01))


def rough_scenario(duration_s: float = SIM_DURATION_S):
    """ISO 8608 class C, independent tracks, at 50 km/h."""
    from ..model.road import IsoRandomRoad, RoadSpec  # noqa: PLC0415
    from ..model.scenarios import Scenario  # noqa: PLC0415

    road = IsoRandomRoad(iso_class="C", seed=22, start_m=0.0, fade_in_m=5.0)
    return Scenario(name="margins_rough_c50", description="ISO 8608 class C at 50 km/h",
                    speed_m_s=ROUGH_SPEED_KM_H / 3.6, duration_s=duration_s,
                    road=RoadSpec(components=(road,), resolution_m=0.01))


def _window_rms(current: np.ndarray, period_s: float, start_s: float, length_s: float) -> float:
    """Worst corner's r.m.s. of the current (its window mean removed) over [start, start + length)."""
    a, b = int(round(start_s / period_s)), int(round((start_s + length_s) / period_s))
    window = current[a:b]
    if window.shape[0] < 2:
        return math.nan
    window = window - window.mean(axis=0)
    return float(np.max(np.sqrt(np.mean(window * window, axis=0))))


def limit_cycle(record, rated_current_a: float, road: str) -> dict[str, Any]:
    """Whether a run's record shows a limit cycle (docs/margins.md), and the numbers it is judged on.

    A limit cycle is either detector of :func:`vehicle_dcc.sim.metrics.limit_cycle_metrics` over its
    limit (current above 20 Hz > 10 % rated, stroke above 20 Hz > 0.3 mm), or a non-finite signal / a
    fallback, or, below 20 Hz, an oscillation that does not die out:
    - flat road (``road="flat"``): the current's r.m.s. over the last DECAY_WINDOW_S is at least
      NOT_DECAYING_RATIO of its r.m.s. over the DECAY_WINDOW_S after the step, and above
      NOT_DECAYING_FLOOR_FRACTION of the rated current (a decaying response falls far below both);
    - rough road: the last window's r.m.s. exceeds GROWTH_RATIO x that of the window starting at 1.5 s
      (a stationary ride keeps the ratio near 1).
    """
    from .metrics import limit_cycle_metrics  # noqa: PLC0415

    signals = record.signals
    current = signals["current_a"]
    period = record.control_period_s
    out: dict[str, Any] = dict(limit_cycle_metrics(record, rated_current_a))
    end = record.steps * period
    late = _window_rms(current, period, end - DECAY_WINDOW_S, DECAY_WINDOW_S)
    if road == "flat":
        early = _window_rms(current, period, STEP_TIME_S, DECAY_WINDOW_S)
        out["late_over_early_current_rms"] = late / early if early > 0.0 else math.inf
        oscillating = (late >= NOT_DECAYING_RATIO * early and late > NOT_DECAYING_FLOOR_FRACTION * rated_current_a)
    else:
        early = _window_rms(current, period, 1.5, DECAY_WINDOW_S)
        out["late_over_early_current_rms"] = late / early if early > 0.0 else math.inf
        oscillating = late > GROWTH_RATIO * early
    broken = (not np.all(np.isfinite(current)) or bool(np.any(signals["fallback"])))
    hf = out["valve_current_hf_rms_fraction"]
    stroke = out["stroke_hf_rms_m"]
    out["limit_cycle"] = bool(broken or oscillating or not (hf <= HF_CURRENT_FRACTION_LIMIT)
                              or not (stroke <= HF_STROKE_LIMIT_M))
    return out


def scale_force_gain(config: ProjectConfig, factor: float) -> ProjectConfig:
    """The DCC's force-loop gain times ``factor`` (control.force_loop.scale_force_loop_gain: K_f and K_I
    of the impedance rule for the stroke-servo cascade, the crossover for the velocity-compensated loop)."""
    from ..control.force_loop import scale_force_loop_gain  # noqa: PLC0415

    return scale_force_loop_gain(config, factor)


def _unstable(config: ProjectConfig, controller: str, road: str, duration_s: float) -> bool:
    from .engine import run_inproc  # noqa: PLC0415

    scenario = flat_step_scenario(duration_s) if road == "flat" else rough_scenario(duration_s)
    try:
        result = run_inproc(config, scenario, controller)
    except (ValueError, FloatingPointError, OverflowError):
        return True
    return limit_cycle(result.record, config.actuator.rated_current_a, road)["limit_cycle"]


def _largest_delay(stable: Callable[[int], bool], high: int) -> int | None:
    """Largest k in [0, high] with stable(k) (assumed monotone); None if stable(0) is False."""
    if not stable(0):
        return None
    if stable(high):
        return high
    lo, hi = 0, high
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return lo


def _largest_factor_db(stable: Callable[[float], bool]) -> float:
    """Largest factor (in dB) with stable(factor), by doubling/halving then bisection in log space,
    clipped at +/- 20 log10(MAX_GAIN_FACTOR)."""
    limit = math.log2(MAX_GAIN_FACTOR)
    if stable(1.0):
        lo, hi = 0.0, None
        e = 1.0
        while e <= limit:
            if stable(2.0 ** e):
                lo = e
                e += 1.0
            else:
                hi = e
                break
        if hi is None:
            return 20.0 * math.log10(2.0 ** lo)
    else:
        hi, lo = 0.0, None
        e = -1.0
        while e >= -limit:
            if stable(2.0 ** e):
                lo = e
                break
            hi = e
            e -= 1.0
        if lo is None:
            return 20.0 * math.log10(2.0 ** -limit)
    for _ in range(GAIN_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if stable(2.0 ** mid):
            lo = mid
        else:
            hi = mid
    return 20.0 * math.log10(2.0 ** lo)


def simulated_margins(config: ProjectConfig, controller: str, *, duration_s: float = SIM_DURATION_S,
                      roads: tuple[str, ...] = ("flat", "rough"),
                      progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The simulated margins of ``controller``: the worst over ``roads`` in the top-level keys, each
    road's own under ``roads``. Delay margin in extra samples (None: the nominal design limit-cycles),
    gain margins in dB (negative: only a reduced gain is free of limit cycles)."""
    if controller not in CONTROLLERS:
        raise ConfigError(f"controller = {controller!r}: margins are measured for {', '.join(CONTROLLERS)}")
    base_delay = int(config.simulation.command_delay_samples)
    max_extra = 10 - base_delay   # simulation.command_delay_samples is at most 10
    per_road: dict[str, dict[str, Any]] = {}
    runs = [0]

    def tell(text: str) -> None:
        if progress is not None:
            progress(f"{controller}: {text} (run {runs[0]})")

    for road in roads:
        def check(cfg: ProjectConfig, what: str) -> bool:
            runs[0] += 1
            tell(f"{road} road, {what}")
            return not _unstable(cfg, controller, road, duration_s)

        entry: dict[str, Any] = {}
        entry["nominal_limit_cycle"] = not check(config, "nominal")
        entry["delay_margin_samples"] = _largest_delay(
            lambda k: check(config.replace(simulation={"command_delay_samples": base_delay + k}), f"delay +{k}"),
            max_extra)
        flow = float(config.tolerances.flow_gain_factor)
        entry["valve_gain_margin_db"] = _largest_factor_db(
            lambda f: check(config.replace(tolerances={"flow_gain_factor": flow * f}), f"valve gain x{f:.3g}"))
        if controller == "dcc":
            entry["force_gain_margin_db"] = _largest_factor_db(
                lambda f: check(scale_force_gain(config, f), f"force gain x{f:.3g}"))
        per_road[road] = entry
    out: dict[str, Any] = {}
    for key in ("delay_margin_samples", "valve_gain_margin_db", "force_gain_margin_db"):
        values = [e.get(key) for e in per_road.values() if key in e]
        if values:
            out[key] = None if any(v is None for v in values) else min(values)
    out["nominal_limit_cycle"] = any(e["nominal_limit_cycle"] for e in per_road.values())
    out["runs"] = runs[0]
    out["duration_s"] = duration_s
    out["roads"] = per_road
    return out


__all__ = ["flat_step_scenario", "limit_cycle", "rough_scenario", "scale_force_gain", "simulated_margins"]
