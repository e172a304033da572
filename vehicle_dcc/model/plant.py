"""The simulated truck: body, wheels, tires, electro-hydraulic actuators (or the passive suspension).

This module owns the plant's equations and their integration; it imports no ROS. ``Plant`` is the
one object the in-process engine and the ROS ``plant_sim`` node both step.

Model (paper Section 2, docs/paper.md §1; docs/physics.md has every equation and interpretation):

* Sprung body with heave Z, pitch theta (nose-up positive) and roll phi (left-side-up positive),
  written in the paper's deviation-from-static form (eq. 1) for any axle count N (2N corners)::

      M Z''      = sum_i dF_i
      Iy theta'' = sum_i x_i dF_i          dF_i = F_i - m_si g   (suspension force deviation)
      Ix phi''   = sum_i y_i dF_i

  Using deviations for all three equations is what the paper does; it also hides that equal
  55 kN corner loads do not balance the 3-axle truck's pitch moment about its stated CG.
* Corner i: stroke dz_i = Z + x_i theta + y_i phi - z_ui (extension positive, 0 at rest), and an
  unsprung mass m_u z_ui'' = F_tire,i - (m_s + m_u) g - dF_i. The tire is a spring-damper that
  cannot pull: with the spring force S = (m_s + m_u) g + k_t (q_i - z_ui), F_tire = 0 while S <= 0
  (wheel off the road) and max(0, S + b_t (q_i' - z_ui')) in contact.
* Active corner: EHA eqs. (2)-(3): chamber volumes V01 + A1 dz and V02 - A2 dz, bulk modulus,
  leakage Ct (P1 - P2), critically-centred valve with the sign function and xv = kv u lumped into
  the flow gain (current u in A, saturated at the rated current); F = P1 A1 - P2 A2. Pressures stay
  in [min_pressure, Ps]: their rates are zeroed at a bound they would cross, and the state is
  clamped after every sub-step (cavitation floor below, relief at supply above).
* Passive corner (HPS): F = m_s g - k_s dz - b_s dz'.
* Ideal corner (the impedance the DCC emulates, vehicle_dcc.control.ideal): a passive corner with
  the emulated spring k_eff = K_d/(K_f unit) and damper b_eff = B_d/(K_f unit) instead of the HPS's,
  plus a per-corner force offset [N] held over the control period (the DCC's force integral):
  F = m_s g - k_eff dz - b_eff dz' + offset_i. The offsets travel in the currents argument, are not
  saturated, and only this mode reads them.
* Both: stroke end stops, a stiff spring-damper beyond stroke_min/max that only pushes.
* Road: wheel i sees the road at x = v t + (x_i - x_front) (vehicle_dcc.model.road conventions).

Integration: fixed-step classical RK4, ``SimulationParams.substeps`` sub-steps per control period,
zero-order-hold currents; deterministic (no adaptive steps, no randomness). The kernel (``_advance_with``)
does the floating-point operations of one ``_rates`` call per stage in the same order, and skips only
what never reaches the state: the stages' auxiliary outputs, and repeated road look-ups at a time
already evaluated (the road depends on time alone). Its results are bit-identical to those calls.

Why numba: the model is ~30 states with per-corner branches (valve sign, tire lift-off, end stops,
pressure bounds). Vectorised numpy costs ~113 us per RK4 step at this size (per-call overhead of
small arrays), a numba ``@njit`` kernel ~0.3 us (measured when the kernel was written); with 10-40
sub-steps per 4 ms period only the compiled kernel runs hundreds of times faster than real time.
``cache=True`` keeps the compiled kernel on disk, so only the first import compiles (~seconds).

Why one module: the compiled kernel and the :class:`Plant` wrapper share the packed layouts (the
``PRM_*``, ``GEO_*``, ``AUX_*`` and ``ST_*`` indices). Every index the wrapper fills is one the kernel
reads in the same step, so a change to a layout changes both halves at once; kept in one file, the
contract between them is visible in one place.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..params import ActuatorParams, ProjectConfig
from ..signals import CornerMeasurement, ImuSample
from .road import Road
from .scenarios import Scenario
from .sensors import IMU_VALUES, SensorModel, imu_values

SUSPENSIONS = ("active", "passive", "ideal")

# --- Named indices into the kernel's parameter vector --------------------------------------------
PRM_BODY_MASS = 0
PRM_PITCH_INERTIA = 1
PRM_ROLL_INERTIA = 2
PRM_UNSPRUNG_MASS = 3
PRM_TIRE_STIFFNESS = 4
PRM_TIRE_DAMPING = 5
PRM_CORNER_STATIC_FORCE = 6     # m_s g: suspension force at rest
PRM_TIRE_STATIC_FORCE = 7       # (m_s + m_u) g: tire force at rest
PRM_CAP_AREA = 8
PRM_ROD_AREA = 9
PRM_SUPPLY_PRESSURE = 10
PRM_RETURN_PRESSURE = 11
PRM_CAP_VOLUME = 12
PRM_ROD_VOLUME = 13
PRM_BULK_MODULUS = 14
PRM_LEAKAGE = 15
PRM_FLOW_GAIN = 16
PRM_STROKE_MIN = 17
PRM_STROKE_MAX = 18
PRM_STOP_STIFFNESS = 19
PRM_STOP_DAMPING = 20
PRM_MIN_PRESSURE = 21
PRM_SPRING_STIFFNESS = 22
PRM_SPRING_DAMPING = 23
PRM_SPEED = 24
PRM_ACTIVE = 25                 # 1.0 electro-hydraulic actuators, 0.0 passive spring-damper
PRM_ROAD_X0 = 26
PRM_ROAD_DX = 27
PRM_FORCE_OFFSET = 28           # 1.0 ideal: the passive force plus currents[i] read as a force offset [N]
PRM_RATED_CURRENT = 29          # the valve's rated current: the spool's travel limit, in amperes [A]
PRM_SPOOL_ORDER = 30            # 0 static valve (the paper's), 1 first-order spool, 2 second-order spool
PRM_SPOOL_TAU = 31              # first-order spool time constant [s]
PRM_SPOOL_OMEGA = 32            # second-order spool natural frequency [rad/s]
PRM_SPOOL_ZETA = 33             # second-order spool damping ratio [-]
PRM_FRICTION_COULOMB = 34       # [N]
PRM_FRICTION_SMOOTHING = 35     # [m/s]
PRM_FRICTION_VISCOUS = 36       # [N s/m]
PRM_GAS_SPRING = 37             # 1.0 passive corner is hydro-pneumatic (gas spring + bleed + orifice)
PRM_GAS_STATIC_FORCE = 38       # p0 A: the gas spring's force at rest [N]
PRM_GAS_VOLUME = 39             # V0: gas volume at rest [m^3]
PRM_GAS_AREA = 40               # strut area A [m^2]
PRM_GAS_INDEX = 41              # polytropic index n [-]
PRM_BLEED_DAMPING = 42          # linear bleed damping [N s/m]
PRM_ORIFICE_COEFFICIENT = 43    # quadratic orifice damping [N s^2/m^2]
PRM_COUNT = 44

# --- Rows of the per-corner geometry array -------------------------------------------------------
GEO_X = 0          # x_i [m] forward of the CG
GEO_Y = 1          # y_i [m] left of the centre line
GEO_ROAD_OFFSET = 2  # x_i - x_front [m]: where the wheel is on the road at t = 0
GEO_TRACK = 3      # 0 left track, 1 right track
GEO_COUNT = 4

# --- Rows of the per-corner auxiliary output -----------------------------------------------------
AUX_SUSPENSION_DEVIATION = 0   # dF_i [N]
AUX_ACTUATOR_FORCE = 1         # P1 A1 - P2 A2, or the passive spring-damper force, total [N]
AUX_END_STOP_FORCE = 2         # [N], + pushes the body up
AUX_TIRE_FORCE = 3             # total, >= 0 [N]
AUX_ROAD_HEIGHT = 4            # q_i [m]
AUX_ROAD_RATE = 5              # q_i' [m/s]
AUX_STROKE = 6                 # dz_i [m]
AUX_STROKE_RATE = 7            # dz_i' [m/s]
AUX_VALVE_OPENING = 8          # the spool position as the current that sets the flow [A]
AUX_SUPPLY_FLOW = 9            # flow drawn from the supply line, >= 0 [m^3/s]
AUX_VALVE_POWER = 10           # power throttled across the two metering edges, >= 0 [W]
AUX_FRICTION_FORCE = 11        # cylinder friction on the body, up positive [N]
AUX_COUNT = 12

# --- State layout: body block, then one block of length n (corners) per corner variable -----------
ST_HEAVE = 0
ST_PITCH = 1
ST_ROLL = 2
ST_HEAVE_RATE = 3
ST_PITCH_RATE = 4
ST_ROLL_RATE = 5
ST_BODY_COUNT = 6
BLOCK_WHEEL = 0        # z_u [m] from static equilibrium
BLOCK_WHEEL_RATE = 1   # z_u' [m/s]
BLOCK_CAP_PRESSURE = 2   # P1 [Pa]
BLOCK_ROD_PRESSURE = 3   # P2 [Pa]
BLOCK_SPOOL = 4          # spool position as an equivalent current [A] (0 with the static valve)
BLOCK_SPOOL_RATE = 5     # its rate [A/s] (second-order spool only)
BLOCK_COUNT = 6


@njit(cache=True, inline="always", error_model="numpy")
def _block(block: int, n: int) -> int:
    """Offset of the corner block ``block`` in the state vector of a vehicle with ``n`` corners."""
    return ST_BODY_COUNT + block * n


@dataclass(frozen=True)
class StateLayout:
    """Slices of the state vector for a vehicle with ``corners`` corners (for readers of the state)."""

    corners: int

    @property
    def size(self) -> int:
        return ST_BODY_COUNT + BLOCK_COUNT * self.corners

    def block(self, block: int) -> slice:
        start = ST_BODY_COUNT + block * self.corners
        return slice(start, start + self.corners)

    @property
    def wheel(self) -> slice:
        return self.block(BLOCK_WHEEL)

    @property
    def wheel_rate(self) -> slice:
        return self.block(BLOCK_WHEEL_RATE)

    @property
    def cap_pressure(self) -> slice:
        return self.block(BLOCK_CAP_PRESSURE)

    @property
    def rod_pressure(self) -> slice:
        return self.block(BLOCK_ROD_PRESSURE)

    @property
    def spool(self) -> slice:
        return self.block(BLOCK_SPOOL)

    @property
    def spool_rate(self) -> slice:
        return self.block(BLOCK_SPOOL_RATE)


@njit(cache=True, inline="always", error_model="numpy")
def _road_input(t, road_x, track, tables, ramps, x0, dx, speed):
    """Height and height rate of one track at road position ``road_x`` and time ``t``."""
    points = tables.shape[2]
    inv_dx = 1.0 / dx
    u = (road_x - x0) * inv_dx
    i = int(math.floor(u))
    inside = True
    if i < 0:
        i, frac, inside = 0, 0.0, False
    elif i > points - 2:
        i, frac, inside = points - 2, 1.0, False
    else:
        frac = u - i
    height = 0.0
    rate = 0.0
    for layer in range(tables.shape[0]):
        h0 = tables[layer, track, i]
        h1 = tables[layer, track, i + 1]
        h = h0 + frac * (h1 - h0)
        slope = (h1 - h0) * inv_dx if inside else 0.0
        start = ramps[layer, 0]
        duration = ramps[layer, 1]
        if duration <= 0.0:
            weight = 1.0 if t >= start else 0.0
            weight_rate = 0.0
        else:
            tau = min(max((t - start) / duration, 0.0), 1.0)
            weight = tau * tau * (3.0 - 2.0 * tau)
            weight_rate = 6.0 * tau * (1.0 - tau) / duration
        height += weight * h
        rate += weight * speed * slope + weight_rate * h
    return height, rate


@njit(cache=True, inline="always", error_model="numpy")
def _smooth_sign(r):
    """tanh(r), the friction's smoothed sign, at about a third of the cost of numba's math.tanh (~7 against
    ~18 ns a call). One runs per corner per RK4 stage: math.tanh was a quarter of a realistic run's CPU.

    Near rest (|r| < 0.01) the odd Taylor series to r^7, whose remainder is below 1e-19 there; from
    |r| = 19.1 on exactly +-1, as tanh itself is in double precision; between, (1 - e) / (1 + e) with
    e = exp(-2 |r|), within 2.3e-16 of tanh. The same model, then, not a cheaper shape: a softer one (such
    as r / sqrt(1 + r^2)) changes how the standing truck behaves at small amplitude (docs/journal/2026-12.md)."""
    a = abs(r)
    if a < 0.01:
        r2 = r * r
        return r * (1.0 - r2 * (1.0 / 3.0 - r2 * (2.0 / 15.0 - r2 * (17.0 / 315.0))))
    if a >= 19.1:
        return 1.0 if r > 0.0 else -1.0
    e = math.exp(-2.0 * a)
    t = (1.0 - e) / (1.0 + e)
    return t if r > 0.0 else -t


@njit(cache=True, inline="always", error_model="numpy")
def _road_inputs(t, geo, tables, ramps, x0, dx, speed, q, q_rate):
    """Road height and height rate under every wheel at time ``t`` into ``q``, ``q_rate`` (they depend on
    ``t`` and the corner only, not on the state: RK4's two mid-point stages share one evaluation)."""
    for i in range(geo.shape[1]):
        q[i], q_rate[i] = _road_input(t, speed * t + geo[GEO_ROAD_OFFSET, i], int(geo[GEO_TRACK, i]),
                                      tables, ramps, x0, dx, speed)


@njit(cache=True, error_model="numpy")
def _rates(t, state, currents, prm, geo, tables, ramps, out, aux):
    """Time derivative of the state (eqs. 1-3) into ``out``; per-corner forces into ``aux``."""
    n = geo.shape[1]
    q = np.empty(n)
    q_rate = np.empty(n)
    _road_inputs(t, geo, tables, ramps, prm[PRM_ROAD_X0], prm[PRM_ROAD_DX], prm[PRM_SPEED], q, q_rate)
    _rates_at(state, currents, prm, geo, q, q_rate, out, aux, True)


@njit(cache=True, inline="always", error_model="numpy")
def _rates_at(state, currents, prm, geo, road, road_rate, out, aux, with_aux):
    """:func:`_rates` with the road inputs under the wheels given (``road``, ``road_rate``, per corner);
    ``with_aux`` false skips the auxiliary outputs (RK4's stages need only the derivative). Inlined where
    it is called: the flag is a constant there, and a stage is not a call whose nine array arguments are
    reference-counted (atomic operations) on entry and exit, which cost the kernel a third of its time."""
    n = geo.shape[1]
    heave = state[ST_HEAVE]
    pitch = state[ST_PITCH]
    roll = state[ST_ROLL]
    heave_rate = state[ST_HEAVE_RATE]
    pitch_rate = state[ST_PITCH_RATE]
    roll_rate = state[ST_ROLL_RATE]
    wheel0 = _block(BLOCK_WHEEL, n)
    wheel_rate0 = _block(BLOCK_WHEEL_RATE, n)
    cap0 = _block(BLOCK_CAP_PRESSURE, n)
    rod0 = _block(BLOCK_ROD_PRESSURE, n)
    spool0 = _block(BLOCK_SPOOL, n)
    spool_rate0 = _block(BLOCK_SPOOL_RATE, n)
    active = prm[PRM_ACTIVE] > 0.5
    offsets = prm[PRM_FORCE_OFFSET] > 0.5
    spool_order = int(prm[PRM_SPOOL_ORDER])
    rated = prm[PRM_RATED_CURRENT]
    friction_c = prm[PRM_FRICTION_COULOMB]
    friction_vs = prm[PRM_FRICTION_SMOOTHING]
    friction_b = prm[PRM_FRICTION_VISCOUS]
    gas = prm[PRM_GAS_SPRING] > 0.5
    a1 = prm[PRM_CAP_AREA]
    a2 = prm[PRM_ROD_AREA]
    ps = prm[PRM_SUPPLY_PRESSURE]
    pr = prm[PRM_RETURN_PRESSURE]
    pmin = prm[PRM_MIN_PRESSURE]
    # Parameters read once into locals: the output arrays could alias prm, so LLVM would reload them.
    flow_gain = prm[PRM_FLOW_GAIN]
    bulk = prm[PRM_BULK_MODULUS]
    v01 = prm[PRM_CAP_VOLUME]
    v02 = prm[PRM_ROD_VOLUME]
    leakage = prm[PRM_LEAKAGE]
    stroke_min = prm[PRM_STROKE_MIN]
    stroke_max = prm[PRM_STROKE_MAX]
    stop_k = prm[PRM_STOP_STIFFNESS]
    stop_b = prm[PRM_STOP_DAMPING]
    static_force = prm[PRM_CORNER_STATIC_FORCE]
    tire_static = prm[PRM_TIRE_STATIC_FORCE]
    tire_k = prm[PRM_TIRE_STIFFNESS]
    tire_b = prm[PRM_TIRE_DAMPING]
    spring_k = prm[PRM_SPRING_STIFFNESS]
    spring_b = prm[PRM_SPRING_DAMPING]
    inv_unsprung = 1.0 / prm[PRM_UNSPRUNG_MASS]
    force_sum = 0.0
    pitch_moment = 0.0
    roll_moment = 0.0
    for i in range(n):
        x_i = geo[GEO_X, i]
        y_i = geo[GEO_Y, i]
        wheel = state[wheel0 + i]
        wheel_rate = state[wheel_rate0 + i]
        stroke = heave + x_i * pitch + y_i * roll - wheel
        stroke_rate = heave_rate + x_i * pitch_rate + y_i * roll_rate - wheel_rate
        # End stops: a stiff spring-damper beyond the stroke limits that pushes but never pulls.
        stop = 0.0
        over = stroke - stroke_max
        under = stroke_min - stroke
        if over > 0.0:
            stop = min(0.0, -stop_k * over - stop_b * stroke_rate)
        elif under > 0.0:
            stop = max(0.0, stop_k * under - stop_b * stroke_rate)
        # Cylinder friction (seals, guide band): smoothed Coulomb plus viscous, against the stroke rate; it
        # acts on the body but not on the chamber pressures, so no corner measures it.
        friction = 0.0
        if friction_c > 0.0 or friction_b > 0.0:
            friction = -friction_c * _smooth_sign(stroke_rate / friction_vs) - friction_b * stroke_rate
        out[spool0 + i] = 0.0
        out[spool_rate0 + i] = 0.0
        supply_flow = 0.0
        valve_power = 0.0
        u = 0.0
        if active:
            p1 = state[cap0 + i]
            p2 = state[rod0 + i]
            force = p1 * a1 - p2 * a2                     # F_u = P1 A1 - P2 A2
            if spool_order == 0:
                u = currents[i]                           # the paper's static valve: x_v = k_v u
            else:
                # The spool (as an equivalent current) follows the held command with its own dynamics and
                # stops at its travel limit, the rated opening: no rate that would push it further.
                u = state[spool0 + i]
                if spool_order == 1:
                    du = (currents[i] - u) / prm[PRM_SPOOL_TAU]
                    ddu = 0.0
                else:
                    omega = prm[PRM_SPOOL_OMEGA]
                    du = state[spool_rate0 + i]
                    ddu = omega * omega * (currents[i] - u) - 2.0 * prm[PRM_SPOOL_ZETA] * omega * du
                if (u >= rated and du > 0.0) or (u <= -rated and du < 0.0):
                    du = 0.0
                    if (u >= rated and ddu > 0.0) or (u <= -rated and ddu < 0.0):
                        ddu = 0.0
                out[spool0 + i] = du
                out[spool_rate0 + i] = ddu
            # eq. (3): critically-centred valve, xv = kv u lumped into the flow gain.
            if u >= 0.0:
                q1 = flow_gain * u * math.sqrt(max(ps - p1, 0.0))
                q2 = flow_gain * u * math.sqrt(max(p2 - pr, 0.0))
                supply_flow = q1
                valve_power = q1 * (ps - p1) + q2 * (p2 - pr)
            else:
                q1 = flow_gain * u * math.sqrt(max(p1 - pr, 0.0))
                q2 = flow_gain * u * math.sqrt(max(ps - p2, 0.0))
                supply_flow = -q2
                valve_power = -q1 * (p1 - pr) - q2 * (ps - p2)
            leak = leakage * (p1 - p2)
            # eq. (2); the volumes are kept positive even deep in an end stop.
            v1 = max(v01 + a1 * stroke, 1e-3 * v01)
            v2 = max(v02 - a2 * stroke, 1e-3 * v02)
            dp1 = bulk / v1 * (q1 - a1 * stroke_rate - leak)
            dp2 = bulk / v2 * (-q2 + a2 * stroke_rate + leak)
            # Pressures cannot leave [min_pressure, Ps]: no rate that would cross a bound.
            if (p1 <= pmin and dp1 < 0.0) or (p1 >= ps and dp1 > 0.0):
                dp1 = 0.0
            if (p2 <= pmin and dp2 < 0.0) or (p2 >= ps and dp2 > 0.0):
                dp2 = 0.0
            out[cap0 + i] = dp1
            out[rod0 + i] = dp2
        elif gas:
            # Hydro-pneumatic strut: polytropic gas spring p0 A (V0 / (V0 + A dz))^n, whose slope at rest is
            # k_si, plus a linear bleed and a quadratic orifice (docs/physics.md).
            area = prm[PRM_GAS_AREA]
            volume0 = prm[PRM_GAS_VOLUME]
            volume = max(volume0 + area * stroke, 1e-3 * volume0)
            force = (prm[PRM_GAS_STATIC_FORCE] * (volume0 / volume) ** prm[PRM_GAS_INDEX]
                     - prm[PRM_BLEED_DAMPING] * stroke_rate
                     - prm[PRM_ORIFICE_COEFFICIENT] * stroke_rate * abs(stroke_rate))
            out[cap0 + i] = 0.0
            out[rod0 + i] = 0.0
        else:
            force = static_force - spring_k * stroke - spring_b * stroke_rate
            if offsets:
                force += currents[i]                      # ideal: the held force-integral offset [N]
            out[cap0 + i] = 0.0
            out[rod0 + i] = 0.0
        deviation = force + friction + stop - static_force   # dF_i = F_ui - m_si g (eq. 1)
        q = road[i]
        q_rate = road_rate[i]
        # Tire: a spring-damper in contact only while its spring is compressed, and never pulling:
        # zero force once the wheel leaves the road (no damper force before touch-down either).
        tire_spring = tire_static + tire_k * (q - wheel)
        tire = max(tire_spring + tire_b * (q_rate - wheel_rate), 0.0) if tire_spring > 0.0 else 0.0
        out[wheel0 + i] = wheel_rate
        out[wheel_rate0 + i] = (tire - tire_static - deviation) * inv_unsprung
        force_sum += deviation
        pitch_moment += x_i * deviation
        roll_moment += y_i * deviation
        if with_aux:
            aux[AUX_SUSPENSION_DEVIATION, i] = deviation
            aux[AUX_ACTUATOR_FORCE, i] = force
            aux[AUX_END_STOP_FORCE, i] = stop
            aux[AUX_TIRE_FORCE, i] = tire
            aux[AUX_ROAD_HEIGHT, i] = q
            aux[AUX_ROAD_RATE, i] = q_rate
            aux[AUX_STROKE, i] = stroke
            aux[AUX_STROKE_RATE, i] = stroke_rate
            aux[AUX_VALVE_OPENING, i] = u
            aux[AUX_SUPPLY_FLOW, i] = supply_flow
            aux[AUX_VALVE_POWER, i] = valve_power
            aux[AUX_FRICTION_FORCE, i] = friction
    out[ST_HEAVE] = heave_rate
    out[ST_PITCH] = pitch_rate
    out[ST_ROLL] = roll_rate
    out[ST_HEAVE_RATE] = force_sum / prm[PRM_BODY_MASS]          # eq. (1), heave
    out[ST_PITCH_RATE] = pitch_moment / prm[PRM_PITCH_INERTIA]   # eq. (1), pitch
    out[ST_ROLL_RATE] = roll_moment / prm[PRM_ROLL_INERTIA]      # eq. (1), roll


@njit(cache=True, inline="always", error_model="numpy")
def _clamp_pressures(state, prm, n):
    cap0 = _block(BLOCK_CAP_PRESSURE, n)
    lo = prm[PRM_MIN_PRESSURE]
    hi = prm[PRM_SUPPLY_PRESSURE]
    for j in range(cap0, cap0 + 2 * n):
        state[j] = min(max(state[j], lo), hi)
    if prm[PRM_SPOOL_ORDER] > 0.5:
        # The spool stops at its travel limit (+/- the rated opening), and a spool at a stop is at rest.
        spool0 = _block(BLOCK_SPOOL, n)
        spool_rate0 = _block(BLOCK_SPOOL_RATE, n)
        rated = prm[PRM_RATED_CURRENT]
        for i in range(n):
            u = state[spool0 + i]
            if u > rated or u < -rated:
                state[spool0 + i] = rated if u > 0.0 else -rated
                state[spool_rate0 + i] = 0.0


WORK_ROWS = 11   # the kernel's scratch rows: k1..k4, the trial state, the road under the wheels at 3 times


@njit(cache=True, error_model="numpy")
def _advance(state, commanded, rated, currents, prm, geo, tables, ramps, t0, h, substeps, end_rates, aux):
    """One control period: saturate ``commanded`` into ``currents`` (zero in passive mode, unsaturated
    force offsets [N] in ideal mode), then
    ``substeps`` RK4 steps of size ``h`` from ``t0`` holding them (ZOH), in place; finally the rates
    and auxiliaries at the new state. Returns False, touching nothing, if a command is not finite."""
    return _advance_with(state, commanded, rated, currents, prm, geo, tables, ramps, t0, h, substeps, end_rates,
                         aux, np.empty((WORK_ROWS, state.size)))


@njit(cache=True, error_model="numpy")
def _advance_with(state, commanded, rated, currents, prm, geo, tables, ramps, t0, h, substeps, end_rates, aux,
                  work):
    """:func:`_advance` with its scratch arrays given (``work``: WORK_ROWS rows of at least state.size), so
    a caller that steps many periods allocates them once.

    The same floating-point operations in the same order as one :func:`_rates` call per RK4 stage, less
    what does not reach the state: the stages skip the auxiliary outputs (only the final evaluation at
    the new state writes ``aux``), and the road under the wheels, a function of time alone, is evaluated
    once per distinct time (below)."""
    n = geo.shape[1]
    for i in range(n):
        if not math.isfinite(commanded[i]):
            return False
    active = prm[PRM_ACTIVE] > 0.5
    offsets = prm[PRM_FORCE_OFFSET] > 0.5
    for i in range(n):
        if offsets:
            currents[i] = commanded[i]
        else:
            currents[i] = min(max(commanded[i], -rated), rated) if active else 0.0
    size = state.size
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    trial = work[4]
    # The road under the wheels at a sub-step's start, middle and end. It depends on time only, so the two
    # mid-point stages share one evaluation, and a sub-step's end is the next one's start whenever the two
    # times are the same float.
    q_start, r_start, q_mid, r_mid, q_end, r_end = work[5], work[6], work[7], work[8], work[9], work[10]
    x0 = prm[PRM_ROAD_X0]
    dx = prm[PRM_ROAD_DX]
    speed = prm[PRM_SPEED]
    t_end = t0
    for step in range(substeps):
        t = t0 + step * h
        if step > 0 and t == t_end:
            for i in range(n):
                q_start[i] = q_end[i]
                r_start[i] = r_end[i]
        else:
            _road_inputs(t, geo, tables, ramps, x0, dx, speed, q_start, r_start)
        _road_inputs(t + 0.5 * h, geo, tables, ramps, x0, dx, speed, q_mid, r_mid)
        t_end = t + h
        _road_inputs(t_end, geo, tables, ramps, x0, dx, speed, q_end, r_end)
        # The four stages through one inlined evaluation (one copy of it to compile, not four).
        for stage in range(4):
            if stage == 0:
                src, road, road_rate, k = state, q_start, r_start, k1
            elif stage == 1:
                src, road, road_rate, k = trial, q_mid, r_mid, k2
            elif stage == 2:
                src, road, road_rate, k = trial, q_mid, r_mid, k3
            else:
                src, road, road_rate, k = trial, q_end, r_end, k4
            _rates_at(src, currents, prm, geo, road, road_rate, k, aux, False)
            if stage < 3:
                weight = h if stage == 2 else 0.5 * h   # trial = state + (h/2) k1, + (h/2) k2, + h k3
                for j in range(size):
                    trial[j] = state[j] + weight * k[j]
        for j in range(size):
            state[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        if active:
            _clamp_pressures(state, prm, n)
    t = t0 + substeps * h
    if t != t_end:
        _road_inputs(t, geo, tables, ramps, x0, dx, speed, q_end, r_end)
    _rates_at(state, currents, prm, geo, q_end, r_end, end_rates, aux, True)
    return True


# --- The per-step signal row: every logged signal and the sensor readings of step k, in one vector ---
# Scalars first, then one block of n (corners) per array signal. ``log_row``, ``corner_measurements``,
# ``sensor_lists`` and the recorder's fast path all read the same vector, so the numbers an engine logs
# and the numbers the controllers see cannot drift apart between the in-process and ROS engines.
LOG_SCALARS = ("time_s", "heave_m", "pitch_rad", "roll_rad", "body_accel_m_s2", "pitch_accel_rad_s2",
               "roll_accel_rad_s2")
LOG_ARRAYS = ("actuator_force_n", "end_stop_force_n", "tire_force_n", "stroke_m", "cap_pressure_pa",
              "rod_pressure_pa", "road_m", "wheel_m", "valve_opening_a", "supply_flow_m3_s", "valve_power_w",
              "friction_force_n")
SENSOR_ONLY_ARRAYS = ("stroke_rate_m_s",)   # in the row (the stroke sensor's rate output), not logged
ROW_ARRAY_INDEX = {name: i for i, name in enumerate(LOG_ARRAYS + SENSOR_ONLY_ARRAYS)}


def row_layout(corners: int) -> tuple[tuple[str, int, int], ...]:
    """(key, offset, width) of every logged signal in the row vector; width 0 marks a scalar."""
    layout = [(key, i, 0) for i, key in enumerate(LOG_SCALARS)]
    start = len(LOG_SCALARS)
    layout += [(key, start + j * corners, corners) for j, key in enumerate(LOG_ARRAYS)]
    return tuple(layout)


@njit(cache=True, error_model="numpy")
def _fill_row(row, time_s, state, rates, aux, n, active, passive_cap_offset, passive_area_sum, pressure_total):
    """Write step k's signal row (layout: LOG_SCALARS, LOG_ARRAYS, SENSOR_ONLY_ARRAYS) into ``row``."""
    row[0] = time_s
    row[1] = state[ST_HEAVE]
    row[2] = state[ST_PITCH]
    row[3] = state[ST_ROLL]
    row[4] = rates[ST_HEAVE_RATE]
    row[5] = rates[ST_PITCH_RATE]
    row[6] = rates[ST_ROLL_RATE]
    base = 7
    cap0 = _block(BLOCK_CAP_PRESSURE, n)
    rod0 = _block(BLOCK_ROD_PRESSURE, n)
    wheel0 = _block(BLOCK_WHEEL, n)
    for i in range(n):
        force = aux[AUX_ACTUATOR_FORCE, i]
        row[base + i] = force
        row[base + n + i] = aux[AUX_END_STOP_FORCE, i]
        row[base + 2 * n + i] = aux[AUX_TIRE_FORCE, i]
        row[base + 3 * n + i] = aux[AUX_STROKE, i]
        if active:
            p1 = state[cap0 + i]
            p2 = state[rod0 + i]
        else:
            # Passive: the pressures a null-balanced actuator would show for the spring-damper's force,
            # so P1 A1 - P2 A2 reads the suspension force as on the prototype (docs/physics.md).
            p1 = (force + passive_cap_offset) / passive_area_sum
            p2 = pressure_total - p1
        row[base + 4 * n + i] = p1
        row[base + 5 * n + i] = p2
        row[base + 6 * n + i] = aux[AUX_ROAD_HEIGHT, i]
        row[base + 7 * n + i] = state[wheel0 + i]
        row[base + 8 * n + i] = aux[AUX_VALVE_OPENING, i]
        row[base + 9 * n + i] = aux[AUX_SUPPLY_FLOW, i]
        row[base + 10 * n + i] = aux[AUX_VALVE_POWER, i]
        row[base + 11 * n + i] = aux[AUX_FRICTION_FORCE, i]
        row[base + 12 * n + i] = aux[AUX_STROKE_RATE, i]


SPOOL_ORDERS = {"none": 0, "first_order": 1, "second_order": 2}


def hydropneumatic_strut(config: ProjectConfig) -> dict[str, float]:
    """The hydro-pneumatic HPS strut of ``config.passive`` (model ``hydropneumatic``), sized from Table 1.

    The gas carries the corner's static load at rest, p0 = m_s g / A, and its polytropic spring
    F = p0 A (V0 / (V0 + A dz))^n has the slope n p0 A^2 / V0 there; equating that to Table 1's k_s gives
    V0 = n p0 A^2 / k_s. The damping b_s is split between a linear bleed b_s (1 - f) and a quadratic orifice
    c v|v| with c = f b_s / v_ref, so that both together give b_s v_ref at the reference speed v_ref.
    """
    passive = config.passive
    force = config.vehicle.corner_static_force_n
    area = passive.strut_area_m2
    p0 = force / area
    volume = passive.polytropic_index * p0 * area * area / passive.spring_stiffness_n_m
    share = passive.orifice_fraction
    return {"static_force_n": force, "static_gas_pressure_pa": p0, "gas_volume_m3": volume, "area_m2": area,
            "polytropic_index": passive.polytropic_index,
            "bleed_damping_n_s_m": passive.damping_n_s_m * (1.0 - share),
            "orifice_coefficient_n_s2_m2": passive.damping_n_s_m * share / passive.orifice_reference_speed_m_s}


def static_pressures(actuator: ActuatorParams, force_n: float) -> tuple[float, float]:
    """Chamber pressures (P1, P2) holding ``force_n`` with the valve at null (docs/paper.md §2).

    A critically-centred, symmetric valve at rest passes equal flow through both metering edges, so
    sqrt(Ps - P1) = sqrt(P2 - Pr), i.e. P1 + P2 = Ps + Pr; with P1 A1 - P2 A2 = F this gives
    P1 = (F + (Ps + Pr) A2) / (A1 + A2). Raises ValueError if that leaves [min_pressure, Ps].
    """
    a1, a2 = actuator.cap_area_m2, actuator.rod_area_m2
    total = actuator.supply_pressure_pa + actuator.return_pressure_pa
    p1 = (force_n + total * a2) / (a1 + a2)
    p2 = total - p1
    lo, hi = actuator.min_pressure_pa, actuator.supply_pressure_pa
    if not (lo <= p1 <= hi and lo <= p2 <= hi):
        raise ValueError(f"static force {force_n} N needs P1 = {p1:.4g} Pa, P2 = {p2:.4g} Pa, outside "
                         f"[{lo}, {hi}] Pa")
    return p1, p2


class Plant:
    """The truck on a scenario's road, stepped one control period at a time.

    ``suspension`` is ``"active"`` (electro-hydraulic actuators driven by valve currents),
    ``"passive"`` (the HPS spring-damper; ``advance`` ignores the currents) or ``"ideal"`` (the
    impedance the DCC emulates: the spring-damper k_eff, b_eff of
    :func:`vehicle_dcc.control.ideal.emulated_impedance` instead of the HPS's, and ``advance`` takes
    per-corner force offsets [N] in place of currents; see vehicle_dcc.sim.engine.run_ideal).
    """

    def __init__(self, config: ProjectConfig, scenario: Scenario, *, suspension: str):
        if suspension not in SUSPENSIONS:
            raise ValueError(f"suspension = {suspension!r}: must be one of {', '.join(SUSPENSIONS)}")
        self.config = config
        self.scenario = scenario
        self.suspension = suspension
        vehicle, actuator = config.vehicle, config.actuator
        self.geometry = vehicle.geometry
        n = self.geometry.count
        self.corners = n
        self.layout = StateLayout(n)
        self.control_period_s = config.simulation.control_period_s
        self.substeps = config.simulation.substeps
        self.total_steps = int(round(scenario.duration_s / self.control_period_s))
        x_front = float(self.geometry.x_m[0])
        road_offset = self.geometry.x_m - x_front
        margin = 2.0
        self.road = Road(scenario.road, x_start_m=float(road_offset.min()) - margin,
                         x_end_m=scenario.speed_m_s * scenario.duration_s + margin)
        tables, ramps, x0, dx = self.road.kernel_tables()
        self._tables = np.ascontiguousarray(tables, dtype=np.float64)
        self._ramps = np.ascontiguousarray(ramps, dtype=np.float64)
        geo = np.zeros((GEO_COUNT, n))
        geo[GEO_X] = self.geometry.x_m
        geo[GEO_Y] = self.geometry.y_m
        geo[GEO_ROAD_OFFSET] = road_offset
        geo[GEO_TRACK] = [0.0 if cid.startswith("l") else 1.0 for cid in self.geometry.ids]
        self._geo = geo
        static_force = vehicle.corner_static_force_n
        prm = np.zeros(PRM_COUNT)
        prm[PRM_BODY_MASS] = vehicle.body_mass_kg
        prm[PRM_PITCH_INERTIA] = vehicle.pitch_inertia_kg_m2
        prm[PRM_ROLL_INERTIA] = vehicle.roll_inertia_kg_m2
        prm[PRM_UNSPRUNG_MASS] = vehicle.unsprung_mass_kg
        prm[PRM_TIRE_STIFFNESS] = vehicle.tire_stiffness_n_m
        prm[PRM_TIRE_DAMPING] = vehicle.tire_damping_n_s_m
        prm[PRM_CORNER_STATIC_FORCE] = static_force
        prm[PRM_TIRE_STATIC_FORCE] = (vehicle.corner_static_mass_kg + vehicle.unsprung_mass_kg) * vehicle.gravity_m_s2
        prm[PRM_CAP_AREA] = actuator.cap_area_m2
        prm[PRM_ROD_AREA] = actuator.rod_area_m2
        prm[PRM_SUPPLY_PRESSURE] = actuator.supply_pressure_pa
        prm[PRM_RETURN_PRESSURE] = actuator.return_pressure_pa
        prm[PRM_CAP_VOLUME] = actuator.cap_volume_m3
        prm[PRM_ROD_VOLUME] = actuator.rod_volume_m3
        # The true hardware's deviation from the nominal values (config.tolerances): only the plant reads it.
        tolerances = config.tolerances
        prm[PRM_BULK_MODULUS] = actuator.bulk_modulus_pa * tolerances.bulk_modulus_factor
        prm[PRM_LEAKAGE] = actuator.leakage_m3_s_pa
        prm[PRM_FLOW_GAIN] = actuator.flow_gain_m3_s_a_sqrt_pa * tolerances.flow_gain_factor
        prm[PRM_STROKE_MIN] = actuator.stroke_min_m
        prm[PRM_STROKE_MAX] = actuator.stroke_max_m
        prm[PRM_STOP_STIFFNESS] = actuator.end_stop_stiffness_n_m
        prm[PRM_STOP_DAMPING] = actuator.end_stop_damping_n_s_m
        prm[PRM_MIN_PRESSURE] = actuator.min_pressure_pa
        if suspension == "ideal":
            from ..control.ideal import emulated_impedance  # noqa: PLC0415

            spring_k, spring_b, _ = emulated_impedance(config)
        else:
            spring_k, spring_b = config.passive.spring_stiffness_n_m, config.passive.damping_n_s_m
        prm[PRM_SPRING_STIFFNESS] = spring_k
        prm[PRM_SPRING_DAMPING] = spring_b
        prm[PRM_SPEED] = scenario.speed_m_s
        prm[PRM_ACTIVE] = 1.0 if suspension == "active" else 0.0
        prm[PRM_FORCE_OFFSET] = 1.0 if suspension == "ideal" else 0.0
        prm[PRM_ROAD_X0] = x0
        prm[PRM_ROAD_DX] = dx
        prm[PRM_RATED_CURRENT] = actuator.rated_current_a
        prm[PRM_SPOOL_ORDER] = SPOOL_ORDERS[actuator.spool_model]
        prm[PRM_SPOOL_TAU] = actuator.spool_time_constant_s
        prm[PRM_SPOOL_OMEGA] = 2.0 * math.pi * actuator.spool_natural_frequency_hz
        prm[PRM_SPOOL_ZETA] = actuator.spool_damping_ratio
        if suspension != "ideal":   # the ideal corner is the impedance itself: no cylinder, no seals
            prm[PRM_FRICTION_COULOMB] = actuator.friction_coulomb_n
            prm[PRM_FRICTION_VISCOUS] = actuator.friction_viscous_n_s_m
        prm[PRM_FRICTION_SMOOTHING] = actuator.friction_smoothing_m_s
        if suspension == "passive" and config.passive.model == "hydropneumatic":
            gas = hydropneumatic_strut(config)
            prm[PRM_GAS_SPRING] = 1.0
            prm[PRM_GAS_STATIC_FORCE] = gas["static_force_n"]
            prm[PRM_GAS_VOLUME] = gas["gas_volume_m3"]
            prm[PRM_GAS_AREA] = gas["area_m2"]
            prm[PRM_GAS_INDEX] = gas["polytropic_index"]
            prm[PRM_BLEED_DAMPING] = gas["bleed_damping_n_s_m"]
            prm[PRM_ORIFICE_COEFFICIENT] = gas["orifice_coefficient_n_s2_m2"]
        self._prm = prm
        self.static_cap_pressure_pa, self.static_rod_pressure_pa = static_pressures(actuator, static_force)
        self.state = np.zeros(self.layout.size)
        self.state[self.layout.cap_pressure] = self.static_cap_pressure_pa
        self.state[self.layout.rod_pressure] = self.static_rod_pressure_pa
        self.rated_current_a = actuator.rated_current_a
        self.currents_a = np.zeros(n)          # last applied (saturated) currents
        delay = config.simulation.command_delay_samples
        # simulation.command_delay_samples: a ring of the commands not yet applied, the oldest at the head
        self._delay_ring = np.zeros((delay, n)) if delay else None
        self._delay_head = 0
        self.step = 0
        self._aux = np.zeros((AUX_COUNT, n))
        self._rates_buf = np.zeros(self.layout.size)
        self._aux_step = -1
        self.row_layout = row_layout(n)
        self._log_width = len(LOG_SCALARS) + len(LOG_ARRAYS) * n
        self._row = np.zeros(self._log_width + len(SENSOR_ONLY_ARRAYS) * n)
        self._row_step = -1
        self._row_list: list[float] = []
        self._sensor_step = -1
        self._sensor_lists: tuple[list[float], list[float], list[float], list[float]] = ([], [], [], [])
        pressure_total = actuator.supply_pressure_pa + actuator.return_pressure_pa
        self._passive_pressure = (pressure_total * actuator.rod_area_m2, actuator.cap_area_m2 + actuator.rod_area_m2,
                                  pressure_total)
        # Load (or compile) the numba kernels now, not inside an engine's timed step loop: one period on
        # scratch copies, which leaves this plant's state untouched.
        self._work = np.zeros((WORK_ROWS, self.layout.size))
        _advance_with(self.state.copy(), np.zeros(n), self.rated_current_a, np.zeros(n), self._prm, self._geo,
                      self._tables, self._ramps, 0.0, self.integration_step_s, 1, np.zeros(self.layout.size),
                      np.zeros((AUX_COUNT, n)), self._work)
        self._signal_row()
        self._aux_step = self._row_step = -1   # evaluate afresh on first use (a caller may set the state)
        self.sensors = SensorModel(config, n)
        self.sensors.draw(0)
        base = len(LOG_SCALARS)
        self._sensor_offsets = tuple(base + ROW_ARRAY_INDEX[name] * n for name in
                                     ("cap_pressure_pa", "rod_pressure_pa", "stroke_m", "stroke_rate_m_s"))
        self._samples = np.zeros((4, n))
        self._imu = np.zeros(IMU_VALUES)
        # Load (or compile) the sensor kernels now too, into the scratch outputs (the samples are read afresh).
        self.sensors.corner_samples_array(self._row, *self._sensor_offsets, self._samples)
        imu_values(0.0, 0.0, 0.0, 0.0, 0.0, np.zeros(2), self.sensors.draws, n, self.sensors.params_vector, self._imu)

    # --- time ---------------------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return self.step * self.control_period_s

    @property
    def finished(self) -> bool:
        return self.step >= self.total_steps

    @property
    def integration_step_s(self) -> float:
        return self.control_period_s / self.substeps

    # --- stepping -----------------------------------------------------------------------------------
    def advance(self, currents_a: np.ndarray) -> None:
        """Hold ``currents_a`` [A] (canonical corner order) over one control period; step k -> k+1.

        Currents saturate at +/- the rated current. In passive mode the currents are ignored; in ideal
        mode they are the corners' force offsets [N], applied unsaturated.
        Non-finite currents are a caller bug (controllers must hold a safe output) and raise.
        """
        currents = np.asarray(currents_a, dtype=np.float64)
        if currents.shape != (self.corners,):
            raise ValueError(f"currents_a has shape {currents.shape}: expected ({self.corners},), one per corner")
        if self._delay_ring is not None:
            # simulation.command_delay_samples: this command reaches the valves that many periods later.
            head = self._delay_head
            delayed = self._delay_ring[head].copy()
            self._delay_ring[head] = currents
            self._delay_head = (head + 1) % self._delay_ring.shape[0]
            currents = delayed
        ok = _advance_with(self.state, currents, self.rated_current_a, self.currents_a, self._prm, self._geo,
                           self._tables, self._ramps, self.time_s, self.integration_step_s, self.substeps,
                           self._rates_buf, self._aux, self._work)
        if not ok:
            bad = [cid for cid, c in zip(self.geometry.ids, currents) if not math.isfinite(c)]
            raise ValueError(f"currents_a is not finite at corner(s) {', '.join(bad)}")
        self.step += 1
        self._aux_step = self.step
        self.sensors.draw(self.step)

    # --- for a compiled step loop (vehicle_dcc.sim.compiled_loop) ----------------------------------------
    def compiled_arguments(self) -> dict:
        """What a compiled loop needs to step this plant itself, with exactly :meth:`advance`'s operations:
        the kernel's arrays and constants, the delay ring, the signal row and the sensor model's arrays
        (all used in place). Step k's rates and auxiliaries are evaluated first, as :meth:`log_vector` does."""
        self._evaluate()
        offset, area_sum, total = self._passive_pressure
        ring = self._delay_ring if self._delay_ring is not None else np.zeros((0, self.corners))
        return {"state": self.state, "applied": self.currents_a, "prm": self._prm, "geo": self._geo,
                "tables": self._tables, "ramps": self._ramps, "period": self.control_period_s,
                "h": self.integration_step_s, "substeps": self.substeps, "rates": self._rates_buf, "aux": self._aux,
                "work": self._work,
                "rated": self.rated_current_a, "delay_ring": ring, "delay_head": self._delay_head,
                "active": self.suspension == "active", "passive_offset": offset, "passive_area_sum": area_sum,
                "pressure_total": total, "row": self._row, "log_width": self._log_width,
                "sensor_offsets": self._sensor_offsets}

    def commit_compiled_steps(self, steps: int, delay_head: int) -> None:
        """Bookkeeping after a compiled loop advanced this plant by ``steps`` periods in place."""
        if steps == 0:
            return
        self.step += steps
        self._delay_head = delay_head
        self._aux_step = self.step
        self._row_step = -1
        self._sensor_step = -1

    def _evaluate(self) -> tuple[np.ndarray, np.ndarray]:
        """State rates and per-corner auxiliaries at step k (cached per step)."""
        if self._aux_step != self.step:
            _rates(self.time_s, self.state, self.currents_a, self._prm, self._geo, self._tables, self._ramps,
                   self._rates_buf, self._aux)
            self._aux_step = self.step
        return self._rates_buf, self._aux

    def rates(self) -> np.ndarray:
        """A copy of the state derivative at step k with the last applied currents."""
        self._aux_step = -1
        return self._evaluate()[0].copy()

    # --- signals ------------------------------------------------------------------------------------
    def _signal_row(self) -> np.ndarray:
        """Step k's signal row (cached per step; see LOG_SCALARS / LOG_ARRAYS / SENSOR_ONLY_ARRAYS)."""
        if self._row_step != self.step or self._aux_step != self.step:
            rates, aux = self._evaluate()
            offset, area_sum, total = self._passive_pressure
            _fill_row(self._row, self.time_s, self.state, rates, aux, self.corners, self.suspension == "active",
                      offset, area_sum, total)
            self._row_list = self._row.tolist()
            self._row_step = self.step
        return self._row

    def _array_list(self, name: str) -> list[float]:
        self._signal_row()
        start = len(LOG_SCALARS) + ROW_ARRAY_INDEX[name] * self.corners
        return self._row_list[start:start + self.corners]

    def sensor_lists(self) -> tuple[list[float], list[float], list[float], list[float]]:
        """What the corners' sensors read at step k as four lists in canonical corner order:
        (cap pressure [Pa], rod pressure [Pa], stroke [m], stroke rate [m/s]). The values of
        :meth:`corner_measurements`, without building objects (the in-process engine's fast path).
        They are what the sensors read (config.sensors: noise, ADC, no rate output), not the true values
        the record keeps."""
        self._signal_row()
        if self._sensor_step == self.step:
            return self._sensor_lists
        n = self.corners
        self.sensors.corner_samples_array(self._row, *self._sensor_offsets, self._samples)
        cap, rod, stroke, rate = self._samples.tolist()
        self._sensor_lists = (cap, rod, stroke, rate)
        self._sensor_step = self.step
        return self._sensor_lists

    def corner_measurements(self) -> list[CornerMeasurement]:
        """What each corner's pressure and stroke sensors read at step k (canonical order)."""
        step = self.step
        return [CornerMeasurement(step=step, cap_pressure_pa=cap, rod_pressure_pa=rod, stroke_m=stroke,
                                  stroke_rate_m_s=rate)
                for cap, rod, stroke, rate in zip(*self.sensor_lists())]

    def imu_sample(self) -> ImuSample:
        """The body IMU at the CG (REP 103 body axes), at step k.

        Orientation from pitch (nose-up) and roll (left-up) via quaternion_from_pitch_roll. Angular
        velocity is the body rate of the rotation R = R_y(-pitch) R_x(roll):
        (roll', -pitch' cos(roll), pitch' sin(roll)). Linear acceleration excludes gravity: the CG's
        world acceleration (0, 0, Z'') rotated into body axes.
        """
        rates, _ = self._evaluate()
        state, out = self.state, self._imu
        # config.sensors: the attitude filter's drifting pitch/roll error and the white rate and acceleration
        # noise (vehicle_dcc.model.sensors, compiled); the true motion stays in the record.
        imu_values(state[ST_PITCH], state[ST_ROLL], state[ST_PITCH_RATE], state[ST_ROLL_RATE], rates[ST_HEAVE_RATE],
                   self.sensors.attitude_error_rad, self.sensors.draws, self.corners, self.sensors.params_vector, out)
        values = out.tolist()
        return ImuSample(step=self.step, orientation_xyzw=tuple(values[0:4]),
                         angular_velocity_rad_s=tuple(values[4:7]), linear_acceleration_m_s2=tuple(values[7:10]))

    def log_vector(self) -> np.ndarray:
        """The logged signals of step k as one vector laid out by ``row_layout`` (a view: copy to keep)."""
        return self._signal_row()[:self._log_width]

    def log_row(self) -> dict[str, float | np.ndarray]:
        """Signals at step k for the metrics (SI; arrays in canonical corner order)."""
        row = self._signal_row()
        values = self._row_list
        return {key: (values[offset] if width == 0 else row[offset:offset + width].copy())
                for key, offset, width in self.row_layout}

    def equilibrium_residual(self) -> float:
        """Largest |state rate| at the current state with zero current, scaled to comparable units.

        At construction on flat road this is the static-equilibrium check: body and wheel
        accelerations [m/s^2, rad/s^2] and pressure rates divided by the supply pressure [1/s].
        """
        saved = self.currents_a
        self.currents_a = np.zeros(self.corners)
        rates = self.rates()
        self.currents_a = saved
        self._aux_step = -1
        scaled = rates.copy()
        scaled[self.layout.cap_pressure] /= self.config.actuator.supply_pressure_pa
        scaled[self.layout.rod_pressure] /= self.config.actuator.supply_pressure_pa
        return float(np.max(np.abs(scaled)))


__all__ = ["LOG_ARRAYS", "LOG_SCALARS", "Plant", "StateLayout", "SUSPENSIONS", "row_layout", "static_pressures"]
