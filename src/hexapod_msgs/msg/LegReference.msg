# Leg references from inverse kinematics, derivatives exact up to jerk (the sliding-mode
# law needs the third derivative). Stroke x_Ld = length - q0, 0 = fully retracted.
std_msgs/Header header
uint64 sequence                 # sequence of the CartesianSetpoint it came from
string writer                   # the publishing node (fully qualified); readers accept only the one they are bound to
float64[6] length_m             # q_d
float64[6] stroke_m             # x_Ld
float64[6] velocity_m_s         # x_Ld'
float64[6] acceleration_m_s2    # x_Ld''
float64[6] jerk_m_s3            # x_Ld'''
