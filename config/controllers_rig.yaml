# Overrides of controllers.yaml for the sliding-mode laws on the "realistic" plant (the
# experimental rig of Pi & Wang (2011) Sec. 5: 120 Hz valves, seal friction, leakage,
# noisy 16-bit low-passed sensors, 12-bit valve D/A; config/plant.yaml).  Scenarios on
# that plant load `controllers_config: [controllers.yaml, controllers_rig.yaml]`.
# The PID is not touched: it is the one tuned once (controllers.yaml) in every scenario.
# Sweeps below: paper_circle, NCFS, max leg error / max x error over 12 s (the 2 s ramp
# onto the circle included) unless stated; studies of 2026-12-14, in the order made
# (each with the settings above it; the kappa study last, on all of them).

# * The force-balance acceleration (A1 P1 - A2 P2 - F_d)/m is biased by the seal friction
#   the law's model omits (up to ~12 m/s^2), which makes the acceleration-aided velocity
#   useless (velocity bias 2 zeta b / w ~ 30-60 mm/s = 2-4e4 m/s^3 of jerk mismatch) and
#   biases s by ~b (e ~ b / lambda^2 ~ 20 mm): velocity from position only (100 Hz
#   tracking differentiator), and a separate 3-state tracker (100 Hz) estimates the
#   acceleration bias that is subtracted from x_L''.  (4 s circle runs on the earlier
#   12-bit sensors: velocity aided 285 mm (diverges), position-only 26 mm, + bias tracker
#   10/30/60/100/200 Hz: 15/8.5/7.1/6.5/20 mm, with velocity 100 Hz: 5.6 mm.)  On the
#   16-bit sensors the aided tracker (with the bias state, lead 4.45 ms) gives
#   3.7 / 0.91 / 1.8 / 2.5 mm leg at 60 / 100 / 150 / 200 Hz: no better, not used.
#   Lower position-only bandwidths make the cancelled theta1 phi1 x2 lag and go
#   unstable (40 Hz: 89 mm, 20 Hz: 275 mm).
estimators:
  velocity_uses_acceleration: false
  velocity_bandwidth_hz: 100.0
  acceleration_bias_estimation: true
  acceleration_bias_bandwidth_hz: 100.0
  acceleration_bandwidth_hz: 100.0   # 40 / 20 Hz: 1.09 / 1.09 mm leg vs 1.05 (no gain: kept)
  force_rate_bandwidth_hz: 30.0

# * velocity_lead_s: the law cancels theta1 phi1 x2 (~7e5 1/s^2: 1 mm/s of velocity error
#   is 700 m/s^3 of jerk mismatch), so x2 must be the velocity over the interval the
#   command acts, and every lag between the piston and that term counts.  Summed group
#   delays: ZOH mid-point dt/2 = 1.0 ms, valve 2 zeta / w_v = 1.86 ms (120 Hz, 0.7), the
#   DAQ's 100 Hz anti-alias low-pass on the position 1 / w = 1.59 ms, the tracking
#   differentiator 2 zeta / w = 3.18 ms (100 Hz, critically damped): 7.6 ms, predicted
#   with the reference acceleration (noise-free; the estimated x_L'' diverges, 144 mm).
#   Until this study the lead held only the first two (2.9 ms).  Sweep, max leg / x (mm):
#   2.9 ms 2.45 / 5.72, 4.5 ms 1.94 / 3.46, 6.1 ms 1.48 / 2.04, 7.6 ms 1.12 / 1.47,
#   9.0 ms 1.55 / 2.97.  Advancing e, e', e'' by their own sensor/filter lags as well
#   (reference derivatives) changed nothing (1.13 mm leg): only the cancelled term matters.
#   With the true velocity and acceleration (oracle, lead 2.9 ms) the law reaches
#   0.51 mm leg / 0.77 mm x: the remaining gap is the velocity estimate (the true
#   acceleration alone: 0.79 / 1.38).
# * boundary_layer_m_s2 / switching_gain_m_s3: the same k/phi = 357 1/s as controllers.yaml
#   (the sampled s-loop), with a layer 3x wider: the noise on s from the pressures
#   (1.2-1.6 m/s^2 rms, mostly above 40 Hz) kept leaving the 3.5 m/s^2 layer, where the
#   correction stops growing.  x1 / x3 / x10: 1.12 / 1.05 / 1.05 mm leg, after 4 s
#   1.03 / 0.71 / 0.71 mm.
# * measured_velocity_weight kappa = 0.9: 10 % of the cancelled velocity from the reference
#   (desired compensation).  The uncancelled 0.1 theta1 phi1 e' (~7e4 1/s^2) is hydraulic
#   stiffness on the velocity error that the sampled s-loop alone does not give: it
#   rejects the jerk-level mismatch the law does not model (seal friction, the valve's
#   lag), and the estimate's noise enters 0.9-fold.  Sweep, max leg / x (mm): kappa 1
#   1.05 / 1.44, 0.95 0.48 / 0.74, 0.9 0.31 / 0.55, 0.85 0.24 / 0.42, 0.8 0.31 / 0.51,
#   0.75 23.8 / 14.3 (unstable: the residual hydraulic resonance against the valve lag
#   and the 2 ms sampling).  0.9 keeps a margin to that edge; with it, kappa 1 vs 0.9 on
#   plant variants (leg mm): valve 80 Hz 1.29 / 0.52, 200 Hz 1.09 / 0.38, friction x2
#   1.87 / 0.66, leakage x5 1.42 / 0.93, no friction 0.85 / 0.38, seed 7 1.07 / 0.32.
#   On the paper plant (no friction, leakage or valve dynamics, acceleration-aided
#   velocity) kappa < 1 destabilises NCFS (paper_sim_nominal, 100 s: 0.95 -> 35 mm,
#   0.9 -> 411 mm): controllers.yaml keeps the law as printed (kappa = 1).
# * cavitation_clamp_pa 20 kPa = 4 sigma of the 5 kPa pressure noise.
# * theta: identified off-line (paper Sec. 5), i.e. the plant's nominal
#   [beta/m, beta C_t/m, 1/m, beta k_q k_a/m]; adaptation from t = 0 with the paper's
#   rates destroys it here as on paper_sim (25 mm), and it starts at 40 s (after these runs).
# * Not in the paper's law, measured as an option: a friction feed-forward in the jerk from
#   the reference velocity, -(b + F_c/v_c sech^2(x_Ld'/v_c)) x_Ld''/m, gives 0.85 / 1.30 mm
#   with the plant's own b, F_c, v_c (an inverse crime) and 0.92 / 1.35 mm with 70 % of
#   b and F_c and v_c = 2 mm/s (vs 1.05 / 1.44 without).  Not implemented.
ncfs: &rig
  velocity_lead_s: 0.0076
  measured_velocity_weight: 0.9
  boundary_layer_m_s2: 10.5
  switching_gain_m_s3: 3750.0
  cavitation_clamp_pa: 2.0e4
  adaptation: {theta_before_start: [3.45e7, 6.9e-6, 0.05, 2.45]}
ncfo: *rig
