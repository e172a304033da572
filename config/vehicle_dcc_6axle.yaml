# Built-in parameters of a 6-axle variant of the paper's truck (written by tools/make_axle_configs.py;
# per-corner values as the 3-axle file, layout and body inertias as documented there and in docs/physics.md).
/**:
  ros__parameters:
    vehicle:
      axle_positions_m: [4.125, 2.475, 0.825, -0.825, -2.475, -4.125]   # symmetric about the CG: sum x_i = 0
      track_width_m: 2.125                            # ld
      body_mass_kg: 66000.0                           # 2N * 5500
      pitch_inertia_kg_m2: 310764.2                    # Iy scaled with mass and mean x_i^2
      roll_inertia_kg_m2: 53012.0                     # Ix scaled with mass
      corner_static_mass_kg: 5500.0                   # m_si
      unsprung_mass_kg: 500.0                         # m_ui
      tire_stiffness_n_m: 1.9e6                       # k_ti
      tire_damping_n_s_m: 15000.0                     # b_ti
      gravity_m_s2: 10.0                              # makes m_si g = 55 000 N as in the paper
    actuator:
      cap_area_m2: 5.67e-3                            # A1
      rod_area_m2: 1.25e-3                            # A2
      supply_pressure_pa: 2.5e7                       # Ps
      return_pressure_pa: 0.0                         # Pr (not in Table 1)
      cap_volume_m3: 1.1391e-3                        # V01
      rod_volume_m3: 0.1239e-3                        # V02
      bulk_modulus_pa: 2.0e8                          # beta_e
      leakage_m3_s_pa: 4.5e-15                        # Ct
      flow_gain_m3_s_a_sqrt_pa: 1.019e-4              # kq (Table 1: 1.019e-7 per mA)
      rated_current_a: 0.010                          # +/- 10 mA (assumed; see docs)
      stroke_min_m: -0.18
      stroke_max_m: 0.09
      end_stop_stiffness_n_m: 5.0e7
      end_stop_damping_n_s_m: 2.0e5
      min_pressure_pa: 1.0e5
    passive:
      spring_stiffness_n_m: 1.5e5                     # k_si
      damping_n_s_m: 1.0e5                            # b_si
    simulation:
      control_period_s: 0.004
      substeps: 10                                    # RK4 step 0.4 ms; convergence in docs/physics.md
    dcc:
      stiffness: 3000.0            # K_d (simulation set, Section 4)
      damping: 80.0                # B_d
      force_gain: 5.0              # K_f
      force_integral_gain: 1.0     # K_I
      impedance_stroke_unit_m: 1.0e-3
      force_target_n: 55000.0
      reference_filter_rad_s: 30.0
      observer_lipschitz: 10.0     # L
      observer_gains: [4.0, 8.0, 12.0]
      smc_alpha1: 0.5
      smc_sigma1: 9.0
      smc_sigma2: 6.0
      smc_k1: 2.5
      smc_k2: 1.6
      smc_b0: 300.0
      smc_boundary_layer: 0.01
      stroke_margin_m: 0.01
    mpid:
      kp_pitch: 0.2
      ki_pitch: 0.01
      kp_roll: 0.15
      ki_roll: 0.01
