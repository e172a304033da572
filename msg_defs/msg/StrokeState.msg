# Actuator stroke of one corner. Extension is positive; zero is the static equilibrium.

std_msgs/Header header    # stamp = simulated sample time; frame_id = corner id
uint64 step               # lockstep control-step index k of this sample
float64 stroke            # [m] actuator stroke (delta z = z_s - z_u), extension positive
float64 stroke_rate       # [m/s] stroke velocity, extension positive
