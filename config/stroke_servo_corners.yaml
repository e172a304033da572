# Overlay: every corner runs the stroke-servo cascade of the first releases (impedance rule -> stroke
# set-point -> flow-linearised stroke servo, vehicle_dcc/control/cascade.py) instead of the
# velocity-compensated force loop. With config/ideal_actuator.yaml it reproduces the numbers of the
# ideal-actuator releases bit for bit; on the realistic plant it shows why that loop was replaced
# (docs/controllers.md).
/**:
  ros__parameters:
    force_loop:
      dcc_corner_loop: stroke_servo
      servo_corner_loop: stroke_servo
