# Tuned inner position loop (this project's set), used by both DCC and M-PID: the corners run the same
# NFITSMC in "dcc" and "servo" mode, so only the architecture differs. The impedance (outer) gains stay
# the paper's simulation set (K_d 3000, B_d 80, K_f 5, K_I 1 with force in N, stroke in mm).
#
# Chosen by bench/tune_inner_loop.py (fixed seeds; its docstring is the procedure): stroke tracking of
# 5-40 mm, 0.5-3 Hz sines on the standing full truck, bounded saturation, no limit cycle after the sine
# on any corner, and a DCC standstill check on block_l1 with 1.5x gain margin. No road scenario and
# none of the paper's Table 2/3 numbers enter the choice. Deviations from the paper's law (documented in
# docs/interpretation.md "Controllers"): the FDO is switched off (L ~ 0, so z1 stays 0: every L >= 10
# the search tried limit-cycled or tracked worse), and |e|^a sign(e), |e'|^a sign(e') are replaced by
# their secants inside 10 mm and 0.01 m/s (the infinite gain of the fractional powers at 0 excites the
# 17-20 Hz wheel/oil mode at a 4 ms sample).
# Load with: vehicle-dcc compare --scenario convex10 --params config/dcc_tuned.yaml
/**:
  ros__parameters:
    dcc:
      smc_b0: 2921.0               # (m/s^2)/A
      smc_k1: 0.9915               # 1/s
      smc_k2: 1.6                  # the paper's
      smc_sigma1: 69.17
      smc_sigma2: 0.3824
      smc_boundary_layer: 3.664    # phi [m/s] of sat(s/phi)
      observer_lipschitz: 1.0e-9   # FDO off (z1 = 0); gains kept at Levant's for a sensitivity run
      observer_gains: [2.0, 1.5, 1.1]
      smc_linear_zone_m: 0.01
      smc_linear_zone_m_s: 0.01
      reference_filter_rad_s: 30.0  # the reading's x_d prefilter (critically damped)
