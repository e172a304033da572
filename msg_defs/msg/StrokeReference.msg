# Stroke reference for one corner from the centralized attitude controller (M-PID baseline).
# It crosses the shared vehicle bus, so it carries a SecOC-style freshness value and a truncated
# authenticator (HMAC-SHA256 over the payload fields, keyed per run).

std_msgs/Header header        # stamp = time of the IMU sample it was computed from; frame_id = corner id
uint64 step                   # control-step index of the IMU sample it answers
float64 stroke                # [m] reference stroke x_d
float64 stroke_rate           # [m/s] reference stroke rate
float64 stroke_acceleration   # [m/s^2] reference stroke acceleration
uint64 freshness              # monotonically increasing freshness counter per sender and corner
uint8[] mac                   # truncated authenticator; empty when authentication is off
