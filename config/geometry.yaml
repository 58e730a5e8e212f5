# Joint geometry shared by every node that needs it (ROS 2 params file, all nodes).
# Paper: base radius 1 m, platform radius 0.8 m, joint pairs centred 120 deg apart,
# stroke 0.5 m, neutral height 1.6 m (eq. 42). The spacing inside a pair is not in the
# paper: 20 deg keeps the Jacobian well conditioned (see hexapod_kinematics.geometry).
/**:
  ros__parameters:
    geometry:
      base_radius_m: 1.0
      platform_radius_m: 0.8
      base_pair_spacing_deg: 20.0
      platform_pair_spacing_deg: 20.0
      stroke_m: 0.5
      neutral_height_m: 1.6
