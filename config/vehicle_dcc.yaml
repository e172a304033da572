# Built-in parameters: the paper's three-axle truck (Yang, Xu, Yan 2025, Table 1) with this project's
# recommended controllers (designed impedance k_eff 1.5e5 N/m, b_eff 2e4 N s/m, flow-linearised stroke servo, compliant M-PID corners;
# docs/controllers.md). The paper's literal controller readings are overlays: config/paper_simulation.yaml,
# config/dcc_experiment.yaml.
# ROS 2 parameter file: pass it to any node with --ros-args --params-file, or to the in-process
# engine with --params. Every section sits under /** because every node declares the whole
# schema (vehicle_dcc.params) and corner nodes are named per corner (corner_controller_l1 ...),
# which a node-name key could not address as one group. Every value is SI; names carry their unit. docs/interpretation.md says
# where the paper was read rather than copied (units of the gains, the valve's rated current).
/**:
  ros__parameters:
    vehicle:
      axle_positions_m: [1.8875, -1.0625, -2.7125]   # la, -lb, -(lb + lc)
      track_width_m: 2.125                            # ld
      body_mass_kg: 33000.0                           # M
      pitch_inertia_kg_m2: 78593.0                    # Iy
      roll_inertia_kg_m2: 26506.0                     # Ix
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
      # Hardware imperfections (docs/physics.md "Hardware imperfections"; config/ideal_actuator.yaml turns
      # them all off, the paper's simulation assumption).
      spool_model: first_order                        # a proportional / servo valve of this flow class
      spool_time_constant_s: 0.005                    # tau_v: 3-8 ms for this class; 5 ms mid-range
      spool_natural_frequency_hz: 60.0                # used with spool_model second_order
      spool_damping_ratio: 0.7
      friction_coulomb_n: 500.0                       # seals + guide band of an ~85 mm bore (estimate)
      friction_smoothing_m_s: 0.002
      friction_viscous_n_s_m: 2000.0
    passive:
      spring_stiffness_n_m: 1.5e5                     # k_si
      damping_n_s_m: 1.0e5                            # b_si
      model: linear                                   # or hydropneumatic: gas spring + bleed + orifice
      strut_area_m2: 5.67e-3
      polytropic_index: 1.3
      orifice_reference_speed_m_s: 0.1
      orifice_fraction: 0.5
    simulation:
      control_period_s: 0.004
      substeps: 10                                    # RK4 step 0.4 ms; convergence in docs/physics.md
      command_delay_samples: 1                        # a board applies u[k] at the next tick (0: the paper's timing)
    sensors:
      seed: 1
      pressure_noise_pa: 2.5e4                        # 0.1 % of a 25 MPa transducer, RMS
      pressure_adc_bits: 12                           # STM32-class ADC: 6.1 kPa a count
      pressure_full_scale_pa: 2.5e7
      stroke_noise_m: 5.0e-5                          # LVDT / draw-wire class, RMS
      stroke_adc_bits: 12                             # 0.066 mm a count over the 270 mm range
      stroke_rate_output: false                       # no rate sensor: each corner differentiates its stroke
      imu_accel_noise_density: 5.9e-4                 # 60 ug/sqrt(Hz) (MTi-300 class)
      imu_gyro_noise_density: 1.75e-4                 # 0.01 deg/s/sqrt(Hz)
      imu_attitude_error_rad: 8.7e-4                  # 0.05 deg RMS drift (assumed)
      imu_attitude_correlation_s: 1.0
    tolerances:                                       # the true hardware over the nominal values (plant only)
      flow_gain_factor: 1.0
      bulk_modulus_factor: 1.0
    dcc:
      # Designed impedance (vehicle-dcc design-impedance on design roads that are not test scenarios;
      # docs/impedance-design.md): k_eff = K_d / (K_f * 1 mm) and b_eff = B_d / (K_f * 1 mm).
      # The paper's simulation set (K_d 3000, B_d 80) is config/paper_simulation.yaml.
      stiffness: 750.0             # K_d [N/mm]: k_eff 1.5e5 N/m
      damping: 100.0               # B_d [N s/mm]: b_eff 2.0e4 N s/m
      force_gain: 5.0              # K_f (the paper's)
      force_integral_gain: 1.0     # K_I (the paper's)
      impedance_stroke_unit_m: 1.0e-3
      force_target_n: 55000.0
      force_filter_rad_s: 80.0     # force low-pass before the rule (docs/controllers.md)
      reference_filter_rad_s: 30.0 # M-PID reference prefilter (and the DCC's x_d with inner_loop nfitsmc)
      # The paper's NFITSMC + FDO gains (Section 4, read in SI; used only with servo.inner_loop nfitsmc*).
      observer_lipschitz: 10.0     # L
      observer_gains: [4.0, 8.0, 12.0]
      smc_alpha1: 0.5
      smc_sigma1: 9.0
      smc_sigma2: 6.0
      smc_k1: 2.5
      smc_k2: 1.6
      smc_b0: 300.0
      smc_boundary_layer: 0.01
      smc_linear_zone_m: 0.0
      smc_linear_zone_m_s: 0.0
      stroke_margin_m: 0.01
    servo:
      # The stroke servo every corner runs (DCC and M-PID alike): flow-linearised velocity loop with
      # dynamic pressure feedback (vehicle_dcc/control/servo.py; measured: vehicle-dcc servo-response).
      inner_loop: flow_linearized
      position_gain_1_s: 62.0                # K_p
      rate_feedback_gain: 0.1                # K_r
      pressure_feedback_gain_a_n: 1.15e-7    # K_dpf = 1 / (1.24e5 N s/m * 70 (m/s)/A)
      pressure_feedback_corner_rad_s: 1.13   # high-pass corner of the pressure feedback
      flow_linearization_floor: 0.05
      # Compliant M-PID: in servo mode each corner emulates the HPS spring-damper (Table 1 k_s, b_s) and
      # the central PI offsets its stroke reference. compliance_damping_n_s_m: 0 = rigid position servo.
      compliance_stiffness_n_m: 1.5e5
      compliance_damping_n_s_m: 1.0e5
    force_loop:
      # Every corner runs the velocity-compensated force loop (vehicle_dcc/control/force_loop.py,
      # docs/controllers.md): the stroke-servo cascade of the ideal-actuator releases limit-cycles on this
      # plant (config/stroke_servo_corners.yaml selects it again). The DCC gains: docs/corner-design.md.
      dcc_corner_loop: velocity_compensated
      servo_corner_loop: velocity_compensated
      crossover_rad_s: 112.0       # w_f: the force loop's crossover, chosen apart from b (K_h / b ~ 400 rad/s)
                                   # (these gains: vehicle-dcc design-corner --samples 80 --seed 5, docs/corner-design.md)
      rate_feedforward: 0.7        # alpha: share of the oil column's stroke-rate reaction the valve cancels
      rate_filter_rad_s: 1000.0    # low-pass of the stroke's backward difference (the board's rate estimate)
      force_filter_rad_s: 62.0     # keeps the ~25 Hz wheel/oil-column mode out of the force loop
      lead_time_s: 0.0             # no lead: with one sample of delay it limit-cycles at ~30 Hz
      lead_ratio: 3.18
      stiffness_n_m: 2.25e5        # the impedance realised: k, b, and the force integral's rate
      damping_n_s_m: 1.77e4
      integral_rate_1_s: 0.101806
      servo_crossover_rad_s: 40.0  # the M-PID corners (their impedance: servo.compliance_*)
      servo_rate_feedforward: 0.96
      notch_frequency_rad_s: 0.0   # notch on the fed-back force at the wheel/oil-column mode (0 = off)
      notch_damping: 0.242991
      # On-line flow-gain estimate (control/force_loop.ValveGainEstimator): the stroke-rate feed-forward is
      # scaled by the true valve gain, so a valve off its datasheet gain would over- or under-compensate the
      # oil column; the board fits its valve's gain from its own pressures, stroke and command.
      valve_gain_adaptation_s: 0.3
      adaptation_band_rad_s: [2.0, 30.0]
      adaptation_forgetting_s: 1.0
      adaptation_excitation_m: 1.5e-4
      adaptation_gain_bounds: [0.5, 3.0]
      adaptation_model_delay_samples: 1
    mpid:
      kp_pitch: 0.2
      ki_pitch: 0.01
      kp_roll: 0.15
      ki_roll: 0.01
      reference_latency_steps: 1   # cycle k's references (from cycle k's IMU) applied in cycle k+1, as over the prototype's CAN bus
