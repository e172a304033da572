"""Stability margins of one corner's loop, two ways: a linearised loop (python-control) and simulation.

Linear (``linear_margins``): the loop is broken at the valve current of one corner.

* Plant P(z): a quarter-car corner linearised about the static point (docs/margins.md): sprung mass
  ``vehicle.corner_static_mass_kg``, the unsprung mass on the tire's spring-damper, the cylinder's two
  chambers (V01, V02, beta_e, leakage, A1, A2) fed through the valve's flow gains at the static
  pressures, the spool (``actuator.spool_model``), the viscous cylinder friction (Coulomb friction is
  left out: docs/margins.md says why). The plant's own tolerances (``tolerances.*``) apply, as in the
  simulated plant. Continuous state space -> zero-order hold at the control period -> z^-d for
  ``simulation.command_delay_samples``. Outputs: what the corner measures (P1, P2, x, and x' when
  ``sensors.stroke_rate_output`` is true).
* Controller C(z): identified from the corner's own code. A fresh
  :class:`~vehicle_dcc.control.CornerController` is fed the static measurement plus a small random
  sequence on every measured channel and a multi-input ARX model with one common denominator is
  fitted by least squares (smallest order whose residual is below ``ARX_RELATIVE_RESIDUAL``). The
  valve law is piecewise linear (its flow-law inversion switches with the sign of the commanded
  rate, like the valve's own flow gains): a small constant stroke offset keeps the law on one branch,
  ``branch=+1`` (extending) or ``-1`` (retracting), and the plant is linearised on the same branch.
* L = -C P (the corner feeds back u = C y, so L is the return ratio of a negative-feedback loop);
  ``control.stability_margins`` gives gain margin, phase margin and crossover; the delay margin in
  samples is min over gain crossovers of PM_i / (w_i T); the closed loop is stable when every pole of
  the state-space feedback lies inside the unit circle.

Simulated (``simulated_margins``, vehicle_dcc/sim/margin_search.py, re-exported here): short in-process
runs with a limit-cycle detector; :func:`margins_report` puts both together for the command.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .. import architectures
from ..errors import ConfigError
from ..params import ProjectConfig
from .margin_search import (HF_CURRENT_FRACTION_LIMIT, HF_STROKE_LIMIT_M, STEP_TIME_S, SIM_DURATION_S,  # noqa: F401
                            flat_step_scenario, limit_cycle, rough_scenario, simulated_margins)

ARX_MAX_ORDER = 12
ARX_RELATIVE_RESIDUAL = 1e-8      # r.m.s. equation residual / r.m.s. response below which an order is exact
IDENTIFICATION_STEPS = 600        # perturbed samples the ARX model is fitted on
WARMUP_STEPS = 50                 # static samples first (the law initialises from its first sample)
# Perturbation amplitudes (uniform in +/- this) of the measured channels, and the stroke offset that
# holds the law on one branch: small enough to stay linear, large against rounding at the static point.
PERTURBATION = {"cap_pressure_pa": 10.0, "rod_pressure_pa": 10.0, "stroke_m": 1.0e-7, "stroke_rate_m_s": 1.0e-6}
BRANCH_STROKE_OFFSET_M = 2.0e-6
# The offset is raised by this factor (at most BRANCH_OFFSET_TRIES times) until the law's rate command keeps
# the branch's sign on every step: the velocity-compensated loop's rate feed-forward alpha (x[k] - x[k-1]) / T
# moves the command far more per micrometre of stroke noise than the impedance's k x_offset holds it.
BRANCH_OFFSET_GROWTH = 4.0
BRANCH_OFFSET_TRIES = 8
MEASURED = ("cap_pressure_pa", "rod_pressure_pa", "stroke_m", "stroke_rate_m_s")
# controller name -> the corner law its corners run (the architecture table's)
MODES = {name: architectures.architecture(name).corner_law for name in architectures.controlled_names()}



def _control():
    try:
        import control  # noqa: PLC0415
    except ImportError as err:  # pragma: no cover - requirements.txt installs it
        raise ConfigError("python-control is not installed (pip install control, requirements.txt)") from err
    return control


# --------------------------------------------------------------------------------------------------
# Plant
# --------------------------------------------------------------------------------------------------
def static_measurement(config: ProjectConfig) -> dict[str, float]:
    """What a corner measures at rest: the static pressures holding m_s g, zero stroke and rate."""
    from ..model.plant import static_pressures  # noqa: PLC0415

    p1, p2 = static_pressures(config.actuator, config.vehicle.corner_static_force_n)
    return {"cap_pressure_pa": p1, "rod_pressure_pa": p2, "stroke_m": 0.0, "stroke_rate_m_s": 0.0}


def measured_channels(config: ProjectConfig) -> tuple[str, ...]:
    """The plant outputs the corner reads: P1, P2, x, and x' only when the plant publishes a rate."""
    rate = bool(getattr(getattr(config, "sensors", None), "stroke_rate_output", True))
    return MEASURED if rate else MEASURED[:3]


