# Pi & Wang (2011) Section 5, experiment: circle x = 0.1 cos(pi t/8), y = 0.1 sin(pi t/8) m
# on the "realistic" plant (leakage, friction, 120 Hz valve, noisy 16-bit low-passed
# sensors, 12-bit valve D/A).  The circle starts at x = r: a 2 s septic ramp (ramp_s) takes the reference
# from rest at neutral onto it (all derivatives to jerk continuous).  Paper: max error
# 5 mm with the PID, 1.4 mm with NCFS; gains of Section 5: lambda = 20, phi = 0.1, k = 3
# (the variant ncfs_paper_gains).  No external load.
name: paper_circle
duration_s: 32.0
seed: 1
control_period_s: 0.002
plant: {profile: realistic}
disturbance: none
trajectory: {type: circle, radius_m: 0.1, period_s: 16.0, ramp_s: 2.0}
# The sliding-mode laws' estimators and gains for the rig: config/controllers_rig.yaml (its
# comments hold the reasons and sweeps); the PID is the one tuned in controllers.yaml.
controllers_config: [controllers.yaml, controllers_rig.yaml]
controllers:
  ncfs: {law: ncfs}
  ncfo: {law: ncfo}
  pid: {law: pid}
  # Sec. 5 gains lambda = 20, phi = 0.1, k = 3 with the rig's estimators, no lead, no clamp.
  ncfs_paper_gains:
    law: ncfs
    ncfs: {switching_gain_m_s3: 3.0, boundary_layer_m_s2: 0.1, velocity_lead_s: 0.0, cavitation_clamp_pa: 0.0}
