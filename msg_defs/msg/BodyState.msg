# The sprung body of the simulated truck at one control step (part of PlantState).
# Axes REP 103 (x forward, y left, z up), origin at the sprung mass's CG; deviations from the static
# equilibrium. Angles follow the plant model (docs/physics.md): pitch is positive nose-up, which is a
# negative rotation about +y in REP 103 terms (/imu's orientation carries that rotation, -pitch).

float64 heave                 # [m] Z, vertical displacement of the CG, up positive
float64 pitch                 # [rad] theta, nose-up positive
float64 roll                  # [rad] phi, left side up positive (rotation about +x)
float64 heave_acceleration    # [m/s^2] Z'', vertical acceleration of the CG (gravity excluded)
float64 pitch_acceleration    # [rad/s^2] theta''
float64 roll_acceleration     # [rad/s^2] phi''
