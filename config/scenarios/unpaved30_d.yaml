# Sensitivity variant of unpaved30: the rougher reading of "countryside unpaved road", ISO class D.
description: "Rough unpaved road: ISO 8608 class D random road, independent tracks, 30 km/h (unpaved30 variant)"
speed_km_h: 30.0
duration_s: 20.0
road:
  resolution_m: 0.01
  components:
    - {type: iso8608, iso_class: D, seed: 30, start_m: 0.0, fade_in_m: 5.0}
