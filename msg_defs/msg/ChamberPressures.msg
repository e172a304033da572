# Cap-side (piston, "non-rod") and rod-side chamber pressures of one corner's actuator.
# Published by the plant (the corner's two PM95-style pressure sensors) once per control step.

std_msgs/Header header    # stamp = simulated sample time; frame_id = corner id (e.g. "l1")
uint64 step               # lockstep control-step index k of this sample
float64 cap_pressure      # [Pa] absolute pressure in the cap chamber (P1)
float64 rod_pressure      # [Pa] absolute pressure in the rod chamber (P2)
