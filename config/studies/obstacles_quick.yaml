# A small study that runs in about a minute on two cores: two obstacle shapes at two heights and two
# speeds, DCC and M-PID against HPS. The test suite runs it (test/study/test_study_spec.py).
#   vehicle-dcc study config/studies/obstacles_quick.yaml --out out/obstacles_quick.parquet
#   vehicle-dcc study report out/obstacles_quick.parquet --plots out/obstacles_quick
name: obstacles_quick
description: bump and triangle, 0.05 / 0.10 m, 10 / 20 km/h, 4 s each; HPS, M-PID, DCC
controllers: [hps, mpid, dcc]
scenarios:
  - obstacle:
      types: [bump, triangle]
      heights_m: [0.05, 0.10]
      lengths_m: [1.0]
      speeds_km_h: [10, 20]
      duration_s: 4
