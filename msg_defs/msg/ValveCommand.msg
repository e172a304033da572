# Servo-valve current command of one corner, answering the sensor sample of the same step.

std_msgs/Header header    # stamp = time of the sensor sample it answers; frame_id = corner id
uint64 step               # control-step index k of the sensor sample it answers
float64 current           # [A] valve coil current, positive extends the actuator
bool saturated            # true when the controller clipped the current to the valve's rated range
bool fallback             # true when the controller holds a safe output instead of its law (bad input)
uint16 faults             # bit set of CornerTelemetry.FAULT_* behind a fallback (0 when healthy)
