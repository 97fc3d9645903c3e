# What a motor/ESC lag the controllers do not model does to each of them (docs/model.md, "What the
# rig effects do to each controller"): the paper's scenario with a first-order motor lag
# T_m p' = u - p (plant.effects.motor_lag) of 10 to 200 ms; the controllers keep eq. (1).
#   duav_run --sweep configs/sweeps/rig_motor_lag.yaml
name: rig_motor_lag
configs: [../sim_pid.yaml, ../sim_smc.yaml, ../sim_fsmfc.yaml]
set:
  - run.sample_time_s=0.01     # 10 ms control period, as the robustness study (docs/robustness.md)
  - integrator.method=rk4      # fixed-step RK4 on 1 ms substeps
  - integrator.rk4_substeps=10
controller_model: nominal
mode: grid
seeds: [1]
parameters:
  - {key: plant.effects.motor_lag.time_constant_s, values: [0.01, 0.05, 0.1, 0.2]}
