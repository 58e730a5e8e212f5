# Pi & Wang (2011) Section 5, experiment: rotation psi_x = 2 sin(pi t/8) deg on the
# "realistic" plant; gains of Section 5 for ncfs_paper_gains.  No external load.
name: paper_rot
duration_s: 32.0
seed: 2
control_period_s: 0.002
plant: {profile: realistic}
disturbance: none
trajectory: {type: rot_x, amplitude_deg: 2.0, frequency_hz: 0.0625, ramp_s: 2.0}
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
