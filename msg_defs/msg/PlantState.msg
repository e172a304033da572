# The simulated plant's record of one control step, published by plant_sim on /plant/state when a
# recorder is attached. It carries every signal of the run record (vehicle_dcc.engine.RunRecord),
# each real value as float64, so a report rebuilds the run from a bag alone, bit for bit.

std_msgs/Header header        # stamp = simulation time of step k (use_sim_time); frame_id = "base_link"
uint64 step                   # control-step index k
float64 time                  # [s] simulation time of step k exactly as the record holds it
bool commanded                # false when no controller answers (HPS): every corner command is 0
BodyState body
CornerState[] corners         # one per corner, in canonical order (l1 r1 l2 r2 ...)
