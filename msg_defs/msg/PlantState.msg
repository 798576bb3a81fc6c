# State of the simulated vehicle (plant) after applying one EmCommand.
# SI units throughout. Sign conventions (Kessels et al. 2008): MG powers + = generator
# mode, battery powers + = charging (E_s integrates P_s).

std_msgs/Header header     # stamp: simulation time of the step [s, ns]; frame_id unused
uint64 step                # step index k [-], 0-based

float64 t_s                # simulation time t [s]
float64 fuel_rate_gps      # ICE fuel mass flow [g/s]
float64 fuel_total_g       # cumulative fuel mass since the start [g]
float64 p_m_w              # ICE mechanical power P_m [W]
float64 p_em_w             # MG mechanical power P_em [W]; + = generator mode
float64 p_e_w              # MG electric power P_e [W]; + = generator mode (into the net)
float64 p_b_w              # battery terminal power P_b [W]; + = charging
float64 p_s_w              # internal battery power P_s [W]; + = charging
float64 p_brake_w          # friction brake power dissipated [W], >= 0
float64 soe                # state of energy [-], 0..1
float64 e_s_j              # stored energy E_s [J]
float64 omega_ice_radps    # ICE speed [rad/s]; 0 when the engine is off
bool engine_on             # ICE on (true) or off (false) [-]
uint8 mode                 # operating mode applied [-], EmCommand.MODE_* constants
bool command_clamped       # true if the plant clamped the command to its limits [-]
bool fallback_used         # true if the plant applied the safe fallback command [-]
string fallback_reason     # why the fallback was used (missing, late, stale, invalid); empty if none
float64 distance_m         # distance driven since the start [m]
bool engine_held           # true if the plant held the engine in its state for a minimum on/off time [-]
uint64 engine_starts       # engine starts since the start of the run, this step's included [-]
