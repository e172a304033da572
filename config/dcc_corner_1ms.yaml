# The DCC corner for a 1 ms loop. In the DCC nothing crosses a bus, so a corner board may sample, compute and
# command at 1 ms while the centralized scheme keeps its 4 ms CAN cycle (docs/corner-results.md, "A faster
# local loop"). This overlay puts the corner loop at 1 ms and loads the gains designed for it; the spool,
# the one sample of command delay (now 1 ms), the sensors and the friction are the built-in realistic plant's.
#
# The gains are the output of the documented procedure (docs/corner-design.md, "A corner for a 1 ms loop"),
# on the same design roads as the 4 ms design, none a test scenario:
#   vehicle-dcc design-corner --params <this file's simulation section alone> --objective-max-speed 60 \
#       --delay-margin-ms 8 --samples 160 --seed 11 --margin-candidates 8
# (the lowest design objective, 0.933 x HPS, of seeds 11-15; seed 13 found no design meeting the margins).
# The 60 km/h design roads are in the objective: at 1 ms the corner can damp the ~25 Hz wheel/oil-column
# mode, which at 4 ms it cannot, so a design need not give the highway away for the low-speed ride. The
# delay margin is required in time (8 ms, what the 4 ms design's 2 samples are), not only in samples.
#
# Use it for the DCC (vehicle-dcc simulate / run-ros / compare --params config/dcc_corner_1ms.yaml). The
# period is the whole simulation's: an M-PID run with it has a 1 ms central cycle, which the CAN bus of the
# centralized scheme does not give (docs/bus.md). Figures: docs/corner-results.md, tools/design/corner_period.py.
/**:
  ros__parameters:
    simulation:
      control_period_s: 0.001
      substeps: 2                  # RK4 step 0.5 ms (ProjectConfig.at_control_period: 1 ms / 0.4 ms, rounded)
    force_loop:
      dcc_corner_loop: velocity_compensated
      crossover_rad_s: 112
      rate_feedforward: 0.830115
      rate_filter_rad_s: 1093.34
      force_filter_rad_s: 67.7327
      lead_time_s: 0.00133064
      stiffness_n_m: 109123
      damping_n_s_m: 19068.7
      integral_rate_1_s: 0.138176
      notch_frequency_rad_s: 0
      notch_damping: 0.296052
