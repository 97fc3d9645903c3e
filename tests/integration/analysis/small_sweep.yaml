# A small but real sweep for the process-level tests: two controllers, two plants, two noise
# seeds, 20 s of the paper's scenario at 10 ms (8 runs).
name: small
configs: [../../../configs/sim_pid.yaml, ../../../configs/sim_fsmfc.yaml]
set: [run.sample_time_s=0.01, integrator.method=rk4, noise.std_mm=0.5]
mode: grid
seeds: [1, 2]
parameters:
  - {key: plant.b_mm_s2_per_us, values: [0.8, 1.2], relative: true}
