# The 24-run sweep of the cluster tests (tests/integration/cluster/): the paper's three
# controllers on 8 random plants (b and c each within +-20 %), with the shipped configs' 1 ms
# control period, CVODE and the full 280 s scenario. A run costs about 80 ms of CPU, so that an
# array task of 12 runs is still running when test_slurm.py kills it.
name: sweep24
configs: [../../../configs/sim_pid.yaml, ../../../configs/sim_smc.yaml, ../../../configs/sim_fsmfc.yaml]
mode: random
samples: 8
random_seed: 18
parameters:
  - {key: plant.b_mm_s2_per_us, uniform: [0.8, 1.2], relative: true}
  - {key: plant.c_mm_s2, uniform: [0.8, 1.2], relative: true}
