# Paper Table 2, 7 km/h: same obstacle as convex10 (0.1 m high, 1.0 m long, both tracks).
description: "Triangular convex obstacle 0.1 m x 1.0 m under both tracks at 7 km/h (paper Table 2)"
speed_km_h: 7.0
duration_s: 20.0
road:
  resolution_m: 0.01
  components:
    - {type: triangle, start_m: 5.0, length_m: 1.0, height_m: 0.1}
