# Paper Section 4 (simulation, Figure 5): ISO random pavement plus bumps of 0.08 m (left) and
# 0.11 m (right) at 10 km/h. The paper gives neither the ISO class nor the bump shape or length:
# we take class B (a paved road in good condition, so the bumps dominate) and a raised-cosine bump
# 1.0 m long (the size of the experiment's obstacle). Both are assumptions (docs/physics.md).
description: "ISO 8608 class B random road plus raised-cosine bumps 0.08 m left / 0.11 m right, 10 km/h (paper Section 4)"
speed_km_h: 10.0
duration_s: 20.0
road:
  resolution_m: 0.01
  components:
    - {type: iso8608, iso_class: B, seed: 1, start_m: 0.0, fade_in_m: 5.0}
    - {type: bump, start_m: 8.0, length_m: 1.0, height_left_m: 0.08, height_right_m: 0.11}
