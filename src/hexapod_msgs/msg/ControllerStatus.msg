# Controller internals and loop timing, one per control step.
std_msgs/Header header
uint64 sequence
string mode                         # ncfs | ncfo | pid
bool safe_state                     # true: valves held at u = 0 (watchdog or bad input)
string message                      # why, when safe_state is true
float64[6] tracking_error_m         # e = x_L - x_Ld
float64[6] sliding_variable         # s of eq. (24), m/s^2
float64[24] parameter_estimates     # theta_hat, 6 legs x 4, row-major: [4 * leg + j]
float64[6] load_force_used_n        # F_d the law used: load cell (NCFS) or observer (NCFO)
float64 period_s                    # measured time since the previous step
float64 compute_time_s              # time spent computing this step
uint64 overruns                     # steps whose period exceeded the nominal by > 50 %
