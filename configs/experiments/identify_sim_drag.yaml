# Identification of aerodynamic drag D(z') = k_1 z' + k_2 z'|z'| (plant.effects.drag,
# docs/model.md) beside b, c and fbar_b, on a simulated rig with k_1 = 0.05 1/s and
# k_2 = 1e-3 1/mm (duav_run --identify=configs/experiments/identify_sim_drag.yaml). Quadratic drag
# needs speed: doublets of +-250 us (5 s each way, every 25 s, alternately up and down first) move
# the vehicle at up to about 30 mm/s. Under identify_sim.yaml's light excitation (a few mm/s) the
# same terms are refused: the data cannot fix k_2 across the envelope (fit.envelope_speed_mm_s).
config: ../sim_fsmfc.yaml
set:
  - noise.std_mm=0.5
  - integrator.method=rk4
  - integrator.rk4_substeps=4
  - plant.effects.drag.linear_per_s=0.05        # the simulated rig (the truth)
  - plant.effects.drag.quadratic_per_mm=1.0e-3

experiment:
  duration_s: 300
  stabiliser: {setpoint_mm: 500, lift_time_s: 30, kp_us_per_mm: 0.5, kd_us_s_per_mm: 10,
               velocity_filter_time_constant_s: 0.5}
  excitation:
    start_s: 40
    prbs: {amplitude_us: 20, bit_time_s: 1.5, order: 9, seed: 1}
    # [t_s after start_s, offset_us]: +-250-us doublets
    steps: [[1, 250], [6, -250], [11, 0], [26, -250], [31, 250], [36, 0], [51, 250], [56, -250], [61, 0], [76, -250], [81, 250], [86, 0], [101, 250], [106, -250], [111, 0], [126, -250], [131, 250], [136, 0], [151, 250], [156, -250], [161, 0], [176, -250], [181, 250], [186, 0], [201, 250], [206, -250], [211, 0], [226, -250], [231, 250], [236, 0]]

fit:
  friction: estimate
  disturbance_frequencies_rad_s: [1.0]   # sim_fsmfc.yaml's d_sys = 0.5 sin t (eq. 29)
  terms: [drag_linear, drag_quadratic]
