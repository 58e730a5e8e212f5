# Robustness of the paper's three controllers (Pi & Wang 2011: NCFS, NCFO, PID) to the
# true plant moving away from the controllers' nominal model, on paper_sim_nominal
# (reference eq. 42, load disturbance eq. 43 in every actuator from 60 s; the adaptation
# off: the controllers' theta is the nominal plant's). The controllers keep their nominal
# models (config/controllers.yaml); only the simulated plant changes:
# * plant.bulk_modulus_pa: the oil's bulk modulus, 690 MPa +- 30 % (entrained air, temperature);
# * plant.payload_mass_kg: a point mass at the platform's centre, 0-500 kg (its weight and
#   translational inertia; the controllers and NCFO's observer keep the 550 kg platform);
# * disturbance.amplitude_n: eq. (43)'s amplitude, 0-5000 N (the paper: 2500 N);
# * command_delay_s: sample-to-command delay 0-1 ms (transport and compute; the 2 ms
#   period's ZOH otherwise), not compensated.
# 200 Latin-hypercube samples x 3 controllers = 600 runs of 70 s: the 60 s before the
# onset and 10 s (5 periods of the load) after it, instead of the scenario's 100 s, so
# that the study fits under an hour on one worker (40 min, 4 s per run here).
# python -m hexapod_tools.study_run robustness --workers 2
name: robustness
description: >-
  NCFS, NCFO and PID on paper_sim_nominal with the true plant's bulk modulus (+-30 %),
  payload (0-500 kg), load disturbance amplitude (0-5000 N) and sample-to-command delay
  (0-1 ms) drawn by a Latin hypercube; the controllers keep their nominal models.
scenario: paper_sim_nominal
controllers: [ncfs, ncfo, pid]
duration_s: 70.0
samples: 200
seed: 0
sampler: lhs
divergence_bound_m: 0.01           # 10 mm of leg error (nominal: NCFS 0.34, PID 0.82, NCFO 5.7 mm after the onset)
uncertain:
  plant.bulk_modulus_pa: {uniform: [483.0e+6, 897.0e+6]}
  plant.payload_mass_kg: {uniform: [0.0, 500.0]}
  disturbance.amplitude_n: {uniform: [0.0, 5000.0]}
  command_delay_s: {uniform: [0.0, 1.0e-3]}
