# Overlay: the ideal actuator and perfect sensors, the paper's own simulation assumption (and this
# project's plant before the hardware imperfections became the default). The valve's flow follows the
# current instantly (no spool dynamics), the command acts in the sample it was computed from, the
# cylinder has no friction, the sensors are exact and the stroke sensor has a rate output.
# Use: vehicle-dcc compare --params config/ideal_actuator.yaml ... (docs/physics.md "Hardware imperfections").
/**:
  ros__parameters:
    actuator:
      spool_model: none
      friction_coulomb_n: 0.0
      friction_viscous_n_s_m: 0.0
    simulation:
      command_delay_samples: 0
    sensors:
      pressure_noise_pa: 0.0
      pressure_adc_bits: 0
      stroke_noise_m: 0.0
      stroke_adc_bits: 0
      stroke_rate_output: true
      imu_accel_noise_density: 0.0
      imu_gyro_noise_density: 0.0
      imu_attitude_error_rad: 0.0
    force_loop:
      adaptation_model_delay_samples: 0   # the valve-gain estimate's model of the board's timing (no delay here)
