# Robustness study, reference point: each controller on the nominal plant, no noise, at the
# study's 10 ms sample time (docs/robustness.md; regenerate with scripts/robustness.sh).
name: robustness_nominal
configs: [../sim_pid.yaml, ../sim_smc.yaml, ../sim_fsmfc.yaml, ../sim_fsmfc_damped.yaml]   # one arm per controller: paper values, and the damped F-SMFC
set:                           # for every run, on top of each config
  - run.sample_time_s=0.01     # 10 ms control period: the study (3600 runs) takes minutes on 2 cores
  - integrator.method=rk4      # fixed-step RK4 (the sweep integrator), friction and contact events
  - integrator.rk4_substeps=10 #   resolved on 1 ms substeps
controller_model: nominal      # controllers keep the nominal b, c, fbar_b of their config (eq. 9, 24)
mode: grid
seeds: [1]
