# Built-in parameters of a 6-axle variant of the paper's truck: only what differs from the 3-axle defaults
# (vehicle_dcc/params.py, listed in config/vehicle_dcc.yaml); every other parameter, per-corner values included,
# is the 3-axle file's. The layout and the body's mass and inertias follow tools/make_axle_configs.py and
# docs/physics.md ("Multi-axle vehicles"); test/kernel/test_param_defaults.py checks that this file restates no default.
/**:
  ros__parameters:
    vehicle:
      axle_positions_m: [4.125, 2.475, 0.825, -0.825, -2.475, -4.125]   # symmetric about the CG: sum x_i = 0
      body_mass_kg: 66000.0                           # 2N * 5500
      pitch_inertia_kg_m2: 310764.2                    # Iy scaled with mass and mean x_i^2
      roll_inertia_kg_m2: 53012.0                     # Ix scaled with mass
    force_loop:
      # The corner gains these files shipped with before the 3-axle corner's redesign (w_f 112 rad/s, r_I
      # 0.101806 1/s; docs/corner-design.md), which did not regenerate them. Kept, so that multi-axle runs stay
      # what they were; whether they should follow the 3-axle design is an open question, not a decision.
      crossover_rad_s: 128.0
      integral_rate_1_s: 0.2
