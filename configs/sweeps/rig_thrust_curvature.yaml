# What a curved thrust map the controllers do not model does to each of them (docs/model.md,
# "What the rig effects do to each controller"): A(p) = c + b x + a_2 x^2, x = p - 1580 us, with
# eq. (1)'s b and c and a_2 from -2e-5 to +4e-5 mm/s^2 per us^2 (at the ends of the PWM range,
# x = -580 and +420, a_2 = 4e-5 changes z'' by +13 and +7 mm/s^2: a strongly curved ESC and
# propeller); the controllers keep eq. (1).
#   duav_run --sweep configs/sweeps/rig_thrust_curvature.yaml
name: rig_thrust_curvature
configs: [../sim_pid.yaml, ../sim_smc.yaml, ../sim_fsmfc.yaml]
set:
  - run.sample_time_s=0.01
  - integrator.method=rk4
  - integrator.rk4_substeps=10
  - plant.effects.thrust_map.model=quadratic   # eq. (1) + a_2 (p - 1580)^2
controller_model: nominal
mode: grid
seeds: [1]
parameters:
  - {key: plant.effects.thrust_map.curvature_mm_s2_per_us2, values: [-2.0e-5, 0.0, 1.0e-5, 4.0e-5]}
