# Controller parameters (hexapod_control). Loaded by
# hexapod_control.params.load_controller_config into frozen, validated dataclasses;
# any invalid or unknown entry raises ValueError naming "section.parameter".
# SI units throughout (m, s, Pa, N, V). Equation numbers: Pi & Wang (2011).

# hydraulics: the controller's model of the cylinder (A1, A2, V10, V20, L, P_s, P_r, m)
# is config/table1.yaml's nominal cylinder; a section here would override it.

# Estimators (the rig has no velocity sensor). All bandwidths < Nyquist = 0.5/sample_time_s.
# Chosen in the closed loop (hexapod_tools.simulate, paper_sim, paper plant), see the
# ncfs section: the law cancels theta1 phi1 x2 with theta1 phi1 ~ 7e5 1/s^2, so every
# mm/s of velocity error is ~700 m/s^3 of jerk mismatch; the acceleration-aided tracker
# ((A1 P1 - A2 P2 - F_d)/m drives it, no lag) cut the measured mismatch from ~2700 to
# ~40 m/s^3.  The realistic scenarios override these (friction biases that acceleration).
# The bias state (acceleration_bias_estimation; study of 2026-12-15, paper_sim_nominal,
# 100 s): wherever F_d is not the true rod force, (A1 P1 - A2 P2 - F_d)/m is biased, and
# the aided tracker turns a bias b into a velocity bias 2 zeta b / w that the law
# multiplies by theta1 phi1 ~ 7e5 1/s^2.  NCFO's observer (3) leaves ~16 % of the load
# disturbance in its F_d (measured 0.160-0.162 d: the observer and the piston balance
# solve each other), b ~ 20 m/s^2 at 2500 N, ~93 mm/s of velocity bias: without the
# bias state NCFO ran into the end stops within 1 s of the onset (max x 144.5 mm after
# it; divergence from ~35 N of disturbance up) and with it stays bounded (x / y / z
# 1.86 / 2.15 / 3.45 mm after the onset).  NCFS, with the load cell, gains too (before /
# after the onset, x 0.061 / 0.225 -> 0.051 / 0.222 mm, z 0.024 / 0.122 -> 0.013 /
# 0.105 mm).  NCFS and NCFO share every estimator, so both use it.
estimators:
  sample_time_s: 0.002              # 500 Hz
  velocity_bandwidth_hz: 60.0       # tracking differentiator on x_L, natural frequency
  velocity_damping: 1.0             # its damping ratio (critically damped)
  acceleration_bandwidth_hz: 200.0  # low-pass on (A1 P1 - A2 P2 - F_d)/m (exact on the paper plant: little filtering)
  force_rate_bandwidth_hz: 150.0    # filtered derivative of F_d (load cell or observer): its lag is a lag in the jerk channel
  velocity_uses_acceleration: true  # (A1 P1 - A2 P2 - F_d)/m drives the velocity tracker (no lag); paper: position only
  acceleration_bias_estimation: true   # 3-state tracker: velocity, acceleration and the force-balance acceleration's bias (below)

