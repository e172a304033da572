# One corner of the simulated truck at one control step (part of PlantState): its actuator, wheel
# and road, and the valve command the plant applied there. SI units; forces act on the body, up
# positive; displacements are deviations from the static equilibrium, up (extension) positive.

string id                     # corner id: side (l/r), then axle from the front (l1 r1 l2 r2 ...)
float64 actuator_force        # [N] F_i, actuator force P1*A1 - P2*A2 (passive: the spring-damper force)
float64 end_stop_force        # [N] stroke end-stop force (0 inside the stroke range)
float64 tire_force            # [N] tire contact force (0 with the wheel off the road)
float64 stroke                # [m] actuator stroke, extension positive, 0 at rest
float64 cap_pressure          # [Pa] P1, cap-side chamber pressure
float64 rod_pressure          # [Pa] P2, rod-side chamber pressure
float64 road_height           # [m] road profile q_i under the wheel
float64 wheel_displacement    # [m] z_ui, unsprung mass vertical displacement
float64 valve_opening         # [A] spool position as the equivalent current that sets the flow
float64 supply_flow           # [m^3/s] flow drawn from the supply line by this corner's valve, >= 0
float64 valve_power           # [W] hydraulic power throttled across the valve's two metering edges, >= 0
float64 friction_force        # [N] cylinder friction force on the body, up positive

# The command applied at this step (all 0 / false when no controller answers: PlantState.commanded).
float64 valve_current         # [A] servo-valve current, positive extends the actuator
float64 force_error           # [N] e_f of the corner's law (eq. 20)
float64 stroke_reference      # [m] x_d given to the position loop
float64 sliding_variable      # [m/s] s of the terminal sliding surface (eq. 15)
float64 disturbance_estimate  # [m/s^2] z1, the observer's estimate of the lumped disturbance
bool saturated                # the controller clipped the current to the valve's rated range
bool fallback                 # the controller held a safe output instead of its law
uint16 faults                 # bit set of CornerTelemetry.FAULT_*
