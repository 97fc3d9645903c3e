# Identification of a motor/ESC lag T_m (plant.effects.motor_lag, docs/model.md) beside b, c and
# fbar_b of eq. (1)-(2), on a simulated rig with T_m = 50 ms (duav_run
# --identify=configs/experiments/identify_sim_motor_lag.yaml). T_m enters z nonlinearly: the fit
# is Gauss-Newton on the lagged command (docs/model.md, "Identifying them"). The PRBS's command
# flips carry the information: each delays the response by T_m. Name motor_lag on a rig whose lag
# is far shorter (a few ms) and the fit refuses it, saying why.
config: ../sim_fsmfc.yaml
set:
  - noise.std_mm=0.5
  - integrator.method=rk4
  - integrator.rk4_substeps=4
  - plant.effects.motor_lag.time_constant_s=0.05   # the simulated rig's lag (the truth)

experiment:
  duration_s: 300
  stabiliser: {setpoint_mm: 400, lift_time_s: 30, kp_us_per_mm: 0.5, kd_us_s_per_mm: 10,
               velocity_filter_time_constant_s: 0.5}
  excitation:
    start_s: 40
    prbs: {amplitude_us: 20, bit_time_s: 1.5, order: 9, seed: 1}
    steps: [[0, 0], [100, 8], [180, -8]]

fit:
  friction: estimate
  disturbance_frequencies_rad_s: [1.0]   # sim_fsmfc.yaml's d_sys = 0.5 sin t (eq. 29)
  terms: [motor_lag]
