# Tuning of the per-leg PID as a study (hexapod_tools.tuning): differential evolution
# over the pid section's kp, ki, kd, derivative filter and velocity feed-forward, each gain
# set run on the same 8 uncertain plants of paper_sim_nominal for 8 s; the objective is
# the p95 over the plants of the max leg error, weighted up by the valve's saturation,
# a failed or diverged run counting 1 m. The plants: the oil's bulk modulus (690 MPa +-30 %),
# a payload of 0-500 kg, the load disturbance (43) with its onset moved to 4 s (so that
# the window holds 4 s of it) and an amplitude of 0-5000 N, and a 0-1 ms sample-to-command
# delay (the controller keeps its nominal model). The config's gains are run on the same
# plants and are one member of the initial population. Writes
# results/studies/tune_pid/proposed_pid.yaml; config/controllers.yaml is not touched.
# 15 members x 10 generations + the config's = 151 gain sets x 8 plants: ~1200 runs of
# 8 s, ~12 min on 2 workers here.
# python -m hexapod_tools.study_run tune_pid --workers 2
name: tune_pid
description: >-
  The PID's kp, ki, kd, derivative filter and velocity feed-forward chosen by differential
  evolution for the p95 over 8 uncertain plants (bulk modulus, payload, load amplitude,
  command delay) of the max leg error in [0, 8] s of paper_sim_nominal, the load from 4 s.
scenario: paper_sim_nominal
controllers: [pid]
duration_s: 8.0
samples: 8
seed: 0
sampler: lhs
divergence_bound_m: 0.01           # 10 mm of leg error
uncertain:
  plant.bulk_modulus_pa: {uniform: [483.0e+6, 897.0e+6]}
  plant.payload_mass_kg: {uniform: [0.0, 500.0]}
  disturbance.amplitude_n: {uniform: [0.0, 5000.0]}
  disturbance.onset_s: {grid: [4.0]}                     # fixed: the load inside the window
  command_delay_s: {uniform: [0.0, 1.0e-3]}
tune:
  gains:
    kp_v_per_m: {bounds: [20.0, 2000.0], scale: log}
    ki_v_per_m_s: {bounds: [1.0e+3, 2.0e+5], scale: log}
    kd_v_s_per_m: {bounds: [0.05, 10.0], scale: log}
    derivative_tau_s: {bounds: [1.0e-3, 0.05], scale: log}
    velocity_ff_gain: {bounds: [0.0, 1.5]}
  objective:
    metric: leg_error_max_m
    percentile: 95
    saturation_weight: 10.0
    failure_penalty_m: 1.0
  optimizer:
    method: differential_evolution
    popsize: 3                     # 3 x 5 gains = 15 members
    maxiter: 9
    seed: 0
    start_from_config: true
