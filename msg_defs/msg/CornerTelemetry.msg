# What one corner controller computed at step k, for the monitor (PC104 stand-in) and for bags.

uint8 MODE_DCC=0          # decentralized compliance control: impedance rule + position loop
uint8 MODE_SERVO=1        # tracks an external stroke reference (centralized M-PID scheme)
uint8 MODE_PASSIVE=2      # no control (hydro-pneumatic reference)

uint16 FAULT_NONE=0
uint16 FAULT_NONFINITE_INPUT=1     # a NaN or infinite sensor value arrived
uint16 FAULT_STALE_INPUT=2         # sensor data older than the expected step
uint16 FAULT_REFERENCE_LOST=4      # servo mode without a fresh stroke reference
uint16 FAULT_REFERENCE_REJECTED=8  # a reference failed authentication or freshness checks
uint16 FAULT_FOREIGN_PUBLISHER=16  # more than one publisher on a control-critical topic

std_msgs/Header header        # stamp = sensor sample time; frame_id = corner id
uint64 step                   # control-step index
uint8 mode                    # one of MODE_*
float64 actuator_force        # [N] P1*A1 - P2*A2 from the measured pressures
float64 force_error           # [N] e_f = actuator_force - static target (eq. 20)
float64 stroke_reference      # [m] x_d, reference stroke given to the position loop
float64 stroke_reference_rate # [m/s] d x_d / dt
float64 sliding_variable      # [m/s] s of the terminal sliding surface (eq. 15)
float64 disturbance_estimate  # [m/s^2] z1, the observer's estimate of the lumped disturbance f
float64 current               # [A] commanded valve current (after saturation)
bool saturated                # current clipped to the rated range
uint16 faults                 # bit set of FAULT_*
