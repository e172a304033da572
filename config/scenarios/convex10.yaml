# Paper Table 2, 10 km/h: the experiment's convex triangular obstacles (0.1 m high, 1.0 m long),
# one under each wheel track so both sides cross together. The front axle is at road x = 0 at
# t = 0; the obstacle starts 5 m ahead (1.8 s of flat road first), the rear axle clears it at
# about 3.8 s, and the rest of the 20 s lets the body settle.
description: "Triangular convex obstacle 0.1 m x 1.0 m under both tracks at 10 km/h (paper Table 2)"
speed_km_h: 10.0
duration_s: 20.0
road:
  resolution_m: 0.01
  components:
    - {type: triangle, start_m: 5.0, length_m: 1.0, height_m: 0.1}