def corner_plant_continuous(config: ProjectConfig, branch: int = 1):
    """(A, B, C, D, state names) of the quarter-car corner linearised about rest, input the commanded
    valve current [A], outputs :func:`measured_channels` (deviations from rest, SI)."""
    if branch not in (1, -1):
        raise ConfigError(f"branch = {branch!r}: +1 (valve opening to extend) or -1 (to retract)")
    v, a = config.vehicle, config.actuator
    tol = getattr(config, "tolerances", None)
    flow_gain = a.flow_gain_m3_s_a_sqrt_pa * float(getattr(tol, "flow_gain_factor", 1.0))
    bulk = a.bulk_modulus_pa * float(getattr(tol, "bulk_modulus_factor", 1.0))
    rest = static_measurement(config)
    p1, p2 = rest["cap_pressure_pa"], rest["rod_pressure_pa"]
    ps, pr = a.supply_pressure_pa, a.return_pressure_pa
    if branch > 0:   # u > 0: supply -> cap chamber, rod chamber -> return
        kq1, kq2 = flow_gain * math.sqrt(ps - p1), flow_gain * math.sqrt(p2 - pr)
    else:            # u < 0: cap chamber -> return, supply -> rod chamber
        kq1, kq2 = flow_gain * math.sqrt(p1 - pr), flow_gain * math.sqrt(ps - p2)
    ms, mu = v.corner_static_mass_kg, v.unsprung_mass_kg
    kt, bt = v.tire_stiffness_n_m, v.tire_damping_n_s_m
    bf = float(getattr(a, "friction_viscous_n_s_m", 0.0))
    a1, a2, ct = a.cap_area_m2, a.rod_area_m2, a.leakage_m3_s_pa
    c1, c2 = bulk / a.cap_volume_m3, bulk / a.rod_volume_m3
    spool = str(getattr(a, "spool_model", "none"))
    names = ["body_m", "body_rate_m_s", "wheel_m", "wheel_rate_m_s", "cap_pressure_pa", "rod_pressure_pa"]
    if spool == "first_order":
        names += ["spool_a"]
    elif spool == "second_order":
        names += ["spool_a", "spool_rate_a_s"]
    elif spool != "none":
        raise ConfigError(f"actuator.spool_model = {spool!r}: the linear model knows none, first_order, "
                          "second_order")
    n = len(names)
    zs, vs, zu, vu, i1, i2 = range(6)
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    # Suspension force deviation on the body: A1 p1 - A2 p2 - b_f (vs - vu) (friction: viscous part).
    force = np.zeros(n)
    force[i1], force[i2] = a1, -a2
    force[vs] -= bf
    force[vu] += bf
    A[zs, vs] = 1.0
    A[vs] = force / ms
    A[zu, vu] = 1.0
    A[vu] = -force / mu
    A[vu, zu] -= kt / mu
    A[vu, vu] -= bt / mu
    # Chambers (eq. 2 at rest): p1' = beta/V01 (kq1 uv - A1 x' - Ct (p1 - p2)), p2' = beta/V02 (-kq2 uv + A2 x' + ...)
    A[i1, vs], A[i1, vu], A[i1, i1], A[i1, i2] = -c1 * a1, c1 * a1, -c1 * ct, c1 * ct
    A[i2, vs], A[i2, vu], A[i2, i1], A[i2, i2] = c2 * a2, -c2 * a2, c2 * ct, -c2 * ct
    if spool == "none":
        B[i1, 0], B[i2, 0] = c1 * kq1, -c2 * kq2
    else:
        sp = 6
        A[i1, sp], A[i2, sp] = c1 * kq1, -c2 * kq2
        if spool == "first_order":
            tau = a.spool_time_constant_s
            A[sp, sp] = -1.0 / tau
            B[sp, 0] = 1.0 / tau
        else:
            w = 2.0 * math.pi * a.spool_natural_frequency_hz
            zeta = a.spool_damping_ratio
            A[sp, sp + 1] = 1.0
            A[sp + 1, sp] = -w * w
            A[sp + 1, sp + 1] = -2.0 * zeta * w
            B[sp + 1, 0] = w * w
    rows = {"cap_pressure_pa": np.eye(n)[i1], "rod_pressure_pa": np.eye(n)[i2],
            "stroke_m": np.eye(n)[zs] - np.eye(n)[zu], "stroke_rate_m_s": np.eye(n)[vs] - np.eye(n)[vu]}
    C = np.array([rows[name] for name in measured_channels(config)])
    D = np.zeros((C.shape[0], 1))
    return A, B, C, D, tuple(names)


