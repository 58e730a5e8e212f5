# Pi & Wang (2011) Section 4 simulation: reference (42), load disturbance (43) in every
# actuator from 60 s, the "paper" plant profile (the equations as written: b = 0,
# C_t = 0, ideal valve and sensors; true theta = [3.45e7, 0, 0.05, 2.45]), and the
# adaptation test switched on at 40 s: theta_hat jumps to theta_hat0 = [3e7, 0, 0.05, 3]
# and adapts (34)-(38) with the paper's rates; before 40 s the law uses the nominal
# (true) values (controllers.yaml adaptation.theta_before_start; documented reading).
# The reference starts at t = 0 with velocity (sin): a 2 s septic ramp (ramp_s) starts it
# from rest at neutral; from 2 s on it is eq. (42) exactly.
# Variants: ncfs / ncfo / pid (controllers.yaml); ncfs_paper_gains = the paper's
# k = 1.2, phi = 0.1 and the law exactly as printed (no ZOH mid-point, no cavitation clamp), same estimators.
name: paper_sim
duration_s: 100.0
seed: 0
control_period_s: 0.002
plant: {profile: paper}
disturbance: {kind: paper, onset_s: 60.0, amplitude_n: 2500.0, omega_rad_s: 3.141592653589793}
trajectory: {type: paper_sim, amplitude_m: 0.1, amplitude_deg: 5.0, period_s: 16.0, ramp_s: 2.0}
controllers:
  ncfs: {law: ncfs}
  ncfo: {law: ncfo}
  pid: {law: pid}
  ncfs_paper_gains:
    law: ncfs
    ncfs: {switching_gain_m_s3: 1.2, boundary_layer_m_s2: 0.1, velocity_lead_s: 0.0, cavitation_clamp_pa: 0.0}
