# F-SMFC with the damped surface reading (docs/controllers.md, "Readings of the F-SMFC surface")
# on the paper's simulation scenario (Tran et al. 2021, section 4). sim_fsmfc.yaml is the printed law.
# Units: z in mm, t in s, PWM in microseconds (docs/model.md says why).
name: sim_fsmfc_damped

run:
  duration_s: 280          # eq. (31) ends at t = 280 s
  sample_time_s: 0.001     # the paper gives none; 1 ms approximates its continuous-time design (docs/model.md)
  seed: 1                  # seeds the sensing noise d_s
  realtime_factor: 0       # 0 = as fast as possible; 1 = wall-clock pace (also --realtime)

output:
  csv: true                # timeseries.csv beside summary.json and run.lcmlog
  csv_decimation: 10       # one CSV row per 10 ms

plant:                     # eq. (1)-(3)
  b_mm_s2_per_us: 0.024674 # b of eq. (1), identified in section 2
  c_mm_s2: -0.442705       # c of eq. (1), identified in section 2
  mass_kg: 2.39            # m, section 4
  friction_force_N: 0.0005 # fbar_b of eq. (2); the paper gives no value (docs/model.md)
  tau_esc0_us: 1580        # tau_ESC(0) of eq. (30): tau_u = tau_ESC - 1580
  ground_z_mm: 0           # the vehicle rests on the ground at z = 0 (eq. 30: z(0) = 0)
  top_stop_z_mm: 1000      # guide-bar top stop (laser range 200-1000 mm, Table 5)
  lag:                     # the 1/(s+1) of section 4; the paper does not say where it sits
    # none: no filter anywhere. Chosen knowing Table 4: PID and SMC land near it, in the paper's
    # order, only without the filter, and an in-loop filter destabilises the printed F-SMFC
    # (docs/model.md, "The 1/(T s + 1) filter"; docs/reproduction.md sweeps every placement).
    # reference: prefilter on z_d, under which the printed F-SMFC tracks smoothly; actuator,
    # sensor: in the loop.
    placement: none
    time_constant_s: 1.0   # T of 1/(T s + 1); unused with placement: none
  initial:                 # eq. (30)
    z_mm: 0
    zdot_mm_s: 0
    pwm_us: 1580

integrator:
  method: cvode            # SUNDIALS CVODE with root finding for friction and contact; or rk4
  rtol: 1.0e-12
  atol: 1.0e-12
  rk4_substeps: 1          # only for method: rk4
  max_step_s: 0            # 0 = no limit

disturbance:               # d_sys(t) of eq. (29): 0.5 sin(t) mm/s^2
  - {type: sine, amplitude_mm_s2: 0.5, frequency_rad_s: 1.0, phase_rad: 0.0}

noise:
  std_mm: 0.0              # d_s of eq. (3), on the measurement only; the paper gives no level

actuator:                  # the command chain: saturation -> rate limit -> finite check
  tau_esc0_us: 1580        # eq. (30)
  pwm_min_us: 1000         # ESC pulse range
  pwm_max_us: 2000
  max_rate_us_per_s: 0     # 0 = no rate limit

estimator:
  velocity: difference     # z' from the measured z, as on the rig; or true_state (simulation only)
  filter_time_constant_s: 0.0

reference:
  type: trapezoid_eq31     # eq. (31)

controller:
  type: fsmfc              # section 3.3
  fsmfc:
    xi2_mm_s: 360          # xi_2 of eq. (19), Table 3
    k2_bounds: [12.5, 13.2]        # eq. (25), Table 3
    delta2_bounds: [0.003, 0.004]  # eq. (26), Table 3
    k2_membership:         # Fig. 6 / Table 3: [left, peak, right] of L, M, H
      - [0, 3, 8]
      - [5, 10, 20]
      - [14, 20, 50]
    k2_outputs: [12.65, 12.92, 13.15]        # k_M of eq. (28), Table 3
    delta2_membership:     # Fig. 7 / Table 3
      - [0, 3, 10]
      - [4, 10, 16]
      - [14, 20, 50]
    delta2_outputs: [0.003, 0.0035, 0.004]   # delta_M of eq. (27): not in the paper, evenly spaced in eq. (26)
    shoulders: true        # first/last membership open-ended, so |e| = 0 and |e| > 50 fire a rule
    fuzzy_input: abs_error # Table 3's breakpoints are all >= 0
    mapping: inverse_dynamics      # tau_u = (tau_v - c - f_b) / b from eq. (1) and (23)
    compensate_friction: true
    surface: damped        # sigma_2 = e2' + lambda e2 + k2 int e2 (Remark 3 Hurwitz); printed: eq. (16) as printed
    tolerated_lag_s: 1.0   # lambda = max(2 sqrt(k2), 2 T k2): critically damped, and Hurwitz behind section 4's 1/(s+1) with gain margin 2

telemetry:
  rate_hz: 100             # LCM messages (and run.lcmlog events) per second; 0 = every tick
  channel_prefix: ""       # "" gives DUAV_STATE, DUAV_COMMAND, ...
  lcm_url: ""              # "" = $LCM_DEFAULT_URL, else LCM's default
  publish: true
