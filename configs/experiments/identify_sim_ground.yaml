# Identification of the ground effect G(z) = 1 / (1 - (R / 4 (z + h_0))^2) (plant.effects.
# ground_effect, docs/model.md) beside b, c and fbar_b, on a simulated rig with R = 60 mm and
# h_0 = 400 mm (duav_run --identify=configs/experiments/identify_sim_ground.yaml). The effect
# shows only as thrust that changes with height, so the experiment holds four heights down to
# 100 mm above the ground; the stabiliser's integral action holds each despite G. R and h_0 enter
# nonlinearly: the fit is Gauss-Newton (docs/model.md, "Identifying them"). Held at one height
# far from the ground, the same term is refused (G - 1 is then a constant that c absorbs).
#
# Why not the 205-mm duct of Table 5: with the paper's b = 0.0247 mm/s^2 per us the ESC's whole
# range moves z'' by 25 mm/s^2, while R = 205 mm adds g (G - 1) = 98 mm/s^2 already at
# h = 1 m; no height in the rig could be held. R = 60 mm, h_0 = 400 mm keeps G - 1 within the
# ESC's authority (8.8 mm/s^2 at 100 mm, 2.2 mm/s^2 at 600 mm).
config: ../sim_fsmfc.yaml
set:
  - noise.std_mm=0.5
  - integrator.method=rk4
  - integrator.rk4_substeps=4
  - plant.effects.ground_effect.rotor_radius_mm=60        # the simulated rig (the truth)
  - plant.effects.ground_effect.rotor_height_at_z0_mm=400

experiment:
  duration_s: 300
  stabiliser:
    setpoint_mm: 600
    more_setpoints_mm: [350, 200, 100]   # 67.5 s at each, 5-s ramps between them
    transition_s: 5
    lift_time_s: 30
    kp_us_per_mm: 2
    ki_us_per_mm_s: 0.2    # holds each height although the hover command changes with G(z)
    kd_us_s_per_mm: 20
    velocity_filter_time_constant_s: 0.5
  excitation:
    start_s: 30
    prbs: {amplitude_us: 20, bit_time_s: 1.5, order: 9, seed: 1}

fit:
  friction: estimate
  disturbance_frequencies_rad_s: [1.0]   # sim_fsmfc.yaml's d_sys = 0.5 sin t (eq. 29)
  terms: [ground_effect]
