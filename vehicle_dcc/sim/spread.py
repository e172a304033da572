"""The parameter-spread campaign: seeded draws of the truck's and the hardware's tolerances, each run
with the DCC and the HPS, to see that no draw puts the corner loop into a limit cycle
(``vehicle-dcc spread``; docs/corner-results.md "Parameter spread").

What is drawn, per draw, uniformly and independently (``SPREAD``):
- effective bulk modulus and valve flow gain, +/- 30 %: the plant's true values (config.tolerances);
  the corners keep computing with the datasheet values, as a board programmed from a datasheet does;
- the sprung masses, +/- 30 % (a lighter or heavier load; body mass, corner mass and both inertias
  scaled together, so the corners still share the load equally), and the unsprung mass +/- 30 %.
  The DCC's force target follows the true static corner load (a corner calibrates it at rest);
- tire stiffness +/- 20 %;
- cylinder friction (Coulomb and viscous together) and every sensor noise (pressure, stroke) x 0.5 to x 2.
Each draw runs the campaign roads (``campaign_roads``: an ISO 8608 class C road at 40 km/h and a 0.1 m
bump at 20 km/h, 6 s each, seeds not used elsewhere) with the DCC and the HPS of the same draw.
Outcome per draw: the DCC/HPS ratios of body-acceleration PTP and RMS (worst road) and the two
limit-cycle detectors (worst road). The runs go through the study engine (vehicle_dcc.sim.batch; on Dask
when ``vehicle-dcc spread`` is given workers): every draw is drawn first, in sequence from one seed, so
the draws do not depend on where or in which order their runs are carried out. Two verdicts are counted:
- ``over_detector``: a detector over the realism issue's threshold (valve current above 20 Hz > 0.10 of
  rated, stroke above 20 Hz > 0.3 mm);
- ``limit_cycle``: the valve current's detector over its threshold, or the stroke's over its threshold AND
  GROWN_OVER_NOMINAL x the nominal (undrawn) design's own value on the same road. Why: on the ISO C road at
  40 km/h the stroke above 20 Hz is mostly the road's own content through the lightly damped ~25 Hz
  wheel/oil mode (0.28 mm for the nominal design, 0.24-0.34 mm over the draws, with the valve current's
  detector at a few % of rated), so the absolute stroke threshold alone reads the road, not the loop. The
  rule is the margins' (vehicle_dcc.sim.margin_search.limit_cycle, docs/margins.md).
"""
from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from ..errors import ConfigError
from .road_families import iso_road, obstacle_road

SPREAD = {"bulk_modulus": 0.30, "flow_gain": 0.30, "sprung_mass": 0.30, "unsprung_mass": 0.30,
          "tire_stiffness": 0.20}
NOISE_FRICTION_RANGE = (0.5, 2.0)
HF_CURRENT_LIMIT = 0.10
HF_STROKE_LIMIT_M = 0.3e-3
GROWN_OVER_NOMINAL = 3.0
CAMPAIGN_SEED = 9000


def campaign_roads():
    return [iso_road("C", 40.0, CAMPAIGN_SEED, duration_s=6.0), obstacle_road("bump", 0.10, 1.0, 20.0, duration_s=6.0)]


def draw_factors(rng: np.random.Generator) -> dict[str, float]:
    factors = {key: float(rng.uniform(1.0 - s, 1.0 + s)) for key, s in SPREAD.items()}
    low, high = NOISE_FRICTION_RANGE
    factors["friction"] = float(rng.uniform(low, high))
    factors["noise"] = float(rng.uniform(low, high))
    return factors


def draw_config(config, factors: dict[str, float]):
    """``config`` with one draw's factors applied (module docstring)."""
    v, a, s = config.vehicle, config.actuator, config.sensors
    m = factors["sprung_mass"]
    corner_mass = v.corner_static_mass_kg * m
    return config.replace(
        vehicle={"body_mass_kg": v.body_mass_kg * m, "corner_static_mass_kg": corner_mass,
                 "pitch_inertia_kg_m2": v.pitch_inertia_kg_m2 * m, "roll_inertia_kg_m2": v.roll_inertia_kg_m2 * m,
                 "unsprung_mass_kg": v.unsprung_mass_kg * factors["unsprung_mass"],
                 "tire_stiffness_n_m": v.tire_stiffness_n_m * factors["tire_stiffness"]},
        tolerances={"bulk_modulus_factor": factors["bulk_modulus"], "flow_gain_factor": factors["flow_gain"]},
        actuator={"friction_coulomb_n": a.friction_coulomb_n * factors["friction"],
                  "friction_viscous_n_s_m": a.friction_viscous_n_s_m * factors["friction"]},
        sensors={"pressure_noise_pa": s.pressure_noise_pa * factors["noise"],
                 "stroke_noise_m": s.stroke_noise_m * factors["noise"]},
        dcc={"force_target_n": corner_mass * v.gravity_m_s2})


def _tasks(drawn, roads):
    """The runs of one configuration: the HPS and the DCC on every road (HPS first)."""
    from .batch import RunTask  # noqa: PLC0415

    return [RunTask.make(controller, drawn, road) for road in roads for controller in ("hps", "dcc")]


