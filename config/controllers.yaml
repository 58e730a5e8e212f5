# Controller parameters (hexapod_control). Loaded by
# hexapod_control.params.load_controller_config into frozen, validated dataclasses;
# any invalid or unknown entry raises ValueError naming "section.parameter".
# SI units throughout (m, s, Pa, N, V). Equation numbers: Pi & Wang (2011).

# hydraulics: the controller's model of the cylinder (A1, A2, V10, V20, L, P_s, P_r, m)
# is config/table1.yaml's nominal cylinder; a section here would override it.

# Estimators (the rig has no velocity sensor); every bandwidth below Nyquist,
# 0.5 / sample_time_s. Chosen in the closed loop: docs/FINDINGS.md, "Why the gains".
estimators:
  sample_time_s: 0.002              # 500 Hz
  velocity_bandwidth_hz: 60.0       # tracking differentiator on x_L, natural frequency
  velocity_damping: 1.0             # its damping ratio (critically damped)
  acceleration_bandwidth_hz: 200.0  # low-pass on (A1 P1 - A2 P2 - F_d)/m (exact on the paper plant: little filtering)
  force_rate_bandwidth_hz: 150.0    # filtered derivative of F_d (load cell or observer): its lag is a lag in the jerk channel
  velocity_uses_acceleration: true  # (A1 P1 - A2 P2 - F_d)/m drives the velocity tracker (no lag); paper: position only
  acceleration_bias_estimation: true   # 3-state tracker: velocity, acceleration and the force-balance acceleration's bias (docs/FINDINGS.md)

# Nonlinear control with force sensors: the law (23)-(31), adaptation (34)-(38), with
# gains for the sampled 2 ms loop (the paper's k = 1.2, phi = 0.1 are the scenarios'
# variant ncfs_paper_gains). Why these values: docs/FINDINGS.md, "Why the gains".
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