def corner_plant(config: ProjectConfig, branch: int = 1):
    """The discrete plant P(z) (python-control StateSpace, dt = control period): ZOH of the continuous
    corner, then z^-d for the command delay."""
    control = _control()
    A, B, C, D, _ = corner_plant_continuous(config, branch)
    period = config.simulation.control_period_s
    plant = control.c2d(control.ss(A, B, C, D), period, method="zoh")
    delay = int(config.simulation.command_delay_samples)
    if delay:
        plant = plant * control.ss(control.tf([1.0], [1.0] + [0.0] * delay, period))
    return plant


# --------------------------------------------------------------------------------------------------
# Controller: identified from the corner's own code
# --------------------------------------------------------------------------------------------------
class BranchSwitched(ConfigError):
    """The law's rate command changed sign during an identification run: it left the valve branch."""


def _branch_command(law) -> float | None:
    """The rate command whose sign picks the flow-law inversion's branch, or None if the law has none
    (the velocity-compensated loop's v, the flow-linearised stroke servo's v)."""
    if getattr(law, "force_loop", None) is not None:
        return law.force_loop.rate_command_m_s
    if getattr(law, "servo", None) is not None:
        return law.servo.rate_command
    return None


def law_response(config: ProjectConfig, mode: str, perturbation: np.ndarray, *, branch: int = 1,
                 warmup: int = WARMUP_STEPS, stroke_offset_m: float = BRANCH_STROKE_OFFSET_M) -> np.ndarray:
    """The corner law's linear current response [A] to ``perturbation`` (steps x channels of
    :func:`measured_channels`, SI deviations from the static measurement).

    The symmetric difference (u(rest + y) - u(rest - y)) / 2: the offset current and every even-order
    term of the law's nonlinearity (the flow-law inversion's square root) cancel, so what is left is
    linear to third order in the perturbation.

    Runs :class:`vehicle_dcc.control.CornerController` (corner l1) itself: ``warmup`` static samples
    first, the stroke offset by ``-branch * stroke_offset_m`` throughout (the law's branch), servo mode
    with a constant zero stroke reference. Raises :class:`BranchSwitched` if the law's rate command
    takes the other branch's sign on any step (the response would not be linear).
    """
    from ..control.registry import corner_law_spec, make_corner_law  # noqa: PLC0415
    from ..signals import StrokeReferenceSample  # noqa: PLC0415

    channels = measured_channels(config)
    perturbation = np.asarray(perturbation, dtype=np.float64)
    if perturbation.ndim != 2 or perturbation.shape[1] != len(channels):
        raise ConfigError(f"perturbation has shape {perturbation.shape}: expected (steps, {len(channels)})")
    rest = static_measurement(config)
    rest["stroke_m"] -= branch * stroke_offset_m
    steps = warmup + perturbation.shape[0]
    full = np.zeros((steps, len(MEASURED)))
    full[warmup:, :len(channels)] = perturbation
    out = []
    for scale in (1.0, -1.0):
        law = make_corner_law(mode, "l1", config)
        follows = corner_law_spec(mode).takes_reference
        currents = np.empty(steps)
        for k in range(steps):
            p1, p2, x, rate = (rest[name] + scale * full[k, j] for j, name in enumerate(MEASURED))
            reference = StrokeReferenceSample(k, 0.0, 0.0, 0.0) if follows else None
            currents[k] = law.update_values(k, p1, p2, x, rate, reference)
            if law.fallback:
                raise ConfigError(f"the {mode} corner fell back to the valve null at identification step {k} "
                                  f"(faults {law.faults})")
            command = _branch_command(law)
            if command is not None and not command * branch > 0.0:
                raise BranchSwitched(f"the {mode} corner's rate command {command!r} m/s left branch {branch} at "
                                     f"step {k} (stroke offset {stroke_offset_m!r} m)")
        out.append(currents)
    return 0.5 * (out[0] - out[1])[warmup:]


