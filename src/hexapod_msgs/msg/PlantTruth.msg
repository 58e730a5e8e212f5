# Ground truth of the simulated plant (not available on a real rig).
std_msgs/Header header
uint64 sequence
float64[6] pose                     # X: m and rad, as CartesianSetpoint.pose
float64[6] twist                    # X': m/s and rad/s (Euler-angle rates)
float64[6] stroke_m                 # true x_L
float64[6] stroke_velocity_m_s      # true x_L'
float64[6] cap_pressure_pa
float64[6] rod_pressure_pa
float64[6] load_force_n             # true force rod -> platform
float64[6] disturbance_n            # per-leg external load d, tau_r = J_f^T d
