# Paper Table 3: countryside unpaved road at 30 km/h. The paper gives no profile; we take ISO 8608
# class C (average road). Unpaved gravel/earth roads measured in the literature fall mostly in
# classes C to D; C is the kinder end and the one a driver holds 30 km/h on with a heavy truck.
# unpaved30_d is the rougher reading. Left and right tracks are independent (vehicle_dcc.model.road).
description: "Countryside unpaved road: ISO 8608 class C random road, independent tracks, 30 km/h (paper Table 3)"
speed_km_h: 30.0
duration_s: 20.0
road:
  resolution_m: 0.01
  components:
    - {type: iso8608, iso_class: C, seed: 30, start_m: 0.0, fade_in_m: 5.0}
