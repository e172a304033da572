# A road-class x speed grid: ISO 8608 classes A-D at 10-60 km/h, three seeds each, every controller,
# on the realistic plant and on the ideal actuator. docs/study-spec.md "A road-class x speed grid".
# 4 classes x 6 speeds x 3 seeds x 3 controllers x 2 plants = 432 runs of 10 s.
#   vehicle-dcc study config/studies/iso_grid.yaml --out out/iso_grid.parquet
#   vehicle-dcc study report out/iso_grid.parquet --plots out/iso_grid
name: iso_grid
description: ISO 8608 A-D x 10-60 km/h x 3 seeds, HPS / M-PID / DCC, realistic plant and ideal actuator
controllers: [hps, mpid, dcc]
overlays:                         # an axis of plant variants: every run on each
  realistic: []
  ideal_actuator: [ideal_actuator]
scenarios:
  - iso:
      classes: [A, B, C, D]
      speeds_km_h: [10, 20, 30, 40, 50, 60]
      seeds: {start: 6000, count: 3}    # seeds of their own: not the tests' 5000-5099 nor the design roads'
      duration_s: 10