def nominal_stroke_hf(config, roads, *, run_many=None) -> dict[str, float]:
    """The undrawn design's stroke RMS above 20 Hz on each campaign road [m]."""
    from .batch import RunTask, require_success, run_serial  # noqa: PLC0415

    tasks = [RunTask.make("dcc", config, road) for road in roads]
    outcomes = require_success((run_many or run_serial)(tasks), tasks)
    return {road.name: o["metrics"]["stroke_hf_rms_m"] for road, o in zip(roads, outcomes)}


def _draw_row(factors: dict[str, float], roads, nominal: dict[str, float], outcomes) -> dict[str, Any]:
    """One draw's row from its runs (``_tasks`` order): worst road of every ratio and detector, the verdicts.
    The detectors are the metrics' own (vehicle_dcc.sim.metrics.limit_cycle_metrics with the drawn
    configuration's rated current, which compute_metrics uses)."""
    worst = {"ptp_ratio": 0.0, "rms_ratio": 0.0, "valve_current_hf_rms_fraction": 0.0, "stroke_hf_rms_m": 0.0,
             "saturation_fraction": 0.0}
    grown = False
    outcomes = iter(outcomes)
    for road in roads:
        hps, m = next(outcomes)["metrics"], next(outcomes)["metrics"]
        values = {"ptp_ratio": m["body_accel_ptp"] / hps["body_accel_ptp"],
                  "rms_ratio": m["body_accel_rms"] / hps["body_accel_rms"],
                  "saturation_fraction": m["saturation_fraction"],
                  "valve_current_hf_rms_fraction": m["valve_current_hf_rms_fraction"],
                  "stroke_hf_rms_m": m["stroke_hf_rms_m"]}
        worst = {key: max(worst[key], values[key]) for key in worst}
        grown |= values["stroke_hf_rms_m"] > max(HF_STROKE_LIMIT_M, GROWN_OVER_NOMINAL * nominal[road.name])
    worst["over_detector"] = (worst["valve_current_hf_rms_fraction"] > HF_CURRENT_LIMIT
                              or worst["stroke_hf_rms_m"] > HF_STROKE_LIMIT_M)
    worst["limit_cycle"] = worst["valve_current_hf_rms_fraction"] > HF_CURRENT_LIMIT or grown
    return {"factors": factors, **worst}


def run_draw(config, factors: dict[str, float], roads, nominal: dict[str, float], *, run_many=None) -> dict[str, Any]:
    """One draw's row: ``config`` drawn with ``factors``, HPS and DCC on every road."""
    from .batch import require_success, run_serial  # noqa: PLC0415

    tasks = _tasks(draw_config(config, factors), roads)
    return _draw_row(factors, roads, nominal, require_success((run_many or run_serial)(tasks), tasks))


def campaign(config, draws: int = 100, *, seed: int = 1,
             progress: Callable[[int, int], None] | None = None, run_many=None) -> dict[str, Any]:
    """``draws`` seeded draws (module docstring); the per-draw rows and the summary.

    Every run goes through ``run_many(tasks, on_done)`` (vehicle_dcc.sim.batch.run_serial by default; the
    command passes a study executor's): the nominal runs, then every draw's runs in one batch.
    ``progress(done, total)`` counts runs.
    """
    from .batch import require_success, run_serial  # noqa: PLC0415

    if isinstance(draws, bool) or not isinstance(draws, int) or draws < 1:
        raise ConfigError(f"draws = {draws!r}: must be a whole number >= 1")
    run_many = run_many or run_serial
    rng = np.random.Generator(np.random.PCG64(seed))
    roads = campaign_roads()
    nominal = nominal_stroke_hf(config, roads, run_many=run_many)
    drawn = [draw_factors(rng) for _ in range(draws)]   # the draws in sequence: one seed, one campaign
    tasks = [task for factors in drawn for task in _tasks(draw_config(config, factors), roads)]
    outcomes = require_success(run_many(tasks, progress), tasks)
    per_draw = 2 * len(roads)
    rows = [_draw_row(factors, roads, nominal, outcomes[i * per_draw:(i + 1) * per_draw])
            for i, factors in enumerate(drawn)]

    def stats(key):
        values = np.array([r[key] for r in rows])
        return {"median": float(np.median(values)), "worst": float(values.max())}

    return {"draws": draws, "seed": seed, "roads": [r.name for r in roads], "nominal_stroke_hf_rms_m": nominal,
            "limit_cycles": sum(r["limit_cycle"] for r in rows),
            "over_detector": sum(r["over_detector"] for r in rows),
            "ptp_ratio": stats("ptp_ratio"), "rms_ratio": stats("rms_ratio"),
            "valve_current_hf_rms_fraction": stats("valve_current_hf_rms_fraction"),
            "stroke_hf_rms_m": stats("stroke_hf_rms_m"), "saturation_fraction": stats("saturation_fraction"),
            "rows": rows}


__all__ = ["campaign", "campaign_roads", "draw_config", "draw_factors", "run_draw"]
