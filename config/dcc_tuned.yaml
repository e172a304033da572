# The previous tuned inner loop (first implementation; superseded by the flow-linearised servo that is now
# built in, docs/controllers.md): the paper's NFITSMC with searched gains, used by both DCC and M-PID: the corners run the same
# NFITSMC in "dcc" and "servo" mode, so only the architecture differs. The impedance (outer) gains stay
# the paper's simulation set (K_d 3000, B_d 80, K_f 5, K_I 1 with force in N, stroke in mm).
#
# Chosen by tools/design/tune_inner_loop.py (fixed seeds; its docstring is the procedure): stroke tracking of
# 5-40 mm, 0.5-3 Hz sines on the standing full truck, bounded saturation, no large oscillation after the
# sine on any corner, a servo standstill (all six servos holding 0 for 10 s after a 10 mm, 1 Hz sine end
# within 0.2 mm peak-to-peak and still decaying; the previous set sustained a 2 mm, 24 Hz limit cycle
# there), and a DCC standstill check on block_l1 with 1.5x gain margin. No road scenario and none of the
# paper's Table 2/3 numbers enter the choice. This set is the output of
# `tools/design/tune_inner_loop.py --samples 600 --refine 290` (the run was cut at 290 of the default 400
# refinements by a time box; the best point was found at refinement 228, J = 0.298; a full default run
# may find a lower J). Deviations from the paper's law (documented in docs/interpretation.md
# "Controllers"): the FDO is switched off (L ~ 0, so z1 stays 0), and |e|^a sign(e), |e'|^a sign(e') are
# replaced by their secants inside 10 mm and 0.1 m/s (the infinite gain of the fractional powers at 0
# excites the wheel/oil mode at a 4 ms sample).
# Load with: vehicle-dcc compare --scenario convex10 --params config/dcc_tuned.yaml
/**:
  ros__parameters:
    dcc:
      smc_b0: 3268.0               # (m/s^2)/A
      smc_k1: 0.647                # 1/s
      smc_k2: 1.6                  # the paper's
      smc_sigma1: 67.01
      smc_sigma2: 0.8277
      smc_boundary_layer: 2.415    # phi [m/s] of sat(s/phi)
      observer_lipschitz: 1.0e-9   # FDO off (z1 = 0); gains kept at Levant's for a sensitivity run
      observer_gains: [2.0, 1.5, 1.1]
      smc_linear_zone_m: 0.01
      smc_linear_zone_m_s: 0.1
      reference_filter_rad_s: 30.0  # the paper's x_d prefilter (docs/paper.md §4.2) (critically damped)
      force_filter_rad_s: 0.0       # as the first implementation: no force filter
      stiffness: 3000.0             # the paper's simulation impedance (k_eff 6e5 N/m, b_eff 1.6e4 N s/m)
      damping: 80.0
    servo:
      inner_loop: nfitsmc
      compliance_damping_n_s_m: 0.0 # M-PID on rigid position servos, as the first implementation
