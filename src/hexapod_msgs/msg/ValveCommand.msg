# Servo-valve inputs, one per leg; spool opening x_v = k_a * input.
std_msgs/Header header
uint64 sequence                 # equals the LegState.sequence this command answers (lockstep)
string writer                   # the publishing node (fully qualified); readers accept only the one they are bound to
float64[6] input                # u, servo-amplifier input (V), limited by the controller
string controller               # ncfs | ncfo | pid | safe
