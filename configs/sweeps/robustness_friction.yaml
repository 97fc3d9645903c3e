# Robustness study: the Coulomb friction fbar_b of eq. (2), which the paper never gives, drawn
# uniformly from 0 to 10x duav's default 0.0005 N, while the controllers compensate the nominal
# 0.0005 N. 200 draws, the same for each controller (docs/robustness.md; scripts/robustness.sh).
name: robustness_friction
configs: [../sim_pid.yaml, ../sim_smc.yaml, ../sim_fsmfc.yaml, ../sim_fsmfc_damped.yaml]   # one arm per controller: paper values, and the damped F-SMFC
set:                           # for every run, on top of each config
  - run.sample_time_s=0.01     # 10 ms control period: the study (3600 runs) takes minutes on 2 cores
  - integrator.method=rk4      # fixed-step RK4 (the sweep integrator), friction and contact events
  - integrator.rk4_substeps=10 #   resolved on 1 ms substeps
controller_model: nominal      # controllers keep the nominal b, c, fbar_b of their config (eq. 9, 24)
mode: random
samples: 200
random_seed: 103
parameters:
  - {key: plant.friction_force_N, uniform: [0.0, 0.005]}   # N; 0.005 N / 2.39 kg = 2.09 mm/s^2
