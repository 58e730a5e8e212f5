# Servo-valve inputs, one per leg; spool opening x_v = k_a * input.
std_msgs/Header header
uint64 sequence                 # equals the LegState.sequence this command answers (lockstep)
float64[6] input                # u, servo-amplifier input (V), limited by the controller
string controller               # ncfs | ncfo | pid | safe
