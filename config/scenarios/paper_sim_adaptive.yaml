# paper_sim with an adaptation set-up for the 500 Hz loop (theta1, theta4 adapted; theta2, theta3 fixed; rates and k: docs/FINDINGS.md, "An adaptation set-up for the sampled loop"); ncfs_nominal: the same gains, nominal theta, no adaptation.
name: paper_sim_adaptive
duration_s: 100.0
seed: 0
control_period_s: 0.002
plant: {profile: paper}
disturbance: {kind: paper, onset_s: 60.0, amplitude_n: 2500.0, omega_rad_s: 3.141592653589793}
trajectory: {type: paper_sim, amplitude_m: 0.1, amplitude_deg: 5.0, period_s: 16.0, ramp_s: 2.0}
controllers:
  ncfs:
    law: ncfs
    ncfs: &adaptive
      switching_gain_m_s3: 2.0e4
      boundary_layer_m_s2: 56.0
      adaptation:
        enabled: true
        start_time_s: 40.0
        theta_hat0: [3.0e7, 0.0, 0.05, 3.0]
        theta_before_start: [3.45e7, 0.0, 0.05, 2.45]
        theta_min: [2.0e7, 0.0, 0.03, 1.5]
        theta_max: [5.0e7, 0.2, 0.07, 3.5]
        adapted: [true, false, false, true]
        adaptation_gain: [1.3e10, 1.0, 1000.0, 6.5e-5]
        adaptation_gain_is_inverse: true
  ncfs_nominal:
    law: ncfs
    ncfs:
      switching_gain_m_s3: 2.0e4
      boundary_layer_m_s2: 56.0
      adaptation: {enabled: false, start_time_s: 40.0, theta_hat0: [3.45e7, 0.0, 0.05, 2.45], theta_before_start: []}
  ncfo:
    law: ncfo
    ncfo: *adaptive
