# Robustness study: the plant's b (eq. 1) off by up to +-20 %, drawn uniformly, while every
# controller keeps its nominal model. 200 draws, the same 200 plants for each controller
# (docs/robustness.md; regenerate with scripts/robustness.sh).
name: robustness_b
configs: [../sim_pid.yaml, ../sim_smc.yaml, ../sim_fsmfc.yaml, ../sim_fsmfc_damped.yaml]   # one arm per controller: paper values, and the damped F-SMFC
set:                           # for every run, on top of each config
  - run.sample_time_s=0.01     # 10 ms control period: the study (3600 runs) takes minutes on 2 cores
  - integrator.method=rk4      # fixed-step RK4 (the sweep integrator), friction and contact events
  - integrator.rk4_substeps=10 #   resolved on 1 ms substeps
controller_model: nominal      # controllers keep the nominal b, c, fbar_b of their config (eq. 9, 24)
mode: random
samples: 200                   # draw i runs with seed i (seeds 1..200; no noise, so the seed is inert)
random_seed: 101               # seeds the draws
parameters:
  - {key: plant.b_mm_s2_per_us, uniform: [0.8, 1.2], relative: true}   # x 0.024674
