# Desired platform pose and its first three time derivatives (host side, 500 Hz).
# Pose X = [x, y, z, psi_x, psi_y, psi_z]: position of the platform frame origin in the
# base frame (m) and Z-Y-X Euler angles (rad), R = Rz(psi_z) Ry(psi_y) Rx(psi_x).
# Derivatives are of X itself (Euler-angle rates, not angular velocity). See docs/DESIGN.md.
std_msgs/Header header
uint64 sequence            # step index of the trajectory source, k (t = k * period)
string writer                   # the publishing node (fully qualified); readers accept only the one they are bound to
float64[6] pose            # m, m, m, rad, rad, rad
float64[6] velocity        # m/s, rad/s
float64[6] acceleration    # m/s^2, rad/s^2
float64[6] jerk            # m/s^3, rad/s^3
