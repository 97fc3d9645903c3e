# Reaction-curve tuning (section 3.2, Table 1) on the simulated plant (duav_run
# --tune-zn=configs/experiments/tune_zn_sim.yaml). The plant of eq. (1) is a double integrator
# without an open-loop reaction curve, so the step in tau_u is applied on top of a light PD
# stabiliser (docs/robustness.md and include/duav/tuning.hpp say why and how the gains combine).
config: ../sim_pid.yaml
set:
  - disturbance=[]          # a clean step response; d_sys of eq. (29) would ripple it
  - integrator.method=rk4
  - integrator.rk4_substeps=4

step_test:
  duration_s: 250
  step_time_s: 100          # the vehicle has settled at the setpoint by then
  step_us: 80               # added to tau_u at step_time_s: 80 mm, 10x the friction dead band
  stabiliser:
    setpoint_mm: 300
    lift_time_s: 30
    kp_us_per_mm: 1.0       # static gain of the stabilised vehicle K = 1/kp mm/us
    kd_us_s_per_mm: 15      # damping ratio b kd / (2 sqrt(b kp)) = 1.18: an S-shaped curve
    velocity_filter_time_constant_s: 0.5

fit:
  slope_half_window_s: 1.0  # line fit that finds the steepest point
  baseline_window_s: 10     # z before the step: mean over the last 10 s
  settle_window_s: 20       # final value: mean over the last 20 s
  settled_fraction: 0.05    # the record must be flat to 5 % of the change at its end
