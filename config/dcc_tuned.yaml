# Tuned inner position loop (this project's set; the default for the comparisons in docs/results.md).
# The impedance (outer) gains stay the paper's simulation set (K_d 3000, B_d 80, K_f 5, K_I 1 with
# force in N, stroke in mm). Only the NFITSMC / FDO gains change, because the paper's read in SI
# give a valve saturated ~90 % of the time (b0 = 300) or a loop that does not follow a 10 mm,
# 1 Hz sine (b0 = 1000-4000). How they were chosen: docs/interpretation.md, "Controllers";
# bench/identify_b0.py prints the step test; the grid is in docs/results.md.
# Load with: vehicle-dcc simulate ... --params config/dcc_tuned.yaml
/**:
  ros__parameters:
    dcc:
      smc_b0: 24000.0              # (m/s^2)/A; step test K_v/tau63 = 8.2e3; 3x that = gentler, quieter loop
      observer_lipschitz: 30.0     # L [m/s^4]
      observer_gains: [2.0, 1.5, 1.1]   # Levant's recursive gains (reading §1.6, §5)
      smc_k1: 80.0
      smc_k2: 1.6
      smc_sigma1: 100.0
      smc_sigma2: 3.0
      reference_filter_rad_s: 150.0   # x_d prefilter: 30 rad/s lags the force loop into a limit cycle
