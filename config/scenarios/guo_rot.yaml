# Pi & Wang (2011) Section 5: psi_x = 0.5 sin(2 pi t) deg (1 Hz), the test compared with
# Guo et al. (2008), on the "realistic" plant.  A 1 s ramp starts it from rest.
name: guo_rot
duration_s: 10.0
seed: 3
control_period_s: 0.002
plant: {profile: realistic}
disturbance: none
trajectory: {type: rot_x, amplitude_deg: 0.5, frequency_hz: 1.0, ramp_s: 1.0}
controllers:
  # Realistic plant: the force-balance acceleration (A1 P1 - A2 P2 - F_d)/m is biased by
  # the seal friction the model omits (up to ~12 m/s^2), which makes the
  # acceleration-aided velocity useless (velocity bias 2 zeta b / w ~ 30-60 mm/s =
  # 2-4e4 m/s^3 of jerk mismatch) and biases s by ~b (e ~ b / lambda^2 ~ 20 mm): velocity
  # from position only (100 Hz tracking differentiator), and a separate 3-state
  # tracker (100 Hz) estimates the acceleration bias that is subtracted from x_L''.
  # 4 s circle runs (NCFS max leg error): velocity aided 285 mm (diverges), position-only
  # 26 mm, + bias tracker 10/30/60/100/200 Hz: 15/8.5/7.1/6.5/20 mm, with velocity
  # 100 Hz: 5.6 mm.  Lead = dt/2 (ZOH) + 2 zeta / w_v = 1.86 ms (valve lag).
  # Cavitation threshold 20 kPa = 4 sigma of the 5 kPa pressure noise.  theta: identified off-line (paper Sec. 5),
  # i.e. the plant's nominal [beta/m, beta C_t/m, 1/m, beta k_q k_a/m].
  ncfs:
    law: ncfs
    estimators: &est {velocity_uses_acceleration: false, velocity_bandwidth_hz: 100.0,
                      acceleration_bias_estimation: true, acceleration_bias_bandwidth_hz: 100.0,
                      acceleration_bandwidth_hz: 100.0, force_rate_bandwidth_hz: 30.0}
    ncfs: &sm {velocity_lead_s: 0.0029, cavitation_clamp_pa: 2.0e4, adaptation: {theta_before_start: [3.45e7, 6.9e-6, 0.05, 2.45]}}
  ncfo:
    law: ncfo
    estimators: *est
    ncfo: *sm
  pid: {law: pid}
  ncfs_paper_gains:
    law: ncfs
    estimators: *est
    ncfs: {switching_gain_m_s3: 3.0, boundary_layer_m_s2: 0.1, velocity_lead_s: 0.0, cavitation_clamp_pa: 0.0,
           adaptation: {theta_before_start: [3.45e7, 6.9e-6, 0.05, 2.45]}}
