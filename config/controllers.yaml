# Controller parameters (hexapod_control). Loaded by
# hexapod_control.params.load_controller_config into frozen, validated dataclasses;
# any invalid or unknown entry raises ValueError naming "section.parameter".
# SI units throughout (m, s, Pa, N, V). Equation numbers: Pi & Wang (2011).

# The controller's model of the cylinder. Table 1 values; V10/V20 must match the
# plant's cap_dead_volume_m3/rod_dead_volume_m3 (hexapod_plant PlantParams, 2.0e-4 m^3).
hydraulics:
  cap_area_m2: 4.03e-3          # A1
  rod_area_m2: 2.03e-3          # A2
  cap_dead_volume_m3: 2.0e-4    # V10, V1 = V10 + A1 x_L (7)
  rod_dead_volume_m3: 2.0e-4    # V20, V2 = V20 + A2 (L - x_L) (8)
  stroke_m: 0.5                 # L
  supply_pressure_pa: 2.0e6     # nominal P_s (the measured P_s is used when available)
  return_pressure_pa: 0.0       # P_r
  piston_mass_kg: 20.0          # m

# Estimators (the rig has no velocity sensor). All bandwidths < Nyquist = 0.5/sample_time_s.
estimators:
  sample_time_s: 0.002              # 500 Hz
  velocity_bandwidth_hz: 60.0       # tracking differentiator on x_L, natural frequency
  velocity_damping: 1.0             # its damping ratio (critically damped)
  acceleration_bandwidth_hz: 100.0  # low-pass on (A1 P1 - A2 P2 - F_d)/m
  force_rate_bandwidth_hz: 30.0     # filtered derivative of F_d (load cell or observer)
  velocity_uses_acceleration: false # true: (A1 P1 - A2 P2 - F_d)/m drives the velocity tracker (no lag); paper: position only

# Nonlinear control with force sensors, Section 4 gains.
ncfs:
  lambda_1_s: 20.0              # lambda (24)
  boundary_layer_m_s2: 0.1      # phi (30)
  switching_gain_m_s3: 1.2      # k (30); the experiment (Section 5) used 3
  u_max_v: 10.0                 # valve input limit, the plant's u_max
  dp_floor_pa: 1.0e4            # floor on the orifice pressure drops in phi4 (g_hat > 0)
  adaptation:
    enabled: true
    start_time_s: 40.0          # "activated after t = 40 s"
    theta_hat0: [3.0e7, 0.0, 0.05, 3.0]
    theta_min: [2.0e7, 0.0, 0.03, 1.5]
    theta_max: [5.0e7, 0.2, 0.07, 3.5]
    adaptation_gain: [1.0e7, 1.0, 1000.0, 1000.0]   # the paper's "adaptation rates"
    adaptation_gain_is_inverse: true  # read as Gamma^-1: theta_hat' = Proj(gain * Y)

# Nonlinear control with the force observer (3): same law, F_d observed.
ncfo:
  lambda_1_s: 20.0
  boundary_layer_m_s2: 0.1
  switching_gain_m_s3: 1.2
  u_max_v: 10.0
  dp_floor_pa: 1.0e4
  adaptation:
    enabled: true
    start_time_s: 40.0
    theta_hat0: [3.0e7, 0.0, 0.05, 3.0]
    theta_min: [2.0e7, 0.0, 0.03, 1.5]
    theta_max: [5.0e7, 0.2, 0.07, 3.5]
    adaptation_gain: [1.0e7, 1.0, 1000.0, 1000.0]
    adaptation_gain_is_inverse: true

# Per-leg PID on e = x_Ld - x_L. Placeholder gains: the closed-loop tuning (another
# task) overwrites them.
pid:
  kp_v_per_m: 400.0
  ki_v_per_m_s: 2000.0
  kd_v_s_per_m: 0.0
  derivative_tau_s: 0.005
  derivative_on: measurement       # measurement | error
  anti_windup: conditional         # conditional | back_calculation
  back_calculation_gain_1_s: 50.0
  u_max_v: 10.0
  velocity_ff_gain: 0.0            # k_ff, u_ff = k_ff x_Ld' / K_v (0 = off)
  nominal_velocity_gain_m_s_per_v: 0.0176  # K_v = k_q k_a sqrt(P_s/2) / A1
