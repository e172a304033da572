"""The stroke-servo bench: the standing truck, corner l1 tracking a sine, the other corners holding 0.

This module owns the servo acceptance measurements of issue 11 (``vehicle-dcc servo-response`` prints
and plots them; tests assert the targets). Everything runs in process on the full nonlinear plant at the
engine's timing (4 ms ZOH, sample k read, u[k] held over [k, k+1]); deterministic, no randomness.

* ``sines``: 5, 10, 20 and 40 mm at 0.5, 1, 2 and 3 Hz for 3 s; RMS of x1 - x_d over t in [1, 3) s (the
  first second is the start transient) and the fraction of those steps l1's valve was saturated.
* ``bandwidth_hz``: on a 2 mm sine, the error amplitude sqrt(2) RMS(e) / A over whole periods after 1 s;
  the bandwidth is the highest grid frequency up to which every grid frequency stays <= 30 %.
* ``standstill_ptp_m``: after the 10 mm, 1 Hz sine all six corners hold 0 for 10 s; each corner's stroke
  peak-to-peak over the last 2 s, and whether it is still decaying (PTP at most half of the same window
  4 s earlier, or below 1e-5 m, the noise floor).
* ``bandwidth_above_body_mode_hz`` (beside the strict figure, not instead of it): the same rule counted
  from the locked-suspension body heave frequency up (``locked_body_heave_hz``). With five corners held
  rigidly the standing truck bounces on its tires (tire damping only, zeta ~ 0.07), and l1's sine
  excites that mode; the stroke error there measures how stiff the servo is against a resonating body,
  which is a property of the bench as much as of the loop.
* ``saturated_fraction_within_valve_rate``: the largest saturated fraction over the sines whose peak rate
  A 2 pi f is at most half the valve's rate at rated current under the static load (the others ask for
  more flow than the valve has: 40 mm at 2 and 3 Hz, 20 mm at 3 Hz).
* ``robustness``: the same under one extra sample of delay (u[k] applied over [k+1, k+2]), the plant's
  bulk modulus x 0.7, and its valve flow gain x 0.7 and x 1.3 (the controller keeps its nominal model).

The servo runs in "servo" mode with the base impedance switched off: the bench measures the position
servo itself, not the compliant corner built on it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.scenarios import scenario_from_mapping
from ..params import ProjectConfig
from ..signals import StrokeReferenceSample

AMPLITUDES_M = (0.005, 0.01, 0.02, 0.04)
FREQUENCIES_HZ = (0.5, 1.0, 2.0, 3.0)
SINE_S = 3.0
SETTLE_S = 1.0
BANDWIDTH_AMPLITUDE_M = 0.002
BANDWIDTH_ERROR_LIMIT = 0.30
BANDWIDTH_GRID_HZ = tuple(float(f) for f in np.round(np.arange(0.5, 20.01, 0.25), 2))
STANDSTILL_HOLD_S = 10.0
NOISE_FLOOR_M = 1.0e-5
VARIANTS = ("delay_plus_1_sample", "bulk_modulus_x0.7", "flow_gain_x0.7", "flow_gain_x1.3")


@dataclass
class SineRun:
    """One bench run: time, l1's reference and every stroke, l1's current and saturation flags."""

    time_s: np.ndarray
    reference_m: np.ndarray
    strokes_m: np.ndarray     # (steps, corners)
    currents_a: np.ndarray    # (steps, corners), as commanded
    saturated: np.ndarray     # l1
    extra: dict = field(default_factory=dict)


def locked_body_heave_hz(config: ProjectConfig) -> float:
    """Heave frequency of the sprung and unsprung masses on the tires with every stroke locked [Hz]."""
    vehicle = config.vehicle
    n = 2 * vehicle.axles
    mass = vehicle.body_mass_kg + n * vehicle.unsprung_mass_kg
    return math.sqrt(n * vehicle.tire_stiffness_n_m / mass) / (2.0 * math.pi)


def valve_rate_limit_m_s(config: ProjectConfig) -> float:
    """Stroke rate at rated current under the static load, extending (the steady flow law, eq. 3)."""
    from ..control.servo import FlowLinearizedServo  # noqa: PLC0415

    servo = FlowLinearizedServo(config)
    return servo.rate_gain(config.vehicle.corner_static_force_n, True) * config.actuator.rated_current_a


def bench_config(config: ProjectConfig) -> ProjectConfig:
    """The controller configuration the bench runs: the stroke servo (``force_loop.servo_corner_loop``
    stroke_servo) in servo mode without the base impedance. The velocity-compensated corner is a force loop
    with no stroke set-point to track, so the bench always measures the stroke servo, on whatever plant
    ``config`` describes (the realistic built-in one, or the ideal actuator)."""
    return config.replace(servo={"compliance_damping_n_s_m": 0.0}, force_loop={"servo_corner_loop": "stroke_servo"})


def plant_variant(config: ProjectConfig, variant: str | None) -> tuple[ProjectConfig, int]:
    """(plant configuration, extra delay in samples) of a robustness variant (None = nominal)."""
    actuator = config.actuator
    if variant is None:
        return config, 0
    if variant == "delay_plus_1_sample":
        return config, 1
    if variant == "bulk_modulus_x0.7":
        return config.replace(actuator={"bulk_modulus_pa": 0.7 * actuator.bulk_modulus_pa}), 0
    if variant in ("flow_gain_x0.7", "flow_gain_x1.3"):
        scale = 0.7 if variant.endswith("0.7") else 1.3
        return config.replace(actuator={"flow_gain_m3_s_a_sqrt_pa": scale * actuator.flow_gain_m3_s_a_sqrt_pa}), 0
    raise ValueError(f"variant = {variant!r}: one of {', '.join(VARIANTS)}")


def run_sine(config: ProjectConfig, amplitude_m: float, frequency_hz: float, *, sine_s: float = SINE_S,
             total_s: float | None = None, variant: str | None = None) -> SineRun:
    """l1 tracks A sin(2 pi f t) for ``sine_s`` then 0 until ``total_s``; the other corners hold 0."""
    from ..control.registry import make_corner_law  # noqa: PLC0415
    from ..model.plant import Plant  # noqa: PLC0415

    total_s = sine_s if total_s is None else total_s
    controller_config = bench_config(config)
    plant_config, delay = plant_variant(controller_config, variant)
    flat = scenario_from_mapping({"speed_m_s": 0.0, "duration_s": total_s, "road": {"components": []}},
                                 default_name="servo_bench", where="servo bench")
    plant = Plant(plant_config, flat, suspension="active")
    ids = controller_config.vehicle.geometry.ids
    controllers = [make_corner_law("servo", c, controller_config) for c in ids]
    period = controller_config.simulation.control_period_s
    steps = int(round(total_s / period))
    w = 2.0 * math.pi * frequency_hz
    commands = np.zeros(len(ids))
    pending = [np.zeros(len(ids)) for _ in range(delay)]
    time_s = np.arange(steps) * period
    reference = np.where(time_s < sine_s, amplitude_m * np.sin(w * time_s), 0.0)
    strokes = np.zeros((steps, len(ids)))
    currents = np.zeros((steps, len(ids)))
    saturated = np.zeros(steps, dtype=bool)
    for k in range(steps):
        t = time_s[k]
        if t < sine_s:
            first = StrokeReferenceSample(k, amplitude_m * math.sin(w * t), amplitude_m * w * math.cos(w * t),
                                          -amplitude_m * w * w * math.sin(w * t))
        else:
            first = StrokeReferenceSample(k, 0.0, 0.0, 0.0)
        hold = StrokeReferenceSample(k, 0.0, 0.0, 0.0)
        cap, rod, stroke, rate = plant.sensor_lists()
        for i, c in enumerate(controllers):
            commands[i] = c.update_values(k, cap[i], rod[i], stroke[i], rate[i], first if i == 0 else hold)
        strokes[k] = stroke
        currents[k] = commands
        saturated[k] = controllers[0].saturated
        if delay:
            pending.append(commands.copy())
            plant.advance(pending.pop(0))
        else:
            plant.advance(commands)
    return SineRun(time_s, reference, strokes, currents, saturated)


def _window(run: SineRun, start_s: float, end_s: float) -> np.ndarray:
    return (run.time_s >= start_s - 1e-9) & (run.time_s < end_s - 1e-9)


def sine_point(config: ProjectConfig, amplitude_m: float, frequency_hz: float, variant: str | None = None) -> dict:
    run = run_sine(config, amplitude_m, frequency_hz, variant=variant)
    window = _window(run, SETTLE_S, SINE_S)
    error = run.strokes_m[window, 0] - run.reference_m[window]
    return {"amplitude_m": amplitude_m, "frequency_hz": frequency_hz,
            "rms_error_m": float(np.sqrt(np.mean(error * error))),
            "saturated_fraction": float(np.mean(run.saturated[window]))}


def frequency_point(config: ProjectConfig, frequency_hz: float, variant: str | None = None) -> dict:
    """2 mm sine: error amplitude ratio, and the gain and phase of x1 / x_d (least-squares fit at f)."""
    periods = max(4, int(math.ceil(2.0 * frequency_hz)))
    sine_s = SETTLE_S + periods / frequency_hz
    run = run_sine(config, BANDWIDTH_AMPLITUDE_M, frequency_hz, sine_s=sine_s, variant=variant)
    window = _window(run, SETTLE_S, sine_s)
    t = run.time_s[window]
    x = run.strokes_m[window, 0]
    error = x - run.reference_m[window]
    w = 2.0 * math.pi * frequency_hz
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(basis, x, rcond=None)
    return {"frequency_hz": frequency_hz,
            "error_ratio": float(math.sqrt(2.0) * np.sqrt(np.mean(error * error)) / BANDWIDTH_AMPLITUDE_M),
            "gain": float(math.hypot(a, b) / BANDWIDTH_AMPLITUDE_M),
            "phase_deg": float(math.degrees(math.atan2(b, a)))}


def bandwidth(points: list[dict], from_hz: float = 0.0) -> float:
    """The highest grid frequency up to which every point (from ``from_hz`` on) has an error ratio <= 30 %
    (0 if the first fails)."""
    best = 0.0
    for p in sorted((p for p in points if p["frequency_hz"] >= from_hz), key=lambda p: p["frequency_hz"]):
        if p["error_ratio"] > BANDWIDTH_ERROR_LIMIT:
            break
        best = p["frequency_hz"]
    return best


def frequency_sweep(config: ProjectConfig, variant: str | None = None,
                    grid: tuple[float, ...] = BANDWIDTH_GRID_HZ) -> list[dict]:
    """The 2 mm points of ``grid``; above the body mode it stops three points after a failure (what lies
    beyond cannot count for either bandwidth)."""
    body_hz = locked_body_heave_hz(config)
    points, failures = [], 0
    for f in grid:
        points.append(frequency_point(config, f, variant))
        if f >= body_hz and points[-1]["error_ratio"] > BANDWIDTH_ERROR_LIMIT:
            failures += 1
            if failures >= 3:
                break
    return points


def standstill(config: ProjectConfig, variant: str | None = None) -> dict:
    total_s = SINE_S + STANDSTILL_HOLD_S
    run = run_sine(config, 0.01, 1.0, sine_s=SINE_S, total_s=total_s, variant=variant)
    last = run.strokes_m[_window(run, total_s - 2.0, total_s + 1.0)]
    earlier = run.strokes_m[_window(run, total_s - 6.0, total_s - 4.0)]
    ids = config.vehicle.geometry.ids
    last_ptp = np.ptp(last, axis=0)
    earlier_ptp = np.ptp(earlier, axis=0)
    decaying = [bool(lp <= 0.5 * ep or lp <= NOISE_FLOOR_M) for lp, ep in zip(last_ptp, earlier_ptp)]
    return {"standstill_ptp_m": {c: float(v) for c, v in zip(ids, last_ptp)},
            "standstill_max_ptp_m": float(np.max(last_ptp)),
            "standstill_decaying": all(decaying)}


def servo_report(config: ProjectConfig, variant: str | None = None, progress=None) -> dict:
    """Every bench figure of one plant variant (None = nominal)."""
    sines = []
    for a in AMPLITUDES_M:
        for f in FREQUENCIES_HZ:
            sines.append(sine_point(config, a, f, variant))
            if progress:
                progress(f"{variant or 'nominal'}: sine {a * 1e3:g} mm {f:g} Hz")
    if progress:
        progress(f"{variant or 'nominal'}: frequency sweep")
    sweep = frequency_sweep(config, variant)
    if progress:
        progress(f"{variant or 'nominal'}: standstill")
    limit = 0.5 * valve_rate_limit_m_s(config)
    within = [p["saturated_fraction"] for p in sines
              if p["amplitude_m"] * 2.0 * math.pi * p["frequency_hz"] <= limit]
    out = {"sines": sines, "bandwidth_hz": bandwidth(sweep),
           "bandwidth_above_body_mode_hz": bandwidth(sweep, locked_body_heave_hz(config)),
           "locked_body_heave_hz": locked_body_heave_hz(config),
           "saturated_fraction_within_valve_rate": max(within), "valve_rate_limit_m_s": 2.0 * limit,
           "frequency_response": sweep}
    out.update(standstill(config, variant))
    return out


def full_report(config: ProjectConfig, progress=None) -> dict:
    report = servo_report(config, None, progress)
    report["inner_loop"] = config.servo.inner_loop
    report["robustness"] = {v: servo_report(config, v, progress) for v in VARIANTS}
    return report


def sine_error(report: dict, amplitude_m: float, frequency_hz: float) -> float:
    """The RMS error of one grid point of a report."""
    for p in report["sines"]:
        if math.isclose(p["amplitude_m"], amplitude_m) and math.isclose(p["frequency_hz"], frequency_hz):
            return p["rms_error_m"]
    raise KeyError(f"no sine {amplitude_m} m at {frequency_hz} Hz in the report")
