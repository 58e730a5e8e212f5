# Overrides of controllers.yaml for the sliding-mode laws on the "realistic" plant (the
# experimental rig of Pi & Wang (2011) Sec. 5: 120 Hz valves, seal friction, leakage,
# noisy 16-bit low-passed sensors, 12-bit valve D/A; config/plant.yaml).  Scenarios on
# that plant load `controllers_config: [controllers.yaml, controllers_rig.yaml]`.
# The PID is not touched: it is the one tuned once (controllers.yaml) in every scenario.
# Why these values (sweeps on paper_circle): docs/FINDINGS.md, "Why the gains".

# Velocity from position only (the seal friction biases the force-balance acceleration),
# a separate tracker for that bias.
estimators:
  velocity_uses_acceleration: false
  velocity_bandwidth_hz: 100.0
  acceleration_bias_estimation: true
  acceleration_bias_bandwidth_hz: 100.0
  acceleration_bandwidth_hz: 100.0
  force_rate_bandwidth_hz: 30.0

# Lead over the summed lags of ZOH, valve, anti-alias filter and differentiator (7.6 ms);
# the same k/phi as controllers.yaml with a 3x wider layer (pressure noise); 10 % of the
# cancelled velocity from the reference (kappa = 0.9); clamp at 4 sigma of the pressure
# noise; theta identified off-line (the plant's nominal, with its leakage).
ncfs: &rig
  velocity_lead_s: 0.0076
  measured_velocity_weight: 0.9
  boundary_layer_m_s2: 10.5
  switching_gain_m_s3: 3750.0
  cavitation_clamp_pa: 2.0e4
  adaptation: {theta_before_start: [3.45e7, 6.9e-6, 0.05, 2.45]}
ncfo: *rig
