# State of the electric energy storage (battery) at one simulation step.
# Named StorageState so it does not clash with sensor_msgs/BatteryState.
# SI units throughout; battery power + = charging (Kessels et al. 2008).

std_msgs/Header header     # stamp: simulation time of the step [s, ns]; frame_id unused
uint64 step                # step index k [-], 0-based

float64 e_s_j              # stored energy E_s [J]; E_s(t) = E_s(0) + integral of P_s dt
float64 soe                # state of energy E_s / E_cap [-], 0..1
float64 e_cap_j            # storage capacity E_cap [J]
float64 p_b_min_w          # lower terminal power limit P_b,min [W]; < 0, the largest discharge
float64 p_b_max_w          # upper terminal power limit P_b,max [W]; > 0, the largest charge
float64 soe_min            # lowest admissible state of energy [-], 0..1
float64 soe_max            # highest admissible state of energy [-], 0..1

# The engine at the start of the step: plant state that carries over between steps, so that
# the controller never assumes it (minimum on/off times, docs/engine_starts.md).
bool engine_state_valid    # false: the sender does not know the engine state (older recordings) [-]
bool engine_running        # the engine runs at the start of the step [-]
float64 engine_state_s     # how long the engine has run (or stood) so far [s], >= 0
