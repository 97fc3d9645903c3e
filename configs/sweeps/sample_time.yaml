# How each controller's tracking depends on the control period (the paper gives none): the
# paper's scenario at 1, 2, 5 and 10 ms, nominal plant, no noise. A grid sweep:
#   duav_run --sweep configs/sweeps/sample_time.yaml
name: sample_time
configs: [../sim_pid.yaml, ../sim_smc.yaml, ../sim_fsmfc.yaml]
set:
  - integrator.method=rk4      # fixed-step RK4, 4 steps per control sample
  - integrator.rk4_substeps=4
mode: grid
seeds: [1]
parameters:
  - {key: run.sample_time_s, values: [0.001, 0.002, 0.005, 0.01]}
