# Load-balancing test (not from the paper): the vehicle stands still and a 0.05 m block rises
# under the front-left wheel l1 only (left track around x = 0, where the front axle stands),
# smoothly between t = 1 s and t = 2 s. A stiff chassis would unload the diagonal corners; a
# compliant suspension should restore every corner's static load.
description: "Standing vehicle, 0.05 m block ramped in under the front-left wheel l1 only (load-balancing test)"
speed_m_s: 0.0
duration_s: 10.0
road:
  resolution_m: 0.01
  components:
    - {type: block, start_m: -0.5, length_m: 1.0, height_left_m: 0.05, height_right_m: 0.0,
       ramp_start_s: 1.0, ramp_time_s: 1.0}
