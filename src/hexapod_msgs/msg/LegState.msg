# What the target PC's DAQ cards read from the six legs (measured, possibly filtered).
std_msgs/Header header
uint64 sequence                 # plant step index k (t = k * control period)
string writer                   # the publishing node (fully qualified); readers accept only the one they are bound to
float64[6] stroke_m             # piston displacement x_L from the position transducer, 0 = retracted
float64[6] cap_pressure_pa      # P1, bore side
float64[6] rod_pressure_pa      # P2, rod side
float64[6] load_force_n         # load cell between rod and platform, positive = rod pushes the platform
float64 supply_pressure_pa      # P_s
# Realtime: when the newest command reached the valves, after the stamp of the sample it
# answered (s, in [0, control period)), as the DAQ's output stage timed it; -1 = not
# measured (lockstep, no command since the last sample, or one answering an older sample).
float64 command_offset_s -1.0
