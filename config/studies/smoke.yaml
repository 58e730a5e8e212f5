# A quick check of the study machinery: 4 samples x 2 controllers of 2 s of
# paper_sim_nominal (before its load disturbance, which starts at 60 s), the true
# plant's bulk modulus, payload and the sample-to-command delay drawn by a Latin
# hypercube; the controllers keep their nominal models.
# python -m hexapod_tools.study_run smoke --workers 2
name: smoke
description: Smoke test of the study machinery (4 samples x 2 controllers, 2 s each).
scenario: paper_sim_nominal
controllers: [ncfs, pid]
duration_s: 2.0
samples: 4
seed: 0
sampler: lhs
divergence_bound_m: 0.01           # 10 mm of leg error (the nominal runs: < 0.1 mm)
uncertain:
  plant.bulk_modulus_pa: {uniform: [483.0e+6, 897.0e+6]}   # 690 MPa +- 30 %
  plant.payload_mass_kg: {uniform: [0.0, 500.0]}
  command_delay_s: {uniform: [0.0, 1.0e-3]}
