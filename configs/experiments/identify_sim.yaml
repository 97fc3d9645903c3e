# Identification of b, c and fbar_b of eq. (1)-(2) on the simulated plant (duav_run
# --identify=configs/experiments/identify_sim.yaml). The plant, sensor noise, actuator and sample
# time come from the experiment config below; the fit must recover that config's plant values
# (and its disturbance) within its error bars (tests/analysis.cmake checks it).
config: ../sim_fsmfc.yaml
set:                        # sim_fsmfc.yaml keeps the paper's d_sys = 0.5 sin t (eq. 29)
  - noise.std_mm=0.5        # d_s of eq. (3): Gaussian measurement noise, seeded by run.seed
  - integrator.method=rk4   # fixed-step RK4, friction and contact events resolved per substep
  - integrator.rk4_substeps=4

experiment:
  duration_s: 300           # lift-off, then 260 s of excitation
  # prior: {b_mm_s2_per_us: 0.02, c_mm_s2: -0.4}   # hover guess -c/b; default: controller.model
  stabiliser:               # light PD loop that keeps the vehicle inside the rig
    setpoint_mm: 400
    lift_time_s: 30         # ramp from the ground to the setpoint
    kp_us_per_mm: 0.5
    kd_us_s_per_mm: 10
    velocity_filter_time_constant_s: 0.5   # keeps sensor noise out of the command
  excitation:
    start_s: 40             # after the lift-off has settled
    prbs: {amplitude_us: 20, bit_time_s: 1.5, order: 9, seed: 1}   # +-20 us about the hover command
    steps: [[0, 0], [100, 8], [180, -8]]   # [t_s after start_s, offset_us]: slow excursions up and down

fit:
  friction: estimate        # fbar_b of eq. (2) is a parameter; or fixed (friction_force_N)
  velocity_half_window_s: 0.5   # centred line fit that decides the direction of motion
  sign_confidence: 5        # |z'| must exceed 5 standard errors of that estimate ...
  min_speed_mm_s: 0.2       # ... and this speed
  min_stretch_s: 2.0        # shorter one-direction stretches are dropped
  contact_margin_mm: 10     # samples this close to the ground or the top stop are dropped
  disturbance_frequencies_rad_s: [1.0]   # eq. (29)'s 0.5 sin t is fitted too, so it biases nothing
  # Rig effects to fit beside b, c and fbar_b (docs/model.md, "Identifying them"), each refused
  # with the reason when the data cannot identify it; the identify_sim_{drag,ground,motor_lag}
  # experiments excite them:
  # terms: [thrust_curvature, drag_linear, drag_quadratic, ground_effect, motor_lag]
