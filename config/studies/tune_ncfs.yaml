# Tuning of NCFS's sliding-mode gains as a study (hexapod_tools.tuning): differential
# evolution over lambda (24), the boundary layer phi and the switching gain k (30), each
# gain set run on the same 8 uncertain plants as tune_pid (paper_sim_nominal for 8 s, the
# load (43) from 4 s): the p95 over the plants of the max leg error, weighted up by the
# valve's saturation, a failed run counting 1 m and a diverged one 1 m + its max error, so
# that gain sets which diverge on some plants (NCFS does with a stiffer oil than modelled)
# are still ranked by how far. The config's gains are run
# on the same plants and are one member of the initial population. Writes
# results/studies/tune_ncfs/proposed_ncfs.yaml; config/controllers.yaml is not touched.
# 9 members x 7 generations + the config's = 64 gain sets x 8 plants: ~510 runs of 8 s.
# python -m hexapod_tools.study_run tune_ncfs --workers 2
name: tune_ncfs
description: >-
  NCFS's lambda, boundary layer and switching gain chosen by differential evolution for
  the p95 over 8 uncertain plants (bulk modulus, payload, load amplitude, command delay)
  of the max leg error in [0, 8] s of paper_sim_nominal, the load from 4 s.
scenario: paper_sim_nominal
controllers: [ncfs]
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
    lambda_1_s: {bounds: [5.0, 80.0], scale: log}
    boundary_layer_m_s2: {bounds: [0.3, 30.0], scale: log}
    switching_gain_m_s3: {bounds: [100.0, 1.0e+4], scale: log}
  objective:
    metric: leg_error_max_m
    percentile: 95
    saturation_weight: 10.0
    failure_penalty_m: 1.0
    diverged_term: penalty_plus_metric
  optimizer:
    method: differential_evolution
    popsize: 3                     # 3 x 3 gains = 9 members
    maxiter: 6
    seed: 0
    start_from_config: true
