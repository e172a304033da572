"""Validated parameters of the vehicle, actuators, passive suspension, controllers and simulation.

Everything numeric the project uses comes from here: frozen dataclasses checked on construction,
built by one loader (:func:`load_config`) from node-keyed ROS 2 parameter YAML files in
``config/``. The nodes and the in-process engine both call the same loader, so a parameter means
the same thing everywhere. All values are SI; field names carry their unit.

Parameter file layout (as ``--params-file`` expects)::

    /**:
      ros__parameters:
        vehicle: {...}       # each node declares the part its laws read (sim.batch.NODE_PARAMETERS)
        actuator: {...}
        passive: {...}
        simulation: {...}
        dcc: {...}           # impedance rule, observer, sliding-mode gains
        mpid: {...}

Node-name keys (``corner_controller:``, ``mpid_controller:`` ...) are accepted by the loader as
well and merged in file order; the orchestrator hands every node one resolved ``/**`` file, so a
node run by ``vehicle-dcc`` sees exactly what the in-process engine sees.

The defaults live here, once: config/vehicle_dcc.yaml lists every one with the same value (a test checks
it) and the other base files name only what differs. The nodes' own parameters (a corner's ``mode``, the
plant's ``timing`` ...) are specs of the same shape in :data:`NODE_LOCAL_PARAMETERS`. docs/parameters.md
is this schema rendered (test/kernel/test_parameters_doc.py).

Why one module: this is the project's one validating loader (one concept, one place). A parameter's
name, unit, bounds, description and the code that checks a file against them are read together
whenever a parameter is added or changed; the schema tables are most of the length, and the ROS
nodes' parameter descriptors are generated from the same tables (ros/nodes/common.py).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import yaml

from .corners import MAX_AXLES, MIN_AXLES, CornerGeometry
from .errors import ConfigError, VehicleDccError


def _param(default: Any, description: str, *, low: float | None = None, high: float | None = None,
           low_open: bool = False, choices: tuple[str, ...] | None = None, unit: str | None = None) -> Any:
    """A dataclass field carrying the parameter's description, numeric bounds or (strings) its choices.
    Its unit is the description's ``[...]`` unless ``unit`` is given (:func:`_unit_of`)."""
    meta = {"description": description, "low": low, "high": high, "low_open": low_open, "choices": choices,
            "unit": unit}
    if isinstance(default, (list, tuple)):
        return field(default=tuple(default), metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class VehicleParams:
    """Sprung body, unsprung masses and tires (paper Table 1; 3-axle defaults)."""

    axle_positions_m: tuple[float, ...] = _param(
        (1.8875, -1.0625, -2.7125),
        "x of each axle from the centre of gravity, front first [m]: (la, -lb, -(lb+lc)) for 3 axles")
    track_width_m: float = _param(2.125, "lateral distance between left and right wheels ld [m]", low=0.5, high=4.0)
    body_mass_kg: float = _param(33000.0, "sprung mass M [kg]", low=0.0, low_open=True)
    pitch_inertia_kg_m2: float = _param(78593.0, "pitch moment of inertia Iy [kg m^2]", low=0.0, low_open=True)
    roll_inertia_kg_m2: float = _param(26506.0, "roll moment of inertia Ix [kg m^2]", low=0.0, low_open=True)
    corner_static_mass_kg: float = _param(
        5500.0, "sprung mass carried by each corner at rest m_si [kg]; m_si*g is the force target", low=0.0,
        low_open=True)
    unsprung_mass_kg: float = _param(500.0, "unsprung mass per corner m_ui [kg]", low=0.0, low_open=True)
    tire_stiffness_n_m: float = _param(1.9e6, "vertical tire stiffness k_ti [N/m]", low=0.0, low_open=True)
    tire_damping_n_s_m: float = _param(15000.0, "vertical tire damping b_ti [N s/m]", low=0.0)
    gravity_m_s2: float = _param(10.0, "gravity g [m/s^2]; 10 makes m_si*g the paper's 55 000 N", low=1.0,
                                 high=20.0)

    def __post_init__(self) -> None:
        axles = len(self.axle_positions_m)
        if not MIN_AXLES <= axles <= MAX_AXLES:
            raise ConfigError(
                f"vehicle.axle_positions_m has {axles} entries: a vehicle has {MIN_AXLES} to {MAX_AXLES} axles")
        xs = list(self.axle_positions_m)
        if any(not math.isfinite(x) for x in xs):
            raise ConfigError(f"vehicle.axle_positions_m = {xs}: every position must be finite")
        if any(b >= a for a, b in zip(xs, xs[1:])):
            raise ConfigError(f"vehicle.axle_positions_m = {xs}: axles must be listed front to rear, strictly "
                              "decreasing")
        if not xs[0] > 0.0 > xs[-1]:
            raise ConfigError(f"vehicle.axle_positions_m = {xs}: the centre of gravity must lie between the "
                              "first and the last axle")

    @property
    def axles(self) -> int:
        return len(self.axle_positions_m)

    @property
    def geometry(self) -> CornerGeometry:
        return CornerGeometry.from_axles(self.axle_positions_m, self.track_width_m)

    @property
    def corner_static_force_n(self) -> float:
        """m_si * g: the static load each corner carries and the DCC's force target."""
        return self.corner_static_mass_kg * self.gravity_m_s2


SPOOL_MODELS = ("none", "first_order", "second_order")
PASSIVE_MODELS = ("linear", "hydropneumatic")


@dataclass(frozen=True)
class ActuatorParams:
    """Electro-hydraulic actuator and servo valve of one corner (paper eqs. 2-3, Table 1)."""

    cap_area_m2: float = _param(5.67e-3, "piston (cap-side) area A1 [m^2]", low=0.0, low_open=True)
    rod_area_m2: float = _param(1.25e-3, "annulus (rod-side) area A2 [m^2]", low=0.0, low_open=True)
    supply_pressure_pa: float = _param(2.5e7, "supply pressure Ps [Pa]", low=0.0, low_open=True)
    return_pressure_pa: float = _param(0.0, "return (tank) pressure Pr [Pa]", low=0.0)
    cap_volume_m3: float = _param(1.1391e-3, "cap chamber volume at zero stroke V01 [m^3]", low=0.0, low_open=True)
    rod_volume_m3: float = _param(0.1239e-3, "rod chamber volume at zero stroke V02 [m^3]", low=0.0,
                                  low_open=True)
    bulk_modulus_pa: float = _param(2.0e8, "effective bulk modulus beta_e [Pa]", low=0.0, low_open=True)
    leakage_m3_s_pa: float = _param(4.5e-15, "internal leakage coefficient Ct [m^3/(s Pa)]", low=0.0)
    flow_gain_m3_s_a_sqrt_pa: float = _param(
        1.019e-4, "lumped valve flow gain kq*kv [m^3/(s A sqrt(Pa))]: Table 1's 1.019e-7 per mA",
        low=0.0, low_open=True)
    rated_current_a: float = _param(0.010, "valve rated current; commands saturate at +/- this [A]", low=0.0,
                                    low_open=True)
    stroke_min_m: float = _param(-0.18, "retraction end stop [m] (cylinder limit -V01/A1 = -0.201 m)")
    stroke_max_m: float = _param(0.09, "extension end stop [m] (cylinder limit V02/A2 = +0.099 m)")
    end_stop_stiffness_n_m: float = _param(5.0e7, "stiffness of the stroke end stops [N/m]", low=0.0,
                                           low_open=True)
    end_stop_damping_n_s_m: float = _param(2.0e5, "damping of the stroke end stops [N s/m]", low=0.0)
    min_pressure_pa: float = _param(1.0e5, "cavitation floor: chamber pressures never fall below [Pa]",
                                    low=0.0)
    # Servo-valve spool dynamics (docs/physics.md "Hardware imperfections"). The paper's valve is static
    # (x_v = k_v u); a real proportional or servo valve of this flow class lags its current by a few ms.
    spool_model: str = _param(
        "first_order", "servo-valve spool dynamics between the current and the flow: none (the paper's static "
        "valve) | first_order (time constant spool_time_constant_s) | second_order (spool_natural_frequency_hz, "
        "spool_damping_ratio)", choices=SPOOL_MODELS)
    spool_time_constant_s: float = _param(
        0.005, "first-order spool time constant tau_v [s] (3-8 ms: proportional / servo valves of this flow "
        "class)", low=0.0, high=0.1, low_open=True)
    spool_natural_frequency_hz: float = _param(
        60.0, "second-order spool natural frequency [Hz] (a servo valve's -90 deg frequency)", low=0.0,
        high=1000.0, low_open=True)
    spool_damping_ratio: float = _param(0.7, "second-order spool damping ratio [-]", low=0.0, high=5.0,
                                        low_open=True)
    # Cylinder friction (seals and guides), on the body and not seen by the pressure sensors.
    friction_coulomb_n: float = _param(
        500.0, "Coulomb friction of the cylinder, smoothed by tanh(v / friction_smoothing_m_s) [N] (85 mm "
        "bore, seals and guide band: a few hundred N; 0 = none)", low=0.0, high=1.0e5)
    friction_smoothing_m_s: float = _param(
        0.002, "stroke rate over which the Coulomb friction builds up (tanh) [m/s]", low=0.0, high=1.0,
        low_open=True)
    friction_viscous_n_s_m: float = _param(
        2000.0, "viscous friction of the cylinder [N s/m] (0 = none)", low=0.0, high=1.0e6)

    def __post_init__(self) -> None:
        if self.return_pressure_pa >= self.supply_pressure_pa:
            raise ConfigError(f"actuator.return_pressure_pa = {self.return_pressure_pa}: must be below "
                              f"supply_pressure_pa = {self.supply_pressure_pa}")
        lo_limit = -self.cap_volume_m3 / self.cap_area_m2
        hi_limit = self.rod_volume_m3 / self.rod_area_m2
        if not lo_limit < self.stroke_min_m < 0.0:
            raise ConfigError(f"actuator.stroke_min_m = {self.stroke_min_m}: must lie in ({lo_limit:.4f}, 0) m, "
                              f"inside the cylinder (-cap_volume_m3 / cap_area_m2 = -{self.cap_volume_m3} / "
                              f"{self.cap_area_m2})")
        if not 0.0 < self.stroke_max_m < hi_limit:
            raise ConfigError(f"actuator.stroke_max_m = {self.stroke_max_m}: must lie in (0, {hi_limit:.4f}) m, "
                              f"inside the cylinder (rod_volume_m3 / rod_area_m2 = {self.rod_volume_m3} / "
                              f"{self.rod_area_m2})")
        if self.min_pressure_pa >= self.supply_pressure_pa:
            raise ConfigError(f"actuator.min_pressure_pa = {self.min_pressure_pa}: must be below the supply "
                              "pressure")


@dataclass(frozen=True)
class PassiveParams:
    """The hydro-pneumatic reference suspension, linearised (Table 1 ks, bs)."""

    spring_stiffness_n_m: float = _param(1.5e5, "suspension stiffness k_si [N/m]", low=0.0, low_open=True)
    damping_n_s_m: float = _param(1.0e5, "suspension damping b_si [N s/m]", low=0.0)
    model: str = _param(
        "linear", "linear (Table 1's spring-damper k_si, b_si) | hydropneumatic (a polytropic gas spring whose "
        "slope at rest is k_si, and bleed + orifice damping equal to b_si at orifice_reference_speed_m_s)",
        choices=PASSIVE_MODELS)
    strut_area_m2: float = _param(5.67e-3, "hydropneumatic: strut piston area [m^2] (the actuator's A1)",
                                  low=0.0, low_open=True)
    polytropic_index: float = _param(1.3, "hydropneumatic: polytropic index n of the gas (1 isothermal, "
                                          "1.4 adiabatic nitrogen; 1.3 at ride frequencies) [-]",
                                     low=1.0, high=1.67)
    orifice_reference_speed_m_s: float = _param(
        0.1, "hydropneumatic: stroke rate at which bleed + orifice damping give b_si [m/s]", low=0.0,
        high=10.0, low_open=True)
    orifice_fraction: float = _param(
        0.5, "hydropneumatic: share of b_si carried by the quadratic orifice at the reference speed; the rest "
        "is the linear bleed [-]", low=0.0, high=1.0)


@dataclass(frozen=True)
class SimulationParams:
    """Time stepping shared by plant and controllers."""

    control_period_s: float = _param(0.004, "control period Ts [s] (the prototype's 4 ms)", low=1e-4, high=0.1)
    substeps: int = _param(10, "integration sub-steps per control period (fixed-step RK4; 10 = 0.4 ms, "
                                   "halving it changes the metrics < 0.05 %, docs/physics.md)", low=1, high=10000,
                        unit="-")

    command_delay_samples: int = _param(
        1, "extra control periods between a corner's command and its valve (0 = the prototype's timing: "
        "u[k] from sample k held over [k, k+1]; 1 = a servo module that answers one sample late)",
        low=0, high=40, unit="samples")   # 40: room for the margins' delay scan at 1 ms (docs/margins.md)

    @property
    def integration_step_s(self) -> float:
        return self.control_period_s / self.substeps


@dataclass(frozen=True)
class SensorParams:
    """What the plant's sensors add to the true signals (docs/physics.md "Hardware imperfections").

    Drawn in the plant, once per control step, from one seeded generator, so both engines (and the ROS
    lockstep graph) hand the corners and the M-PID node the very same noisy samples. The run record keeps
    the true values. Every noise 0, every ADC 0 bits and ``stroke_rate_output`` true is the ideal sensor.
    """

    seed: int = _param(1, "seed of the sensor-noise generator (one stream per run) [-]", low=0, high=2**31 - 1)
    pressure_noise_pa: float = _param(
        2.5e4, "white noise of each chamber pressure transducer, RMS [Pa] (0.1 % of a 25 MPa range)", low=0.0,
        high=1.0e6)
    pressure_adc_bits: int = _param(
        12, "ADC resolution of the pressure channels over [0, pressure_full_scale_pa] (12: an STM32-class ADC, "
        "6.1 kPa a count; 0 = not quantised) [bit]", low=0, high=24)
    pressure_full_scale_pa: float = _param(2.5e7, "pressure transducer range [Pa] (the supply pressure)",
                                           low=0.0, low_open=True)
    stroke_noise_m: float = _param(
        5.0e-5, "white noise of the stroke sensor, RMS [m] (LVDT / draw-wire class)", low=0.0, high=0.01)
    stroke_adc_bits: int = _param(
        12, "ADC resolution of the stroke over [actuator.stroke_min_m, stroke_max_m] (12 bits: 0.066 mm a "
        "count over 270 mm; 0 = not quantised) [bit]", low=0, high=24)
    stroke_rate_output: bool = _param(
        False, "true: the plant hands each corner its true stroke rate (a sensor with a rate output, the "
        "paper's simulation); false: it sends 0.0 in the rate field and every corner derives the rate from its "
        "own stroke samples, as a board does")
    imu_accel_noise_density: float = _param(
        5.9e-4, "IMU accelerometer white noise density [(m/s^2)/sqrt(Hz)] (60 ug/sqrt(Hz), MTi-300 class)",
        low=0.0, high=1.0)
    imu_gyro_noise_density: float = _param(
        1.75e-4, "IMU gyroscope white noise density [(rad/s)/sqrt(Hz)] (0.01 deg/s/sqrt(Hz), MTi-300 class)",
        low=0.0, high=1.0)
    imu_attitude_error_rad: float = _param(
        8.7e-4, "RMS of the IMU's pitch and roll error, a first-order Gauss-Markov drift [rad] (0.05 deg; an "
        "assumption for an aided attitude filter on a vibrating body)", low=0.0, high=0.1)
    imu_attitude_correlation_s: float = _param(
        1.0, "correlation time of the attitude drift [s]", low=0.0, high=1.0e4, low_open=True)

    @property
    def ideal(self) -> bool:
        """True when the sensors add nothing (the samples are the true signals)."""
        return (self.pressure_noise_pa == 0.0 and self.pressure_adc_bits == 0 and self.stroke_noise_m == 0.0
                and self.stroke_adc_bits == 0 and self.imu_accel_noise_density == 0.0
                and self.imu_gyro_noise_density == 0.0 and self.imu_attitude_error_rad == 0.0)


@dataclass(frozen=True)
class ToleranceParams:
    """How far the plant's true hardware is from the nominal values the controllers are built with.

    Read by the plant only: a corner keeps computing with the nominal actuator parameters, as a board
    programmed from a datasheet does. The margins (vehicle-dcc margins) and the parameter-spread campaign
    move these factors.
    """

    flow_gain_factor: float = _param(1.0, "true valve flow gain over actuator.flow_gain_m3_s_a_sqrt_pa [-]",
                                     low=0.0, high=100.0, low_open=True)
    bulk_modulus_factor: float = _param(1.0, "true effective bulk modulus over actuator.bulk_modulus_pa [-]",
                                        low=0.0, high=100.0, low_open=True)


@dataclass(frozen=True)
class DccParams:
    """Per-corner DCC: generalized impedance rule (eq. 4/20), FDO (eq. 10) and NFITSMC (eqs. 15-17).

    Defaults are the shipped file's (config/vehicle_dcc.yaml; test_params checks that every default here
    is the value that file gives); the paper's simulation set is config/paper_simulation.yaml. The
    impedance gains are read with force in N and stroke in mm (``impedance_stroke_unit_m`` = 1e-3); see docs/interpretation.md.
    """

    stiffness: float = _param(750.0, "impedance stiffness K_d [N per impedance stroke unit]", low=0.0)
    damping: float = _param(100.0, "impedance damping B_d [N s per impedance stroke unit]", low=0.0, low_open=True)
    force_gain: float = _param(5.0, "force-error gain K_f [-]", low=0.0)
    force_integral_gain: float = _param(1.0, "force-error integral gain K_I [1/s]", low=0.0)
    impedance_stroke_unit_m: float = _param(1.0e-3, "the stroke unit the impedance gains are written in [m]",
                                            low=0.0, low_open=True)
    force_target_n: float = _param(55000.0, "static force target m_si*g of each corner [N]", low=0.0,
                                   low_open=True)
    reference_filter_rad_s: float = _param(
        30.0, "bandwidth of the critically damped prefilter of the M-PID's stroke references, and of the DCC's "
        "x_d with the nfitsmc inner loop [rad/s]", low=0.0, low_open=True)
    force_filter_rad_s: float = _param(
        80.0, "first-order low-pass of the measured force before the impedance rule (DCC and the servo-mode "
        "base impedance); 0 = unfiltered [rad/s]", low=0.0, high=1.0e4)
    observer_lipschitz: float = _param(10.0, "FDO Lipschitz bound L of f'' [m/s^4]", low=0.0, low_open=True)
    observer_gains: tuple[float, ...] = _param((4.0, 8.0, 12.0), "FDO gains (lambda0, lambda1, lambda2)")
    smc_alpha1: float = _param(0.5, "NFITSMC exponent alpha1 in (0, 1); alpha2 = 2 alpha1/(1+alpha1)",
                               low=0.0, high=1.0, low_open=True)
    smc_sigma1: float = _param(9.0, "NFITSMC gain sigma1", low=0.0, low_open=True)
    smc_sigma2: float = _param(6.0, "NFITSMC gain sigma2", low=0.0, low_open=True)
    smc_k1: float = _param(2.5, "reaching-law gain k1 [1/s]", low=0.0)
    smc_k2: float = _param(1.6, "reaching-law gain k2 [m/s^2]", low=0.0)
    smc_b0: float = _param(300.0, "nominal input gain b0 [(m/s^2)/A] (not given by the paper)", low=0.0,
                           low_open=True)
    smc_boundary_layer: float = _param(0.01, "width phi of the sat(s/phi) that replaces sign(s) [m/s]",
                                       low=0.0, low_open=True)
    smc_linear_zone_m: float = _param(
        0.0, "|e| below which |e|^a1 sign(e) is replaced by its secant (bounded gain at 0); 0 = paper's law [m]",
        low=0.0, high=0.05)
    smc_linear_zone_m_s: float = _param(
        0.0, "|e'| below which |e'|^a2 sign(e') is replaced by its secant; 0 = paper's law [m/s]", low=0.0,
        high=1.0)
    stroke_margin_m: float = _param(0.01, "stroke set-points stay this far inside the actuator end stops [m]",
                                    low=0.0, high=0.05)

    def __post_init__(self) -> None:
        if len(self.observer_gains) != 3:
            raise ConfigError(f"dcc.observer_gains = {list(self.observer_gains)}: needs exactly 3 gains")
        if any(not (g > 0.0 and math.isfinite(g)) for g in self.observer_gains):
            raise ConfigError(f"dcc.observer_gains = {list(self.observer_gains)}: every gain must be positive")

    @property
    def smc_alpha2(self) -> float:
        return 2.0 * self.smc_alpha1 / (1.0 + self.smc_alpha1)


INNER_LOOPS = ("flow_linearized", "nfitsmc", "nfitsmc_velocity")


@dataclass(frozen=True)
class ServoParams:
    """The stroke servo (inner loop) every corner runs, in DCC and in servo (M-PID) mode alike.

    ``flow_linearized`` is the recommended loop (vehicle_dcc/control/servo.py); ``nfitsmc`` is the paper's
    NFITSMC + FDO on the acceleration-type model (eqs. 10, 15-17; its gains are the ``dcc.smc_*`` and
    ``dcc.observer_*`` parameters); ``nfitsmc_velocity`` is the same law reduced to the velocity-type
    model x1' = f + b0 u with the FDO on the stroke alone (docs/stroke-servo.md).
    In servo mode the corner also emulates a base impedance (the compliant M-PID reading): the central
    stroke reference offsets a spring-damper of ``compliance_stiffness_n_m`` and ``compliance_damping_n_s_m``
    on the corner's own force; damping 0 turns it off (a rigid position servo, the literal reading).
    """

    inner_loop: str = _param("flow_linearized", "stroke servo law: " + " | ".join(INNER_LOOPS),
                             choices=INNER_LOOPS)
    position_gain_1_s: float = _param(62.0, "position feedback K_p of the flow-linearised loop [1/s]", low=0.0)
    rate_feedback_gain: float = _param(0.1, "rate feedback K_r on x_d' - x' [-]", low=0.0, high=10.0)
    pressure_feedback_gain_a_n: float = _param(
        1.15e-7, "dynamic pressure feedback K_dpf: valve current per newton of high-passed load force [A/N]",
        low=0.0)
    pressure_feedback_corner_rad_s: float = _param(
        1.13, "corner of the first-order high-pass of the load force in the pressure feedback [rad/s]",
        low=0.0, low_open=True)
    flow_linearization_floor: float = _param(
        0.05, "floor of the flow-linearisation's sqrt argument, as a fraction of Ps*A1 [-]", low=0.0,
        high=1.0, low_open=True)
    compliance_stiffness_n_m: float = _param(
        1.5e5, "servo mode: base spring the central reference offsets (the HPS's k_si) [N/m]", low=0.0)
    compliance_damping_n_s_m: float = _param(
        1.0e5, "servo mode: base damper (the HPS's b_si); 0 = rigid position servo [N s/m]", low=0.0)


@dataclass(frozen=True)
class MpidParams:
    """Centralized attitude PI (M-PID baseline, paper §5.2); integral gains are per control sample."""

    kp_pitch: float = _param(0.2, "pitch proportional gain Kp_theta [-]", low=0.0)
    ki_pitch: float = _param(0.01, "pitch integral gain KI_theta per sample [-]", low=0.0)
    kp_roll: float = _param(0.15, "roll proportional gain Kp_phi [-]", low=0.0)
    ki_roll: float = _param(0.01, "roll integral gain KI_phi per sample [-]", low=0.0)
    reference_latency_steps: int = _param(
        1, "control periods between the IMU sample a stroke reference is computed from and the step the "
        "corners apply it (1 = the prototype's CAN bus: cycle k's references are applied in cycle k+1; "
        "0 = the same step, no bus); docs/controllers.md", low=0, high=10, unit="samples")


FORCE_LOOPS = ("stroke_servo", "velocity_compensated")


@dataclass(frozen=True)
class ForceLoopParams:
    """Which force loop each corner runs, and the velocity-compensated corner's gains (control/force_loop.py).

    ``stroke_servo``: the impedance rule -> stroke set-point -> stroke servo cascade (control/cascade.py).
    ``velocity_compensated``: F_d = m_s g - k x - b v_hat - r_I I realised by a first-order force loop of
    crossover w_f with a stroke-rate feed-forward alpha v_hat that cancels most of the oil column, so w_f
    is chosen apart from b (and apart from K_h / b ~ 400 rad/s, the cascade's crossover, which a 4 ms sample
    and a 3-5 ms spool cannot carry). Defaults: the study's 4 ms design (a starting point, not a tuning).
    """

    dcc_corner_loop: str = _param(
        "velocity_compensated", "DCC corners' force loop: stroke_servo (impedance rule + stroke servo) | "
        "velocity_compensated (control/force_loop.py)", choices=FORCE_LOOPS)
    servo_corner_loop: str = _param(
        "velocity_compensated", "M-PID (servo-mode) corners' loop: stroke_servo (the stroke servo on the central "
        "reference + base impedance) | velocity_compensated (the force loop realising servo.compliance_* "
        "offset by the central reference)", choices=FORCE_LOOPS)
    crossover_rad_s: float = _param(
        112.0, "DCC: force-loop crossover w_f [rad/s]; well below K_h / b so the spool lag and the sample "
        "leave it phase margin", low=0.0, high=1.0e4, low_open=True)
    rate_feedforward: float = _param(
        0.7, "DCC: stroke-rate feed-forward alpha [-]: the fraction of the oil column's reaction to the "
        "stroke rate cancelled; the rest, K_h (1 - alpha) / w_f, acts as extra damping", low=0.0, high=1.5)
    rate_filter_rad_s: float = _param(
        1000.0, "bandwidth of the first-order low-pass on the stroke's backward difference (the board's rate "
        "estimate v_hat; every corner loop's when sensors.stroke_rate_output is false); 0 = raw difference "
        "[rad/s]", low=0.0, high=1.0e5)
    force_filter_rad_s: float = _param(
        62.0, "first-order low-pass of the measured force in the force loop, keeping the ~22 Hz wheel/oil-"
        "column mode out of it; 0 = unfiltered [rad/s]", low=0.0, high=1.0e4)
    lead_time_s: float = _param(
        0.0, "lead (1 + s tau_L) / (1 + s tau_L / N) on the force error against the spool lag: tau_L [s]; "
        "0 = no lead. Off by default: the study's 8.2 ms, N 3.18 limit-cycled at ~30 Hz on the shipped plant "
        "(5 ms spool + 1 sample of command delay) with the study's 128 rad/s crossover, and at the shipped "
        "112 rad/s buys no comfort (docs/data/ablation.json)", low=0.0, high=1.0)
    lead_ratio: float = _param(
        3.18, "lead ratio N (zero-to-pole distance; the high-frequency gain) [-]; used when lead_time_s > 0",
        low=1.0, high=100.0)
    stiffness_n_m: float = _param(
        2.25e5, "DCC: stiffness k of the impedance the loop realises [N/m]", low=0.0, high=1.0e8)
    damping_n_s_m: float = _param(
        1.77e4, "DCC: damping b of the realised impedance, on v_hat [N s/m] (the loop adds "
        "K_h (1 - alpha) / w_f to it)", low=0.0, high=1.0e8)
    integral_rate_1_s: float = _param(
        0.101806, "DCC: force-integral rate r_I [1/s]: the realised impedance is (k + b s) s / (s + r_I), so each "
        "corner returns to its static load m_s g (the cascade's K_I / K_f); 0 = none", low=0.0, high=100.0)
    servo_crossover_rad_s: float = _param(
        40.0, "M-PID corners: force-loop crossover w_f [rad/s] (their impedance servo.compliance_*, a 5x "
        "stiffer damper than the DCC's, wants a lower one)", low=0.0, high=1.0e4, low_open=True)
    servo_rate_feedforward: float = _param(
        0.96, "M-PID corners: stroke-rate feed-forward alpha [-]", low=0.0, high=1.5)
    notch_frequency_rad_s: float = _param(
        0.0, "notch on the measured force the loop feeds back, against the ~23-26 Hz wheel/oil-column mode: "
        "its frequency [rad/s]; 0 = off", low=0.0, high=1.0e4)
    notch_damping: float = _param(
        0.242991, "the notch's pole damping ratio (its width; its zeros sit on the unit circle) [-]", low=0.0,
        high=10.0, low_open=True)
    valve_gain_adaptation_s: float = _param(
        0.3, "time constant of the corner's on-line estimate of its valve's flow gain over the datasheet's "
        "(control/force_loop.ValveGainEstimator); the command is divided by the estimate; 0 = off, the "
        "datasheet gain is used [s]", low=0.0, high=100.0)
    adaptation_band_rad_s: tuple[float, ...] = _param(
        (2.0, 30.0), "band [low, high] in which the flow balance x' + F'/K_h = g K_v u_v is fitted [rad/s]")
    adaptation_forgetting_s: float = _param(
        1.0, "memory of the estimate's correlation sums [s]", low=0.0, high=100.0, low_open=True)
    adaptation_excitation_m: float = _param(
        1.5e-4, "the estimate moves only while the band-passed commanded displacement's r.m.s. exceeds this "
        "(below it the fit reads sensor noise) [m]", low=0.0)
    adaptation_gain_bounds: tuple[float, ...] = _param(
        (0.5, 3.0), "bounds [low, high] of the flow-gain estimate over the datasheet's [-]")
    adaptation_model_delay_samples: int = _param(
        1, "command delay the estimate's valve model assumes (the board's own, not the plant's) [samples]",
        low=0, high=10)

    def __post_init__(self) -> None:
        # (the estimate, control/force_loop.ValveGainEstimator, asks the same of them when it is built)
        band, bounds = list(self.adaptation_band_rad_s), list(self.adaptation_gain_bounds)
        for name, pair in (("adaptation_band_rad_s", band), ("adaptation_gain_bounds", bounds)):
            if len(pair) != 2:
                raise ConfigError(f"force_loop.{name} = {pair}: needs [low, high]")
        if not (0.0 < band[0] < band[1] and math.isfinite(band[1])):
            raise ConfigError(f"force_loop.adaptation_band_rad_s = {band}: needs 0 < low < high")
        if not (0.0 < bounds[0] <= 1.0 <= bounds[1] and math.isfinite(bounds[1])):
            raise ConfigError(f"force_loop.adaptation_gain_bounds = {bounds}: needs 0 < low <= 1 <= high")


SHARED_SECTIONS: dict[str, type] = {
    "vehicle": VehicleParams,
    "actuator": ActuatorParams,
    "passive": PassiveParams,
    "simulation": SimulationParams,
    "sensors": SensorParams,
    "tolerances": ToleranceParams,
}
NODE_SECTIONS: dict[str, dict[str, type]] = {
    "corner_controller": {"dcc": DccParams, "servo": ServoParams, "force_loop": ForceLoopParams},
    "mpid_controller": {"mpid": MpidParams},
}
ALL_SECTIONS: dict[str, type] = {**SHARED_SECTIONS, "dcc": DccParams, "servo": ServoParams, "mpid": MpidParams,
                                "force_loop": ForceLoopParams}


@dataclass(frozen=True)
class ProjectConfig:
    """Every parameter section, validated, plus the cross-section checks."""

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    actuator: ActuatorParams = field(default_factory=ActuatorParams)
    passive: PassiveParams = field(default_factory=PassiveParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    tolerances: ToleranceParams = field(default_factory=ToleranceParams)
    dcc: DccParams = field(default_factory=DccParams)
    servo: ServoParams = field(default_factory=ServoParams)
    mpid: MpidParams = field(default_factory=MpidParams)
    force_loop: ForceLoopParams = field(default_factory=ForceLoopParams)

    def __post_init__(self) -> None:
        """The checks between sections (one error line each, naming both sides).

        * The DCC's force target within the factors :data:`FORCE_TARGET_BAND` of the corner's static force m_s g: a
          corner programmed for a somewhat other load is a study (a heavier truck, studies' uncalibrated
          mass axes); a factor beyond is a unit or a typo.
        * The actuator holds that force and the target: m_s g and the target below the largest force the
          cylinder makes, supply pressure on the cap side and return pressure on the rod side.
        * The stroke set-points' margin leaves the rest position inside the end stops.
        * The force notch and the flow-gain estimate's band below the control period's Nyquist frequency
          pi / Ts, where the velocity-compensated loop that runs them is used: a sampled filter tuned above it
          acts at an aliased frequency. (The loops' crossovers are not held to it: the gain-margin search
          scales them up on purpose, and the sampled law stays defined there.)
        """
        v, a, dcc, fl = self.vehicle, self.actuator, self.dcc, self.force_loop
        static = v.corner_static_force_n
        static_force = (f"vehicle.corner_static_mass_kg * vehicle.gravity_m_s2 = {v.corner_static_mass_kg:g} * "
                        f"{v.gravity_m_s2:g} = {static:g} N")
        low, high = FORCE_TARGET_BAND
        if not low * static <= dcc.force_target_n <= high * static:
            raise ConfigError(f"dcc.force_target_n = {dcc.force_target_n:g}: must lie within [{low:g}, {high:g}] "
                              f"times the corner's static force {static_force}")
        capacity = a.supply_pressure_pa * a.cap_area_m2 - a.return_pressure_pa * a.rod_area_m2
        capacity_text = (f"the actuator's largest force actuator.supply_pressure_pa * cap_area_m2 - "
                         f"return_pressure_pa * rod_area_m2 = {capacity:g} N")
        if not static < capacity:
            raise ConfigError(f"{static_force}: more than {capacity_text}")
        if not dcc.force_target_n < capacity:
            raise ConfigError(f"dcc.force_target_n = {dcc.force_target_n:g}: more than {capacity_text}")
        if not a.stroke_min_m + dcc.stroke_margin_m < 0.0 < a.stroke_max_m - dcc.stroke_margin_m:
            raise ConfigError(f"dcc.stroke_margin_m = {dcc.stroke_margin_m:g}: leaves no stroke set-point range around "
                              f"rest inside actuator.stroke_min_m = {a.stroke_min_m:g}, stroke_max_m = "
                              f"{a.stroke_max_m:g}")
        nyquist = math.pi / self.simulation.control_period_s
        vc = "velocity_compensated"
        runs = vc in (fl.dcc_corner_loop, fl.servo_corner_loop)
        used = [("notch_frequency_rad_s", fl.notch_frequency_rad_s, runs and fl.notch_frequency_rad_s > 0.0),
                ("adaptation_band_rad_s", fl.adaptation_band_rad_s[1], runs and fl.valve_gain_adaptation_s > 0.0)]
        for name, value, in_use in used:
            if in_use and not value < nyquist:
                shown = list(fl.adaptation_band_rad_s) if name == "adaptation_band_rad_s" else f"{value:g}"
                raise ConfigError(f"force_loop.{name} = {shown}: must be below the Nyquist frequency pi / "
                                  f"simulation.control_period_s = pi / {self.simulation.control_period_s:g} = "
                                  f"{nyquist:.4g} rad/s")

    @property
    def axles(self) -> int:
        return self.vehicle.axles

    def to_flat(self) -> dict[str, Any]:
        """Dotted ROS parameter names (``vehicle.body_mass_kg``) to values; tuples become lists."""
        flat: dict[str, Any] = {}
        for section in ALL_SECTIONS:
            for f in fields(getattr(self, section)):
                value = getattr(getattr(self, section), f.name)
                flat[f"{section}.{f.name}"] = list(value) if isinstance(value, tuple) else value
        return flat

    def to_nested(self) -> dict[str, dict[str, Any]]:
        nested: dict[str, dict[str, Any]] = {}
        for name, value in self.to_flat().items():
            section, key = name.split(".", 1)
            nested.setdefault(section, {})[key] = value
        return nested

    def replace(self, **sections: Mapping[str, Any]) -> "ProjectConfig":
        """A copy with some fields of some sections changed, validated like a loaded file."""
        nested = self.to_nested()
        for section, values in sections.items():
            if section not in ALL_SECTIONS:
                raise ConfigError(f"unknown parameter section {section!r} (known: {', '.join(ALL_SECTIONS)})")
            nested[section].update(values)
        return config_from_nested(nested, source="overrides")

    def at_control_period(self, period_s: float) -> "ProjectConfig":
        """This configuration with the corner loop at ``period_s`` and the plant's RK4 step kept at the shipped
        0.4 ms (``substeps`` = period / 0.4 ms, rounded, at least 1): the 2 and 1 ms corner loops of the
        benchmarks, docs/corner-results.md "A faster local loop"."""
        return self.replace(simulation={"control_period_s": period_s,
                                        "substeps": max(1, round(period_s / SHIPPED_INTEGRATION_STEP_S))})


SHIPPED_INTEGRATION_STEP_S = 0.0004   # 4 ms / 10 sub-steps (SimulationParams' defaults)
# How far the DCC's force target may be from the corner's static force m_s g, as factors (ProjectConfig).
FORCE_TARGET_BAND = (0.5, 2.0)


# What each node reads of the schema is what it declares as ROS parameters, so `ros2 param list` on a corner
# shows the corner's parameters and not the M-PID gains. It is derived, not listed: vehicle_dcc.sim.batch
# (NODE_PARAMETERS there) traces what each role's laws or plant read (:func:`traced_reads`) over every
# registered law and every choice that changes what they read, and adds what the node itself reads besides
# its law (below). The logger declares everything: it writes the run's whole parameter set into the bag's
# metadata, from which `report` and `replay` rebuild the configuration.
NODE_OWN_READS: dict[str, tuple[str, ...]] = {
    # which step's reference a servo answer applied: the CAN timing of the references (plant_sim.py,
    # corner_controller.py); the M-PID node turns the IMU's specific force back into acceleration
    "plant_sim": ("mpid.reference_latency_steps",),
    "corner_controller": ("mpid.reference_latency_steps",),
    "mpid_controller": ("vehicle.gravity_m_s2",),
}
LOGGER_READS_EVERYTHING = "imu_logger"


class _TracedSection:
    """A section that records every field read (a property's reads through its own field reads)."""

    def __init__(self, name: str, real: Any, reads: set[str]) -> None:
        object.__setattr__(self, "_name", name)
        object.__setattr__(self, "_real", real)
        object.__setattr__(self, "_reads", reads)
        object.__setattr__(self, "_fields", {f.name for f in fields(real)})

    def __getattr__(self, attr: str) -> Any:
        prop = getattr(type(self._real), attr, None)
        if isinstance(prop, property):
            return prop.fget(self)
        if attr in self._fields:
            self._reads.add(f"{self._name}.{attr}")
        elif callable(prop):  # a method sees the whole section
            self._reads.update(f"{self._name}.{f}" for f in self._fields)
        return getattr(self._real, attr)

    def __setattr__(self, attr: str, value: Any) -> None:
        raise AttributeError(f"{self._name} is frozen")


class TracedConfig:
    """A :class:`ProjectConfig` stand-in that records every ``section.field`` read through it into ``reads``.

    Properties (``vehicle.geometry``, ``config.axles``) are resolved to the fields they read. Anything else
    asked of the whole configuration (a method, ``to_flat()``) counts as reading every parameter: a law
    that hands its configuration on whole is taken to read it all."""

    def __init__(self, config: "ProjectConfig", reads: set[str]) -> None:
        object.__setattr__(self, "_real", config)
        object.__setattr__(self, "_reads", reads)

    def __getattr__(self, attr: str) -> Any:
        if attr in ALL_SECTIONS:
            return _TracedSection(attr, getattr(self._real, attr), self._reads)
        prop = getattr(type(self._real), attr, None)
        if isinstance(prop, property):
            return prop.fget(self)
        self._reads.update(parameter_specs())
        return getattr(self._real, attr)

    def __setattr__(self, attr: str, value: Any) -> None:
        raise AttributeError("the configuration is frozen")


def traced_reads(exercise: "Callable[[Any], None]", config: "ProjectConfig",
                 variants: "Sequence[Mapping[str, Mapping[str, Any]]]" = ()) -> frozenset[str]:
    """Every dotted parameter ``exercise(traced_config)`` reads: over ``config``, over each of ``variants``
    (``{"servo": {"compliance_damping_n_s_m": 0.0}}``: numeric switches a trace cannot guess), and over
    every other value of each choice or true/false parameter read, where that choice is first read
    (a variant that makes new choices matter is varied along those too, so a branch's own switches are
    covered without the product of all of them). An exercise that fails on the base configuration raises;
    one that a variant makes fail (a law refusing a combination) still contributes what it read."""
    specs = parameter_specs()
    reads: set[str] = set()
    seen: set[str] = set()

    def run(cfg: "ProjectConfig", *, required: bool) -> set[str]:
        here: set[str] = set()
        try:
            exercise(TracedConfig(cfg, here))
        except VehicleDccError:
            if required:
                raise
        reads.update(here)
        return here

    def others(cfg: "ProjectConfig", name: str) -> list["ProjectConfig"]:
        spec = specs[name]
        section, key = name.split(".", 1)
        current = getattr(getattr(cfg, section), key)
        values = [c for c in spec.choices if c != current] if spec.choices else \
            [not current] if spec.kind is bool else []
        return [cfg.replace(**{section: {key: v}}) for v in values]

    def switches(read: set[str]) -> set[str]:
        return {n for n in read if specs[n].choices or specs[n].kind is bool}

    def explore(cfg: "ProjectConfig", known: set[str], *, required: bool) -> None:
        fingerprint = repr(sorted(cfg.to_flat().items()))
        if fingerprint in seen:
            return
        seen.add(fingerprint)
        new = switches(run(cfg, required=required)) - known
        for name in sorted(new):
            for other in others(cfg, name):
                explore(other, known | new, required=False)

    explore(config, set(), required=True)
    for variant in variants:
        explore(config.replace(**variant), set(), required=False)
    return frozenset(reads)


def in_schema_order(names: "Iterable[str]") -> tuple[str, ...]:
    """Dotted names (or whole sections) as the schema orders them; a name outside the schema is an error."""
    wanted = set(names)
    specs = parameter_specs()
    unknown = sorted(n for n in wanted if n not in specs and n not in ALL_SECTIONS)
    if unknown:
        raise ConfigError(f"not in the parameter schema: {', '.join(unknown)}")
    return tuple(name for name in specs if name in wanted or name.split(".", 1)[0] in wanted)


# What a node may change while it runs (set_parameters), each applied between two control steps; every
# other project parameter is read-only. A DCC corner's impedance gains only scale terms of a first-order
# law whose state (x_d, the force integral) stays meaningful across the change. What is not here sizes a
# model, a filter or a period (changing it would need a restart of the law), or belongs to the plant,
# whose physics does not change while the truck drives.
RUNTIME_PARAMETERS: dict[str, tuple[str, ...]] = {
    "corner_controller": ("dcc.stiffness", "dcc.damping", "dcc.force_gain", "dcc.force_integral_gain"),
}


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter as a node declares it: name, default (whose type is the parameter's), description,
    unit, and the bounds (``low``/``high``, each closed unless ``low_open``/``high_open``) or the
    ``choices`` of a string. The project sections' specs come from their dataclass fields
    (:func:`parameter_specs`), the nodes' own from :data:`NODE_LOCAL_PARAMETERS`."""

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple[str, ...] | None = None
    unit: str = ""
    high_open: bool = False

    @property
    def kind(self) -> type:
        """bool, int, float, str or tuple (a list)."""
        return tuple if isinstance(self.default, (list, tuple)) else type(self.default)

    @property
    def item_kind(self) -> type | None:
        """A list's entry type (float for the project's lists of numbers), None for a scalar."""
        if self.kind is not tuple:
            return None
        return type(self.default[0]) if self.default else float

    def range_text(self) -> str:
        """The bounds as the description states them ('' when there are none)."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {self.high:g}")
        return ", ".join(parts)

    def check(self, value: Any, *, where: str = "") -> Any:
        """``value`` as this parameter holds it (an integer given for a number becomes that number, for a string
        its text; a tuple a list), or one ConfigError line naming parameter and value: the type, then the bounds
        or choices.
        ``where`` ("parameter of node corner_controller_l1") is added to a type error."""
        suffix = f" ({where})" if where else ""
        if self.kind is tuple:
            if not isinstance(value, (list, tuple)):
                raise ConfigError(f"{self.name} = {value!r}: expected a list of {_KIND_PLURALS[self.item_kind]}"
                                  f"{suffix}")
            return [self._scalar(item, self.item_kind, value, suffix) for item in value]
        value = self._scalar(value, self.kind, value, suffix)
        if self.choices and value not in self.choices:
            raise ConfigError(f"{self.name} = {value!r}: must be one of {', '.join(self.choices)}")
        if self.low is not None and not (value > self.low if self.low_open else value >= self.low):
            raise ConfigError(f"{self.name} = {value!r}: must be {'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None and not (value < self.high if self.high_open else value <= self.high):
            raise ConfigError(f"{self.name} = {value!r}: must be {'<' if self.high_open else '<='} {self.high:g}")
        return value

    def _scalar(self, value: Any, kind: type, whole: Any, suffix: str) -> Any:
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        if kind is str and isinstance(value, int) and not isinstance(value, bool):
            return str(value)  # `-p cpu_affinity:=1`: ROS reads the 1 as a number, the user meant its text
        if type(value) is not kind:
            what = _KIND_WORDS[kind] if whole is value else f"a list of {_KIND_PLURALS[kind]}"
            raise ConfigError(f"{self.name} = {whole!r}: expected {what}{suffix}")
        return value


_KIND_WORDS = {bool: "true or false", int: "a whole number", float: "a number", str: "a string"}
_KIND_PLURALS = {bool: "true or false values", int: "whole numbers", float: "numbers", str: "strings"}


def _unit_of(description: str) -> str:
    """The unit a project parameter's description states: its last ``[...]`` that is not a list's
    ``[low, high]`` ('' when it states none)."""
    units = [u for u in re.findall(r"(?:^|\s)\[([^\[\]]+)\]", description) if ", " not in u]
    return units[-1] if units else ""


def _local(name: str, default: Any, unit: str, description: str, **bounds: Any) -> ParameterSpec:
    return ParameterSpec(name, default, description, unit=unit, **bounds)


# The nodes' own parameters (not the project's sections): what each node role declares besides the schema
# sections it reads, with the same shape. Node processes declare them with
# ros.nodes.common.declare_node_parameters(node, key); a group (recorders/observers, the bus impairment, the
# real-time scheduling, the plant's fault holds) is declared by every role NODE_LOCAL_GROUPS gives it. A
# parameter whose valid values the node decides from the run (corner: the vehicle's corners; controller and
# mode: the architectures and laws registered, a user's among them) has no choices here: the node checks it.
NODE_LOCAL_PARAMETERS: dict[str, tuple[ParameterSpec, ...]] = {
    "plant_sim": (
        _local("scenario", "convex10", "", "built-in scenario name or path of a scenario YAML"),
        _local("controller", "hps", "", "architecture of the run: hps (passive, no controllers), dcc, mpid or a "
               "registered one (vehicle_dcc.architectures)"),
        _local("timing", "lockstep", "", "lockstep (deterministic) or realtime (wall clock)",
               choices=("lockstep", "realtime")),
        _local("step_timeout_s", 5.0, "s", "wall time to wait for a corner's answer before its fallback", low=0.0,
               low_open=True),
        _local("logger_timeout_s", 30.0, "s", "wall time a lagging logger may go without progress before the run "
               "goes on without it", low=0.0, low_open=True),
        _local("startup_timeout_s", 120.0, "s", "wall time to wait for every controller to answer step 0", low=0.0,
               low_open=True),
        _local("result_path", "", "", "write the run record to this path + .npz/.json"),
        _local("logger_attached", False, "", "wait for a recorder on every sensor topic before the first step"),
        _local("progress_subscribers", 0, "", "wait until /plant/progress has this many subscribers before the "
               "first step", low=0),
        _local("observers", 0, "", "readers outside the run (a traffic meter) every plant publisher waits for at "
               "start", low=0),
        _local("faults", [""], "", "sensor fault specs KIND:CORNER@TIME (nan, inf, stale, drop)"),
    ),
    "corner_controller": (
        _local("corner", "l1", "", "corner id this module controls (l1, r1, l2 ...); one of the vehicle's corners"),
        _local("mode", "dcc", "", "corner law (vehicle_dcc.control.registry): dcc (compliance control), servo "
               "(track central stroke references) or a registered one"),
        _local("reference_timeout_s", 2.0, "s", "wall time a servo-mode step waits for its stroke reference before "
               "holding the valve at null", low=0.0, low_open=True),
        _local("sensor_timeout_s", 0.5, "s", "wall time without any sensor sample (after the first) before the "
               "valve is commanded to null", low=0.0, low_open=True),
        _local("delay_at_s", -1.0, "s", "fault injection: hold back the answer to the first sample at or after "
               "this simulated time (negative: never)"),
        _local("delay_s", 0.0, "s", "fault injection: how long that answer is held back", low=0.0),
        _local("run_steps", 0, "", "steps of the run (0: unknown); silence after the last one is its end, not a "
               "fault", low=0),
        _local("late_reference", "wait", "", "servo mode: wait (a step waits for the reference due at it: "
               "lockstep, bit-identical) or hold (a step whose sensors are in before its due reference applies the "
               "newest reference it has, counted as late: real time)", choices=("wait", "hold")),
        _local("newest_sample_only", False, "", "real time: the sensor readers keep only the newest sample "
               "(KEEP_LAST 1), so a corner held up answers the step now sampled instead of each step it missed "
               "(false: every sample, lockstep)"),
        _local("stats_file", "", "", "write reference/guard/watchdog totals as JSON here on exit"),
    ),
    "mpid_controller": (
        _local("law", "mpid", "", "registered central law this node runs (vehicle_dcc.control.registry)"),
        _local("newest_sample_only", False, "", "real time: the IMU reader keeps only the newest sample "
               "(KEEP_LAST 1), so a node held up answers the step now sampled instead of each step it missed "
               "(false: every sample, lockstep)"),
        _local("delay_at_s", -1.0, "s", "fault injection: hold back the references answering the first IMU "
               "sample at or after this simulated time (negative: never)"),
        _local("delay_s", 0.0, "s", "fault injection: how long those references are held back", low=0.0),
    ),
    "imu_logger": (
        _local("output", "", "", "bag directory (or file.mcap) to record into (required)"),
        _local("scenario", "", "", "scenario of the run (built-in name or YAML path); its name and whole YAML go "
               "into the bag's metadata"),
        _local("controller", "", "", "controller of the run, stored in the bag's metadata"),
        _local("topic_regex", "", "", "record only topics whose full name matches (empty: defaults)"),
        _local("receive_time", "node", "", "what stamps a message's receive time (the bag's log time): 'node' (the "
               "node clock) or 'clock' (the simulated time of the newest recorded clock message, what use_sim_time "
               "gives, without its second /clock subscription)", choices=("node", "clock")),
        _local("stats_file", "", "", "write received/written counts per topic here on exit"),
        _local("max_bag_duration_s", 600.0, "s", "start the bag's next file after this many seconds of receive "
               "time (0: never); a bag directory only", low=0.0),
        _local("max_bag_size_bytes", 0, "B", "start the bag's next file once the open one reaches this size "
               "(0: no limit); a bag directory only", low=0),
    ),
    # The standalone traffic meter is not a parameter node: these are its command-line options
    # (--output, --window-start ...), built from this table (ros/nodes/traffic_meter.py).
    "traffic_meter": (
        _local("output", "", "", "JSON file of the counts, written on exit (required)"),
        _local("axles", 3, "", "axle count of the run's known topics", low=MIN_AXLES, high=MAX_AXLES),
        _local("ready_file", "", "", "created once the known topics are subscribed ('': none)"),
        _local("architecture", "dcc", "", "classification used for /bus_statistics",
               choices=("dcc", "centralized")),
        _local("window_start", 0.0, "s", "count only messages stamped at or after this simulated time"),
        _local("window_end", math.inf, "s", "count only messages stamped before this simulated time"),
        _local("statistics_period", 0.0, "s", "publish /bus_statistics this often (0: never)", low=0.0),
    ),
    # groups, declared by the roles of NODE_LOCAL_GROUPS
    "outside_readers": (
        _local("recorders", 0, "", "readers outside the control loop (the logger, a traffic meter) that must have "
               "matched this node's writers before its first answer", low=0),
        _local("observers", 0, "", "readers outside the run (a traffic meter) among the recorders: on SIGTERM this "
               "node waits for their acknowledgements before it leaves", low=0),
    ),
    "bus_impairment": (
        _local("bus_delay_cycles", 0, "cycles", "shared-bus delay of received control samples", low=0),
        _local("bus_jitter_cycles", 0, "cycles", "extra random delay of 0..N cycles", low=0),
        _local("bus_loss_probability", 0.0, "-", "probability that a shared-bus sample is lost", low=0.0,
               high=1.0, high_open=True),
        _local("bus_seed", 0, "", "seed of the impairment's random draws", low=0),
    ),
    "rt_scheduling": (
        _local("rt_priority", 0, "", "SCHED_FIFO priority applied to every thread once the graph is up (0: "
               "ordinary scheduling)", low=0, high=99),
        _local("cpu_affinity", "", "", "CPUs this process is pinned to once the graph is up, e.g. 0,1 or 1 ('': "
               "unchanged)"),
        _local("rt_report_file", "", "", "write the scheduling outcome as JSON here"),
    ),
    "rt_sending": (
        _local("rt_sending_priority", 0, "", "SCHED_FIFO priority of the main thread while it sends a real-time "
               "step's samples (0: rt_priority throughout; else above rt_priority)", low=0, high=99),
    ),
    "fault_holds": (
        _local("hold_at_steps", [-1], "", "lockstep: before the samples of each of these steps, hold until the "
               "orchestrator has carried out the run's process faults up to it; [-1]: none"),
        _local("corner_kills", [""], "", "lockstep: CORNER@STEP for each corner killed in the hold before STEP "
               "(one of hold_at_steps); the plant holds its valve at null from there"),
        _local("corner_restarts", [""], "", "lockstep: CORNER@STEP for each corner restarted in the hold before "
               "STEP; taken back into the lockstep in that hold"),
    ),
}
# Which groups of NODE_LOCAL_PARAMETERS each node role declares besides its own table (a corner declares the bus
# impairment in servo mode only, where it receives a shared-bus stream).
NODE_LOCAL_GROUPS: dict[str, tuple[str, ...]] = {
    "plant_sim": ("rt_scheduling", "rt_sending", "fault_holds"),
    "corner_controller": ("outside_readers", "rt_scheduling", "bus_impairment"),
    "mpid_controller": ("outside_readers", "rt_scheduling", "bus_impairment"),
    "imu_logger": (),
    "traffic_meter": (),
}


def node_local_specs(key: str, *, with_groups: bool = False) -> dict[str, ParameterSpec]:
    """The node-local parameters of role or group ``key`` by name (a role's groups too with ``with_groups``)."""
    if key not in NODE_LOCAL_PARAMETERS:
        raise ConfigError(f"node parameters {key!r}: no such role or group (known: {', '.join(NODE_LOCAL_PARAMETERS)})")
    keys = (key, *NODE_LOCAL_GROUPS.get(key, ())) if with_groups else (key,)
    return {spec.name: spec for k in keys for spec in NODE_LOCAL_PARAMETERS[k]}


def parameter_specs() -> dict[str, ParameterSpec]:
    """Every dotted parameter name with its default, description and bounds, in schema order."""
    specs = {}
    for section, cls in ALL_SECTIONS.items():
        for f in fields(cls):
            default = list(f.default) if isinstance(f.default, tuple) else f.default
            name = f"{section}.{f.name}"
            description = f.metadata.get("description", "")
            specs[name] = ParameterSpec(name, default, description, f.metadata.get("low"), f.metadata.get("high"),
                                        bool(f.metadata.get("low_open")), f.metadata.get("choices"),
                                        unit=_unit_of(description) if f.metadata.get("unit") is None
                                        else f.metadata["unit"])
    return specs


def config_for_node(values: Mapping[str, Any], *, source: str) -> ProjectConfig:
    """The configuration of a node that declares only some parameters: its ``values`` (dotted names)
    over the built-in file. What the node does not declare it does not read (sim.batch.NODE_PARAMETERS), so those
    built-in values only complete the dataclasses and their checks."""
    flat = load_config().to_flat()
    flat.update(values)
    return config_from_flat(flat, source=source)


def parameter_schema() -> dict[str, tuple[Any, str]]:
    """Every dotted parameter name with its default and description, for ROS parameter declaration."""
    schema = {}
    for section, cls in ALL_SECTIONS.items():
        for f in fields(cls):
            default = f.default
            schema[f"{section}.{f.name}"] = (list(default) if isinstance(default, tuple) else default,
                                             f.metadata.get("description", ""))
    return schema


def _coerce(cls: type, key: str, raw: Any, where: str) -> Any:
    f = next(f for f in fields(cls) if f.name == key)
    default = f.default
    name = f"{where}.{key}"
    if isinstance(default, tuple):
        if not isinstance(raw, (list, tuple)):
            raise ConfigError(f"{name} = {raw!r}: expected a list of numbers")
        values = []
        for item in raw:
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                raise ConfigError(f"{name} = {raw!r}: entry {item!r} is not a number")
            values.append(float(item))
        return tuple(values)
    if isinstance(default, bool):
        if not isinstance(raw, bool):
            raise ConfigError(f"{name} = {raw!r}: expected true or false")
        return raw
    if isinstance(default, str):
        choices = f.metadata.get("choices") or ()
        if not isinstance(raw, str) or (choices and raw not in choices):
            raise ConfigError(f"{name} = {raw!r}: expected one of {', '.join(choices)}")
        return raw
    if isinstance(default, int):
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise ConfigError(f"{name} = {raw!r}: expected a whole number")
        value: float = raw
    else:
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise ConfigError(f"{name} = {raw!r}: expected a number")
        value = float(raw)
    if not math.isfinite(value):
        raise ConfigError(f"{name} = {raw!r}: must be finite")
    low, high = f.metadata.get("low"), f.metadata.get("high")
    if low is not None and (value < low or (f.metadata.get("low_open") and value == low)):
        relation = ">" if f.metadata.get("low_open") else ">="
        raise ConfigError(f"{name} = {raw!r}: must be {relation} {low}")
    if high is not None and value > high:
        raise ConfigError(f"{name} = {raw!r}: must be <= {high}")
    return value


def build_section(cls: type, values: Mapping[str, Any], where: str) -> Any:
    """Validate one section's mapping into its dataclass; unknown keys are errors, not ignored."""
    if not isinstance(values, Mapping):
        raise ConfigError(f"{where}: expected a mapping of parameters, got {values!r}")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(f"{where}: unknown parameter(s) {', '.join(map(str, unknown))} "
                          f"(known: {', '.join(sorted(known))})")
    kwargs = {key: _coerce(cls, key, raw, where) for key, raw in values.items()}
    return cls(**kwargs)


def config_from_nested(nested: Mapping[str, Mapping[str, Any]], *, source: str = "parameters") -> ProjectConfig:
    unknown = sorted(set(nested) - set(ALL_SECTIONS))
    if unknown:
        raise ConfigError(f"{source}: unknown parameter section(s) {', '.join(map(str, unknown))} "
                          f"(known: {', '.join(ALL_SECTIONS)})")
    sections = {name: build_section(cls, nested.get(name, {}), name) for name, cls in ALL_SECTIONS.items()}
    return ProjectConfig(**sections)


def config_from_flat(flat: Mapping[str, Any], *, source: str = "ROS parameters") -> ProjectConfig:
    """Build from dotted parameter names, as a node reads them; names outside the schema are errors."""
    nested: dict[str, dict[str, Any]] = {}
    for name, value in flat.items():
        section, _, key = name.partition(".")
        if not key:
            raise ConfigError(f"{source}: parameter {name!r} is not of the form section.name")
        nested.setdefault(section, {})[key] = value
    return config_from_nested(nested, source=source)


def default_config_dir() -> Path:
    """config/ of the installed package, found as a ROS node finds its data: the ament index share
    directory (``get_package_share_directory('vehicle_dcc')``, a colcon install sourced), else
    share/vehicle_dcc/config under the interpreter's prefix (a venv install), else the config/ beside
    the code (a source checkout or editable install, where neither holds a copy)."""
    import sys  # noqa: PLC0415

    candidates = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory  # noqa: PLC0415

        try:
            candidates.append(Path(get_package_share_directory("vehicle_dcc")) / "config")
        except (PackageNotFoundError, OSError):  # not in the index, or AMENT_PREFIX_PATH unset
            pass
    except ImportError:
        pass
    candidates.append(Path(sys.prefix) / "share" / "vehicle_dcc" / "config")
    candidates.append(Path(__file__).resolve().parent.parent / "config")
    for directory in candidates:
        if (directory / "vehicle_dcc.yaml").is_file():
            return directory
    raise ConfigError("cannot find the built-in parameter file vehicle_dcc.yaml in "
                      + ", ".join(str(c) for c in candidates))


def default_params_file(axles: int = 3) -> Path:
    """The built-in parameter file for an axle count (vehicle_dcc.yaml is the paper's 3-axle truck)."""
    directory = default_config_dir()
    name = "vehicle_dcc.yaml" if axles == 3 else f"vehicle_dcc_{axles}axle.yaml"
    path = directory / name
    if not path.is_file():
        raise ConfigError(f"axles = {axles}: no built-in parameter file {name} in {directory}")
    return path


def builtin_overlay(name: str) -> Path:
    """A built-in overlay file of config/ by name, e.g. ``builtin_overlay("ideal_actuator")``."""
    path = default_config_dir() / f"{name}.yaml"
    if not path.is_file():
        raise ConfigError(f"overlay {name!r}: no built-in file {path.name} in {path.parent}")
    return path


def ideal_actuator_config(*paths: Path | str, axles: int | None = None) -> "ProjectConfig":
    """The built-in parameters with the ideal-actuator overlay (config/ideal_actuator.yaml: no spool
    dynamics, no command delay, no friction, exact sensors with a rate output), then ``paths``."""
    return load_config(builtin_overlay("ideal_actuator"), *paths, axles=axles)


# The parameters that make the plant realistic or ideal (docs/physics.md "Hardware imperfections").
IMPERFECTION_PARAMETERS = (
    "actuator.spool_model", "actuator.spool_time_constant_s", "actuator.spool_natural_frequency_hz",
    "actuator.spool_damping_ratio", "actuator.friction_coulomb_n", "actuator.friction_smoothing_m_s",
    "actuator.friction_viscous_n_s_m", "simulation.command_delay_samples", "passive.model",
    *(f"sensors.{f.name}" for f in fields(SensorParams)), *(f"tolerances.{f.name}" for f in fields(ToleranceParams)))


def plant_profile(config: "ProjectConfig") -> dict[str, Any]:
    """Which plant ``config`` describes, for a run's JSON: ``name`` "realistic" (the built-in imperfections),
    "ideal_actuator" (config/ideal_actuator.yaml's) or "custom", and every imperfection parameter's value."""
    values = {name: config.to_flat()[name] for name in IMPERFECTION_PARAMETERS}
    name = "custom"
    for candidate, reference in (("realistic", lambda: load_config(axles=config.axles)),
                                 ("ideal_actuator", lambda: ideal_actuator_config(axles=config.axles))):
        flat = reference().to_flat()
        if all(flat[key] == value for key, value in values.items()):
            name = candidate
            break
    return {"name": name, "control_period_s": config.simulation.control_period_s,
            "dcc_corner_loop": config.force_loop.dcc_corner_loop,
            "servo_corner_loop": config.force_loop.servo_corner_loop, "parameters": values}


class _Yaml12FloatLoader(yaml.SafeLoader):
    """SafeLoader that reads ``1.9e6`` and ``1e-3`` as floats, as YAML 1.2 and ROS 2's parser do.

    PyYAML follows YAML 1.1, where an exponent needs a sign and a dot, so it would read them as strings.
    Mapping keys stay the text that was written: every key we know is a name, and an error about an
    unknown key ``0e0`` must say ``0e0``, not the float ``0.0`` the resolver would make of it.
    """

    def construct_mapping(self, node, deep=False):
        if not isinstance(node, yaml.MappingNode):
            raise yaml.constructor.ConstructorError(None, None, f"expected a mapping, found {node.id}",
                                                    node.start_mark)
        self.flatten_mapping(node)  # YAML merge keys (<<), as SafeLoader does
        mapping = {}
        for key_node, value_node in node.value:
            if isinstance(key_node, yaml.ScalarNode):
                key = key_node.value
            else:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping", node.start_mark,
                    f"a {key_node.id} cannot be a key: keys are names", key_node.start_mark)
            mapping[key] = self.construct_object(value_node, deep=deep)
        return mapping


_Yaml12FloatLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


def load_yaml(text: str, *, where: str) -> Any:
    """Parse YAML text with the project's float rules; a syntax error names ``where``."""
    try:
        return yaml.load(text, Loader=_Yaml12FloatLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as err:
        raise ConfigError(f"{where} is not valid YAML: {err}") from err


def _read_yaml(path: Path) -> Any:
    try:
        text = Path(path).read_text()
    except OSError as err:
        raise ConfigError(f"cannot read parameter file {path}: {err.strerror}") from err
    except ValueError as err:  # a path with a NUL byte: the OS is never asked
        raise ConfigError(f"cannot read parameter file {str(path)!r}: {err}") from err
    return load_yaml(text, where=f"parameter file {path}")


def nested_from_params_file(path: Path) -> dict[str, dict[str, Any]]:
    """Merge the ``/**`` section and every known node's ``ros__parameters`` of one file into sections."""
    doc = _read_yaml(path)
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: expected node names at the top level, got {type(doc).__name__}")
    merged: dict[str, dict[str, Any]] = {}
    known_nodes = {"/**", "plant_sim", "imu_logger", *NODE_SECTIONS}
    for node, body in doc.items():
        node_key = str(node).lstrip("/") if node != "/**" else node
        if node_key not in known_nodes and not node_key.startswith("corner_controller"):
            raise ConfigError(f"{path}: unknown node key {node!r} (known: {', '.join(sorted(known_nodes))})")
        if not isinstance(body, dict) or set(body) != {"ros__parameters"}:
            raise ConfigError(f"{path}: node {node!r} must hold exactly one key, ros__parameters")
        params = body["ros__parameters"]
        if not isinstance(params, dict):
            raise ConfigError(f"{path}: {node}.ros__parameters must be a mapping")
        for section, values in params.items():
            if section not in ALL_SECTIONS:
                raise ConfigError(f"{path}: unknown parameter section {section!r} under {node!r} "
                                  f"(known: {', '.join(ALL_SECTIONS)})")
            if not isinstance(values, dict):
                raise ConfigError(f"{path}: {node}.{section} must be a mapping, got {values!r}")
            merged.setdefault(section, {}).update(values)
    return merged


def load_config(*paths: Path | str, axles: int | None = None) -> ProjectConfig:
    """The one loader: the built-in file for ``axles`` (default 3), then each of ``paths`` on top."""
    for p in paths:
        if not str(p).strip():
            raise ConfigError(f"parameter file {str(p)!r}: an empty path")
    layers = [default_params_file(axles or 3), *[Path(p) for p in paths]]
    nested: dict[str, dict[str, Any]] = {}
    for path in layers:
        for section, values in nested_from_params_file(path).items():
            nested.setdefault(section, {}).update(values)
    return config_from_nested(nested, source=", ".join(str(p) for p in layers))


__all__ = [
    "ActuatorParams", "ConfigError", "DccParams", "FORCE_TARGET_BAND", "ForceLoopParams", "LOGGER_READS_EVERYTHING",
    "MpidParams", "NODE_LOCAL_GROUPS", "NODE_LOCAL_PARAMETERS", "NODE_OWN_READS", "ParameterSpec", "PassiveParams",
    "ProjectConfig", "RUNTIME_PARAMETERS", "SensorParams", "ServoParams", "SimulationParams", "ToleranceParams",
    "TracedConfig", "VehicleParams", "build_section", "builtin_overlay", "config_for_node", "config_from_flat",
    "config_from_nested", "default_params_file", "ideal_actuator_config", "in_schema_order", "load_config",
    "node_local_specs", "parameter_schema", "parameter_specs", "plant_profile", "traced_reads",
]
