# Identification of b, c and fbar_b of eq. (1)-(2) on the rig (duav_run
# --identify=configs/experiments/identify_hw.yaml --hw /dev/ttyACM0). Real time: the experiment
# takes duration_s. The link, calibration, PWM range and safety limits come from hw_fsmfc.yaml;
# the prior (hover guess) is its controller model. Try it first against duav_emulator
# (docs/rig.md), which flies the simulated plant behind the real protocol and ADC quantisation.
config: ../hw_fsmfc.yaml

experiment:
  duration_s: 180           # lift-off, then 155 s of excitation
  stabiliser:
    setpoint_mm: 400        # mid-range of the laser (200-1000 mm, Table 5)
    lift_time_s: 20
    kp_us_per_mm: 0.5
    kd_us_s_per_mm: 10
    velocity_filter_time_constant_s: 0.5   # keeps ADC noise out of the command
  excitation:
    start_s: 25
    prbs: {amplitude_us: 20, bit_time_s: 1.5, order: 9, seed: 1}
    steps: [[0, 0], [60, 8], [110, -8]]

fit:
  friction: estimate
  velocity_half_window_s: 0.5
  sign_confidence: 5
  min_speed_mm_s: 0.2
  min_stretch_s: 2.0
  contact_margin_mm: 10
  # Known periodic disturbances, fitted alongside b, c and fbar_b. duav_emulator flies
  # hw_fsmfc.yaml's d_sys = 0.5 sin t (eq. 29); on a real rig list what you know, or [].
  disturbance_frequencies_rad_s: [1.0]
  # Rig effects to fit beside b, c and fbar_b (docs/model.md, "Identifying them"), each refused
  # with the reason when the data cannot identify it; the identify_sim_{drag,ground,motor_lag}
  # experiments excite them:
  # terms: [thrust_curvature, drag_linear, drag_quadratic, ground_effect, motor_lag]
