# Robustness study: everything at once: b and c each off by up to +-20 %, fbar_b from 0 to 10x
# nominal, and 1 mm sensing noise; 200 draws, each with its own noise seed, the same for each
# controller (docs/robustness.md; regenerate with scripts/robustness.sh).
name: robustness_combined
configs: [../sim_pid.yaml, ../sim_smc.yaml, ../sim_fsmfc.yaml, ../sim_fsmfc_damped.yaml]   # one arm per controller: paper values, and the damped F-SMFC
set:                           # for every run, on top of each config
  - run.sample_time_s=0.01     # 10 ms control period: the study (3600 runs) takes minutes on 2 cores
  - integrator.method=rk4      # fixed-step RK4 (the sweep integrator), friction and contact events
  - integrator.rk4_substeps=10 #   resolved on 1 ms substeps
  - noise.std_mm=1.0          # d_s of eq. (3)
controller_model: nominal      # controllers keep the nominal b, c, fbar_b of their config (eq. 9, 24)
mode: random
samples: 200
random_seed: 104
parameters:
  - {key: plant.b_mm_s2_per_us, uniform: [0.8, 1.2], relative: true}
  - {key: plant.c_mm_s2, uniform: [0.8, 1.2], relative: true}
  - {key: plant.friction_force_N, uniform: [0.0, 0.005]}