@dataclass(frozen=True)
class IdentifiedLaw:
    """u[k] + sum_i a_i u[k-i] = sum_j sum_i b[j, i] y_j[k-i]: the corner law as one common-denominator
    multi-input transfer function (``denominator`` = [1, a_1 .. a_n], ``numerators`` = b, one row per
    channel, SI: A per unit of the channel)."""

    mode: str
    branch: int
    channels: tuple[str, ...]
    denominator: np.ndarray
    numerators: np.ndarray
    relative_residual: float
    period_s: float
    stroke_offset_m: float = BRANCH_STROKE_OFFSET_M   # the branch-holding stroke offset it was identified at

    @property
    def order(self) -> int:
        return len(self.denominator) - 1

    def simulate(self, perturbation: np.ndarray) -> np.ndarray:
        """The model's current for ``perturbation`` (steps x channels), from rest."""
        from scipy.signal import lfilter  # noqa: PLC0415

        perturbation = np.asarray(perturbation, dtype=np.float64)
        return sum(lfilter(self.numerators[j], self.denominator, perturbation[:, j])
                   for j in range(len(self.channels)))

    def state_space(self):
        """Observer-canonical realisation (order n, 1 output, one input per channel), dt = the period."""
        control = _control()
        a = self.denominator[1:]
        n = self.order
        b0 = self.numerators[:, 0]
        if n == 0:
            return control.ss(np.zeros((0, 0)), np.zeros((0, len(b0))), np.zeros((1, 0)), b0[None, :],
                              self.period_s)
        A = np.zeros((n, n))
        A[:, 0] = -a
        A[:n - 1, 1:] = np.eye(n - 1)
        B = (self.numerators[:, 1:] - np.outer(b0, a)).T
        C = np.zeros((1, n))
        C[0, 0] = 1.0
        return control.ss(A, B, C, b0[None, :], self.period_s)