# Nonlinear control with force sensors: the paper's law (23)-(31), (34)-(38); gains
# chosen for the 2 ms ZOH loop (the paper's k = 1.2, phi = 0.1 are the variant
# ncfs_paper_gains of the scenarios).  Reason, measured along paper_sim (nominal theta,
# estimated signals, mismatch d = s' - v from the true states, studies of 2026-12-14):
# * eq. (19) needs k > F = sup |f - f_hat|.  Measured max |d| = 31-48 m/s^3 (paper gains
#   with the default estimators: ~2700 m/s^3), so k = 1.2 (or 3) can never hold s in the
#   layer; k = 1250 m/s^3 exceeds the bound ~25x.
# * inside the layer the s-loop is s' = -(k/phi) s + d, sampled at dt = 2 ms:
#   s_{k+1} ~ (1 - (k/phi) dt) s_k, deadbeat at k/phi = 1/dt = 500 1/s and unstable beyond
#   2/dt.  Runs (4 s, paper plant): k/phi = 20 -> 6 mm, 60 -> 1.9 mm, 100 -> 1.0 mm,
#   150 -> 0.58 mm, 250 -> 0.31 mm, 400 -> 0.17 mm, 600 -> 0.11 mm max leg error;
#   k/phi = 500 would be the deadbeat choice (undisturbed: the smallest error).
#   Residual |s| <= d phi / k.
# * but under the load disturbance the load-cell F_d' closes a loop through the law's own
#   output: the cell answers the leg's own command within a sample (the platform is
#   ~27x the 20 kg piston) and the filtered derivative lags it.  At the deadbeat gain
#   that loop has no margin: at the trajectory's turning points (valve near null, no
#   flow-pressure damping) all legs self-oscillate at ~12.5 Hz, |s| leaves the layer
#   and the error bursts to ~1.5 mm once per 16 s period (not cavitation, not valve
#   saturation: |u| <= 5.3 V; a lag-free F_d' or a lower k/phi removes it).  Measured on
#   paper_sim_nominal with the onset at 12 s, 30 s runs, max leg error before / after the
#   onset (mm), k = 1250: phi 2.5 (k/phi 500) 0.040 / 1.49; 3.0 0.051 / 0.48;
#   3.5 0.062 / 0.38; 4.0 0.073 / 0.44; 5.0 0.100 / 0.58; 7.5 0.19 / 0.96 (k/phi = 500
#   with k = 625 or 2500: 1.19, 1.94).  phi = 3.5 m/s^2 (k/phi = 357 1/s,
#   (k/phi) dt = 0.71) is kept: the margin costs undisturbed accuracy (full 100 s run:
#   0.068 -> 0.095 mm), and removes the bursts (1.58 -> 0.38 mm after the onset).
# * cavitation_clamp_pa: at P_s = 2 MPa a leg extending under tension cavitates
#   (P1 = P_s - (A1/A2)^2 P2 < 0: the anti-cavitation valve holds P1 = 0); the law as
#   printed keeps cancelling A1^2/V1 x2, a stiffness the clamped chamber no longer has,
#   and runs away (NCFS 111 mm within 0.6 s of a 2500 N onset); dropping the clamped
#   chamber's terms from the regressors keeps it at 0.41 mm (threshold 1 kPa; 20 kPa:
#   1.96 mm, 100 kPa: 8.4 mm; 3 s runs, onset 1 s).  The realistic scenarios use 20 kPa
#   (4 sigma of the 5 kPa pressure noise).
# * velocity_lead_s = dt/2: the cancelled term theta1 phi1 x2 is evaluated at the
#   mid-point of the hold interval, predicted with the reference acceleration (ZOH;
#   without it a mismatch theta1 phi1 x_L'' dt/2 ~ 35 m/s^3 remains).
ncfs:
  lambda_1_s: 20.0              # lambda (24), the paper's
  boundary_layer_m_s2: 3.5      # phi (30); paper 0.1
  switching_gain_m_s3: 1250.0   # k (30); paper 1.2 (simulation), 3 (experiment); k/phi = 357 1/s
  u_max_v: 10.0                 # valve input limit, the plant's u_max
  dp_floor_pa: 1.0e4            # floor on the orifice pressure drops in phi4 (g_hat > 0)
  velocity_lead_s: 0.001        # dt/2: ZOH mid-point of theta1 phi1 x2 (0 = the law as printed)
  velocity_lead_source: reference  # x2 + T_lead x_Ld'' (noise-free); "measured" uses the estimated x_L''
  cavitation_clamp_pa: 1.0e3    # chamber at <= 1 kPa: held by the anti-cavitation valve, its terms leave phi1,2,4 (0 = off)
  adaptation:
    enabled: true
    start_time_s: 40.0          # "activated after t = 40 s"
    theta_hat0: [3.0e7, 0.0, 0.05, 3.0]   # the adaptation test's initial estimates, set at start_time_s
    theta_before_start: [3.45e7, 0.0, 0.05, 2.45]  # nominal values before (documented reading, see params.py)
    theta_min: [2.0e7, 0.0, 0.03, 1.5]
    theta_max: [5.0e7, 0.2, 0.07, 3.5]
    adaptation_gain: [1.0e7, 1.0, 1000.0, 1000.0]   # the paper's "adaptation rates"
    adaptation_gain_is_inverse: true  # read as Gamma^-1: theta_hat' = Proj(gain * Y)

# Nonlinear control with the force observer (3): the same law and gains, F_d observed.
ncfo:
  lambda_1_s: 20.0
  boundary_layer_m_s2: 3.5
  switching_gain_m_s3: 1250.0
  u_max_v: 10.0
  dp_floor_pa: 1.0e4
  velocity_lead_s: 0.001
  velocity_lead_source: reference
  cavitation_clamp_pa: 1.0e3
  adaptation:
    enabled: true
    start_time_s: 40.0
    theta_hat0: [3.0e7, 0.0, 0.05, 3.0]
    theta_before_start: [3.45e7, 0.0, 0.05, 2.45]
    theta_min: [2.0e7, 0.0, 0.03, 1.5]
    theta_max: [5.0e7, 0.2, 0.07, 3.5]
    adaptation_gain: [1.0e7, 1.0, 1000.0, 1000.0]
    adaptation_gain_is_inverse: true

# Per-leg PID on e = x_Ld - x_L, tuned in closed loop by scripts/tune_pid.py
# (hexapod_tools.tuning); the same gains in every scenario.
# [tune_pid] tuned by `python scripts/tune_pid.py --scenario paper_sim --window 8 --max-evals 45` on 2026-12-14 17:06 UTC
# [tune_pid] Nelder-Mead, 45 evaluations, window [0, 8] s of paper_sim (undisturbed)
# [tune_pid] cost 0.0301 mm = max leg error x (1 + 10 x saturation fraction); max leg error 0.0301 mm, rms 0.0064 mm, saturation 0.000
pid:
  kp_v_per_m: 205.737
  ki_v_per_m_s: 21757.8
  kd_v_s_per_m: 0.903779
  derivative_tau_s: 0.00855907
  derivative_on: measurement       # measurement | error
  anti_windup: conditional         # conditional | back_calculation
  back_calculation_gain_1_s: 50.0
  u_max_v: 10.0
  velocity_ff_gain: 0.967272  # k_ff, u_ff = k_ff x_Ld' / K_v (0 = off)
  nominal_velocity_gain_m_s_per_v: 0.0176  # K_v = k_q k_a sqrt(P_s/2) / A1
