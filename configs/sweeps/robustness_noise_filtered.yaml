# Robustness study: the 1 mm sensing noise of robustness_noise.yaml, with the controllers' velocity
# estimate (a backward difference of the measured z) low-pass filtered at 0.1 s instead of raw:
# the raw difference at 10 ms turns 1 mm of noise into 141 mm/s of velocity noise. 200 noise
# seeds (docs/robustness.md; regenerate with scripts/robustness.sh).
name: robustness_noise_filtered
configs: [../sim_pid.yaml, ../sim_smc.yaml, ../sim_fsmfc.yaml, ../sim_fsmfc_damped.yaml]   # one arm per controller: paper values, and the damped F-SMFC
set:                           # for every run, on top of each config
  - run.sample_time_s=0.01     # 10 ms control period: the study (3600 runs) takes minutes on 2 cores
  - integrator.method=rk4      # fixed-step RK4 (the sweep integrator), friction and contact events
  - integrator.rk4_substeps=10 #   resolved on 1 ms substeps
  - noise.std_mm=1.0          # d_s of eq. (3)
  - estimator.filter_time_constant_s=0.1   # first-order filter on the differenced velocity
controller_model: nominal      # controllers keep the nominal b, c, fbar_b of their config (eq. 9, 24)
mode: grid
seeds: {first: 1, count: 200}