def _arx_fit(y: np.ndarray, u: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Least-squares ARX of ``order`` from rest (zero history): (denominator, numerators, rel. residual)."""
    steps, m = y.shape
    def lag(x, i):
        return np.concatenate([np.zeros(i), x[:steps - i]]) if i else x
    columns = [-lag(u, i) for i in range(1, order + 1)]
    columns += [lag(y[:, j], i) for j in range(m) for i in range(order + 1)]
    X = np.column_stack(columns)
    scale = np.sqrt(np.mean(X * X, axis=0))
    scale[scale == 0.0] = 1.0
    theta, *_ = np.linalg.lstsq(X / scale, u, rcond=None)
    theta = theta / scale
    residual = u - X @ theta
    rms = float(np.sqrt(np.mean(u * u)))
    relative = float(np.sqrt(np.mean(residual * residual))) / rms if rms > 0.0 else 0.0
    denominator = np.concatenate([[1.0], theta[:order]])
    numerators = theta[order:].reshape(m, order + 1)
    return denominator, numerators, relative


def random_perturbation(config: ProjectConfig, steps: int, seed: int) -> np.ndarray:
    """Uniform random samples in +/- PERTURBATION on every measured channel (steps x channels)."""
    rng = np.random.default_rng(seed)
    amplitudes = np.array([PERTURBATION[name] for name in measured_channels(config)])
    return rng.uniform(-1.0, 1.0, size=(steps, len(amplitudes))) * amplitudes


def identify_law(config: ProjectConfig, mode: str, *, branch: int = 1, seed: int = 0,
                 steps: int = IDENTIFICATION_STEPS) -> IdentifiedLaw:
    """Fit the corner law's discrete linear response (see the module docstring)."""
    y = random_perturbation(config, steps, seed)
    offset = BRANCH_STROKE_OFFSET_M
    for attempt in range(BRANCH_OFFSET_TRIES + 1):
        try:
            u = law_response(config, mode, y, branch=branch, stroke_offset_m=offset)
            break
        except BranchSwitched:
            if attempt == BRANCH_OFFSET_TRIES:
                raise
            offset *= BRANCH_OFFSET_GROWTH
    if not np.any(u):
        raise ConfigError(f"the {mode} corner's current does not respond to its measurements")
    # Inputs and output in units of their own size: the least squares sees numbers near 1.
    y_scale = np.array([PERTURBATION[name] for name in measured_channels(config)])
    u_scale = float(np.sqrt(np.mean(u * u)))
    best = None
    for order in range(ARX_MAX_ORDER + 1):
        den, num, relative = _arx_fit(y / y_scale, u / u_scale, order)
        if best is None or relative < best[2]:
            best = (den, num, relative)
        if relative < ARX_RELATIVE_RESIDUAL:
            best = (den, num, relative)
            break
    den, num, relative = best
    num = num * u_scale / y_scale[:, None]
    return IdentifiedLaw(mode=mode, branch=branch, channels=measured_channels(config), denominator=den,
                         numerators=num, relative_residual=relative,
                         period_s=config.simulation.control_period_s, stroke_offset_m=offset)


# --------------------------------------------------------------------------------------------------
# Linear margins
# --------------------------------------------------------------------------------------------------
def loop_transfer(config: ProjectConfig, mode: str, branch: int = 1):
    """(L = -C P as a discrete StateSpace, the IdentifiedLaw)."""
    law = identify_law(config, mode, branch=branch)
    loop = -(law.state_space() * corner_plant(config, branch))
    return loop, law


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


FREQUENCY_POINTS = 6000           # log-spaced frequency grid of the loop's response, up to Nyquist
LOWEST_FREQUENCY_RAD_S = 1.0e-2
NEUTRAL_POLE_TOLERANCE = 1.0e-7   # |z| - 1 below this counts as the neutral pressure-level mode (docs)


def loop_response(loop, period_s: float):
    """The loop's frequency response on FREQUENCY_POINTS log-spaced frequencies up to Nyquist
    (control.FrequencyResponseData), evaluated from the state space at each frequency."""
    control = _control()
    nyquist = math.pi / period_s
    omega = np.logspace(math.log10(LOWEST_FREQUENCY_RAD_S), math.log10(nyquist), FREQUENCY_POINTS)
    omega[-1] = nyquist
    return control.frd(loop, omega)


def margins_of_loop(loop, period_s: float) -> dict[str, Any]:
    """Gain margin [dB], phase margin [deg], crossover [rad/s], delay margin [samples] of the return
    ratio ``loop`` (negative feedback), and whether its unity feedback is stable (docs/margins.md).

    Every gain crossover (|L| = 1) and phase crossover (phase -180 deg) comes from
    control.stability_margins on the loop's frequency response (not on its transfer-function
    polynomials: at this order, with poles at and near z = 1, their roots are not accurate). |L| crosses
    1 several times on a corner loop (the realised spring through the valve's integration at a few rad/s,
    the body and wheel modes, the force loop); all are listed under ``gain_crossovers``.

    * ``phase_margin_deg``, ``crossover_rad_s``: the highest-frequency gain crossover (the loop's own).
    * ``delay_margin_samples``: the worst over every gain crossover. For a stable closed loop the delay
      that takes crossover i to -180 deg is (PM_i mod 360 deg) / (w_i T) >= 0 (a crossover whose phase is
      already below -180 deg, PM_i < 0, of a conditionally stable loop needs 360 + PM_i more); for an
      unstable one it is min PM_i / (w_i T) (negative).
    * ``gain_margin_db``: stable closed loop: the smallest gain increase that reaches -1, min of 1/|L|
      over the phase crossovers with |L| < 1, and ``gain_reduction_margin_db`` the largest with |L| > 1
      (negative dB); None where there is no such crossover (that side is unbounded); unstable: the phase crossover closest to 0 dB.
    """
    control = _control()
    response = loop_response(loop, period_s)
    gms, pms, _, wpcs, wcs, _ = control.stability_margins(response, returnall=True)
    gms, wpcs = list(np.atleast_1d(gms)), list(np.atleast_1d(wpcs))
    at_nyquist = complex(np.squeeze(loop(-1.0)))   # z = exp(j pi)
    if at_nyquist.real < 0.0 and abs(at_nyquist.imag) <= 1e-9 * abs(at_nyquist):
        gms.append(1.0 / abs(at_nyquist))   # the phase is -180 deg exactly at Nyquist
        wpcs.append(math.pi / period_s)
    closed = control.feedback(loop, 1.0, sign=-1)
    poles = closed.poles()
    radius = float(np.max(np.abs(poles))) if poles.size else 0.0
    neutral = int(np.count_nonzero(np.abs(np.abs(poles) - 1.0) <= NEUTRAL_POLE_TOLERANCE))
    stable = bool(radius < 1.0 + NEUTRAL_POLE_TOLERANCE)
    phase_crossings = sorted((float(w), 20.0 * math.log10(g)) for g, w in zip(gms, wpcs)
                             if g > 0.0 and math.isfinite(g) and math.isfinite(w))
    gain_db = [g for _, g in phase_crossings]
    if stable:
        up = [g for g in gain_db if g > 0.0]
        down = [g for g in gain_db if g < 0.0]
        gain_margin = min(up) if up else None      # None: no phase crossover on that side (unbounded)
        reduction = max(down) if down else None
    else:
        gain_margin = min(gain_db, key=abs) if gain_db else None
        reduction = None
    crossings = sorted((float(w), float(p)) for p, w in zip(np.atleast_1d(pms), np.atleast_1d(wcs))
                       if math.isfinite(p) and math.isfinite(w) and w > 0.0)
    listed = []
    for w, p in crossings:
        lag = (p % 360.0) if stable else p
        listed.append({"rad_s": w, "phase_margin_deg": p, "delay_margin_samples": math.radians(lag) / (w * period_s)})
    if listed:
        phase_margin, crossover = listed[-1]["phase_margin_deg"], listed[-1]["rad_s"]
        delay = min(c["delay_margin_samples"] for c in listed)
    else:
        phase_margin = crossover = delay = None
    return {
        "gain_margin_db": gain_margin,
        "gain_reduction_margin_db": reduction,
        "phase_margin_deg": phase_margin,
        "crossover_rad_s": crossover,
        "delay_margin_samples": float(delay) if delay is not None else None,
        "closed_loop_stable": stable,
        "closed_loop_spectral_radius": radius,
        "neutral_closed_loop_poles": neutral,
        "gain_crossovers": listed,
        "phase_crossovers": [{"rad_s": w, "gain_margin_db": g} for w, g in phase_crossings],
    }


def linear_margins(config: ProjectConfig, controller: str) -> dict[str, Any]:
    """The linearised loop's margins of ``controller`` ("dcc" | "mpid"), the worse of the two valve
    branches in the top-level keys (docs/margins.md), each branch's own under ``branches``."""
    mode = _mode(controller)
    period = config.simulation.control_period_s
    branches = {}
    for name, branch in (("extending", 1), ("retracting", -1)):
        loop, law = loop_transfer(config, mode, branch)
        entry = margins_of_loop(loop, period)
        entry["controller_order"] = law.order
        entry["identification_relative_residual"] = law.relative_residual
        branches[name] = entry
    worst = dict(min(branches.values(), key=lambda e: (e["closed_loop_stable"], _key(e["phase_margin_deg"]))))
    stable = all(e["closed_loop_stable"] for e in branches.values())
    for key in ("gain_margin_db", "delay_margin_samples"):
        values = [e[key] for e in branches.values() if e[key] is not None]
        worst[key] = min(values, key=abs if (key == "gain_margin_db" and not stable) else float) if values else None
    if stable:
        reductions = [e["gain_reduction_margin_db"] for e in branches.values() if e["gain_reduction_margin_db"] is not None]
        worst["gain_reduction_margin_db"] = max(reductions) if reductions else None
    worst["closed_loop_stable"] = stable
    worst["measured_channels"] = list(measured_channels(config))
    worst["branches"] = branches
    return worst


def _key(value: float | None) -> float:
    return math.inf if value is None else value


def _mode(controller: str) -> str:
    if controller not in MODES:
        raise ConfigError(f"controller = {controller!r}: margins are measured for {', '.join(MODES)}")
    return MODES[controller]


def margins_report(config: ProjectConfig, controllers: tuple[str, ...] = ("dcc", "mpid"), *,
                   linear_only: bool = False, duration_s: float = SIM_DURATION_S,
                   progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Everything ``vehicle-dcc margins --json`` writes: per controller, linear and simulated margins."""
    from ..params import plant_profile  # noqa: PLC0415  (the one description of a plant profile)

    out: dict[str, Any] = {"plant": plant_profile(config), "controllers": {}}
    for controller in controllers:
        if progress is not None:
            progress(f"{controller}: linearised loop")
        entry: dict[str, Any] = {"linear": linear_margins(config, controller)}
        if not linear_only:
            entry["simulated"] = simulated_margins(config, controller, duration_s=duration_s, progress=progress)
        out["controllers"][controller] = entry
    return out


__all__ = ["BranchSwitched", "IdentifiedLaw", "corner_plant", "corner_plant_continuous", "flat_step_scenario", "identify_law",
           "law_response", "limit_cycle", "linear_margins", "loop_transfer", "margins_of_loop", "margins_report",
           "measured_channels", "rough_scenario", "simulated_margins", "static_measurement"]
