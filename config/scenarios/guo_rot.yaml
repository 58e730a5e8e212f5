# Pi & Wang (2011) Section 5: psi_x = 0.5 sin(2 pi t) deg (1 Hz), the test compared with
# Guo et al. (2008), on the "realistic" plant.  A 1 s ramp starts it from rest.
name: guo_rot
duration_s: 10.0
seed: 3
control_period_s: 0.002
plant: {profile: realistic}
disturbance: none
trajectory: {type: rot_x, amplitude_deg: 0.5, frequency_hz: 1.0, ramp_s: 1.0}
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
