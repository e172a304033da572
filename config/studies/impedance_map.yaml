# An impedance map: the ideal impedance and the real DCC over a grid of the spring and damper the
# shipped (velocity-compensated) corner realises, on the paper's four test roads, against HPS.
# docs/study-spec.md "An impedance map". 6 x 6 points x 4 roads x 2 controllers + 4 HPS runs = 292 runs.
#   vehicle-dcc study config/studies/impedance_map.yaml --out out/impedance_map.parquet
#   vehicle-dcc study report out/impedance_map.parquet --plots out/impedance_map
name: impedance_map
description: ideal impedance and real DCC over (k, b) of the velocity-compensated corner, four test roads
controllers: [hps, ideal, dcc]
scenarios:
  - file: convex7
  - file: convex10
  - file: unpaved30
  - file: bump10
parameters:
  grid:
    force_loop.stiffness_n_m: {logspace: [5.0e4, 8.0e5, 6]}   # k [N/m]: holds the HPS's 1.5e5 and the shipped 2.25e5
    force_loop.damping_n_s_m: {logspace: [5.0e3, 1.0e5, 6]}   # b [N s/m]: holds the shipped 1.77e4 and the HPS's 1e5
