# A tolerance Monte Carlo: the truck's and the hardware's spread drawn 100 times, each draw driven by the
# DCC and by the HPS of the same draw on the spread campaign's two roads (vehicle_dcc/sim/spread.py has
# the campaign with its own verdicts; this is the same question as a study). docs/study-spec.md
# "A tolerance Monte Carlo". 100 draws x 2 roads x 2 controllers = 400 runs.
#   vehicle-dcc study config/studies/tolerance_mc.yaml --out out/tolerance_mc.parquet
#   vehicle-dcc study report out/tolerance_mc.parquet --plots out/tolerance_mc --metric body_accel_wk_rms/hps --axis sprung_mass
name: tolerance_mc
description: bulk modulus, flow gain, masses, tire, friction and sensor noise drawn; DCC against HPS per draw
controllers: [hps, dcc]
calibrate_force_target: true      # each corner calibrates its force target at rest: the drawn m_s g
scenarios:
  - iso: {classes: [C], speeds_km_h: [40], seeds: [9000], duration_s: 6}
  - obstacle: {types: [bump], heights_m: [0.10], lengths_m: [1.0], speeds_km_h: [20], duration_s: 6}
parameters:
  random:
    draws: 100
    seed: 1
    axes:
      tolerances.bulk_modulus_factor: {distribution: uniform, low: 0.7, high: 1.3}   # the plant's true beta_e
      tolerances.flow_gain_factor: {distribution: uniform, low: 0.7, high: 1.3}      # the plant's true valve gain
      sprung_mass:                  # a lighter or heavier load: mass and inertias together
        scale: [vehicle.body_mass_kg, vehicle.corner_static_mass_kg, vehicle.pitch_inertia_kg_m2,
                vehicle.roll_inertia_kg_m2]
        distribution: uniform
        low: 0.7
        high: 1.3
      vehicle.unsprung_mass_kg: {distribution: uniform, low: 350.0, high: 650.0}
      vehicle.tire_stiffness_n_m: {distribution: normal, mean: 1.9e6, std: 1.5e5, low: 1.52e6, high: 2.28e6}
      friction:
        scale: [actuator.friction_coulomb_n, actuator.friction_viscous_n_s_m]
        distribution: log-uniform
        low: 0.5
        high: 2.0
      sensor_noise:
        scale: [sensors.pressure_noise_pa, sensors.stroke_noise_m]
        distribution: log-uniform
        low: 0.5
        high: 2.0
