# Classical SMC on the rig (Tran et al. 2021, section 5, Table 5): duav_run --hw DEVICE.
# Units: z in mm, t in s, PWM in microseconds (docs/model.md says why).
name: hw_smc
# The same file without --hw simulates the identical scenario; docs/rig.md compares the two.

run:
  duration_s: 280          # eq. (31) ends at t = 280 s
  sample_time_s: 0.002     # 500 Hz: one SET_PWM + TELEMETRY per tick fits 115200 baud (docs/protocol.md)
  seed: 1                  # seeds the sensing noise d_s
  realtime_factor: 0       # ignored with --hw: the rig always runs in real time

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
  lag:                     # the 1/(s+1) of section 4, here as a prefilter on z_d (not sim_*'s none)
    # reference on the rig, deliberately: without it every corner of eq. (31) kicks the undamped
    # printed F-SMFC (e'' + k_2 e = 0, docs/controllers.md) into a saturated limit cycle, the
    # ESC switching between its PWM limits for most of the run, on a real vehicle; PID and SMC
    # keep the same reference so that the three rig runs compare (docs/rig.md, docs/model.md).
    # The same file without --hw simulates this reading. Or none, actuator, sensor.
    placement: reference
    time_constant_s: 1.0   # T of 1/(T s + 1)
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
  max_rate_us_per_s: 20000 # rig: full range in 50 ms at most, no single-tick jump to full throttle; eq. (31) RMSE unchanged (5000 also costs < 0.02 mm simulated, but slows recovery after late ticks)

estimator:
  velocity: difference     # z' from the measured z, as on the rig; or true_state (simulation only)
  filter_time_constant_s: 0.0

reference:
  type: trapezoid_eq31     # eq. (31)

controller:
  type: smc                # section 3.1
  smc:
    k1_per_s: 0.126        # k_1 of eq. (5), Table 3
    delta1_mm_s2: 0.705    # delta_1 of eq. (9), Table 3 (> 0.5 = max |d_sys| of eq. 29)
    inverse_b_scope: whole_law   # 1/b multiplies the whole of eq. (9) (docs/controllers.md)
    compensate_friction: true

safety:                    # limits that end a run in a controlled descent (docs/rig.md, "Failsafes")
  max_altitude_mm: 750     # below the top of the laser's span (800 mm above ground, Table 5) and the top stop
  max_tracking_error_mm: 100   # ~8x Table 4's RMSE: past this the loop is not tracking, something failed
  max_stale_ticks: 25      # lost link: 25 ticks (50 ms) in a row without telemetry

landing:                   # the controlled descent after every flight and abort (docs/rig.md, "Landing")
  sink_rate_mm_s: 30       # the sink-rate limit
  velocity_gain_us_per_mm_s: 20   # PWM = hover + gain x (-sink_rate - z'), clamped as below
  floor_below_hover_us: 300       # the floor: b x 300 us = 7.4 mm/s^2 down at most
  brake_above_hover_us: 100       # above hover only to brake a sink faster than the limit
  velocity_window_s: 0.2   # z' = difference of the measured altitude over this baseline
  touchdown_altitude_mm: 5 # landed: at or below this ...
  touchdown_time_s: 0.5    # ... for this long; then ESC minimum and DISARM
  max_duration_s: 60       # no touchdown seen by then: DISARM anyway

hardware:                  # the rig (docs/rig.md); validated in every mode, flown by --hw
  baud: 1000000            # 16 MHz / (8 x 2) with U2X: exact on the Mega; 115200 has 2.1 % error
  adc:
    bits: 10               # ATmega2560 ADC
    reference_v: 5.0       # AVcc; measure it on the board for a better z
  laser:                   # Table 5: 200-1000 mm over 0-10 V
    divider_ratio: 0.5     # 10 k + 10 k divider: 0-10 V onto the ADC's 0-5 V (docs/rig.md, "Wiring")
    mm_at_zero_v: 200      # Table 5: the range starts at 200 mm
    mm_per_v: 80           # (1000 - 200) mm / 10 V, Table 5
    ground_distance_mm: 200          # reading with the vehicle on the ground, z = 0 of eq. (30)
    distance_grows_with_altitude: true   # laser under the vehicle, looking up
    output_max_v: 10       # Table 5
  load_cell:               # Table 5: 20 kgf at 10 V
    divider_ratio: 0.5
    kgf_per_v: 2.0         # 20 kgf / 10 V
    zero_v: 0.0            # tare: output with the motor off
    output_max_v: 10
  esc_arming_time_s: 3.0   # ESC: minimum pulse this long before it follows commands
  watchdog_timeout_s: 0.1  # device: no valid frame for 100 ms (50 ticks) -> ESC to minimum, failsafe
  error_storm:             # more than max_errors rejected frames within window_ticks end the run
    max_errors: 20
    window_ticks: 100      # 0.2 s
  realtime_priority: 0     # SCHED_FIFO priority of the control loop, 0 = normal; 80 on the rig PC (docs/rig.md, "Timing")
  spin_wait_us: 300        # spin on the clock for the last 300 us before each tick instead of sleeping: a VM wakes a
                           # sleeper up to ~0.6 ms late at p99, a spin does not; costs 300/2000 = 15 % of one core at
                           # 500 Hz; 0 = sleep to the deadline (docs/rig.md, "Timing")
  handshake:
    timeout_s: 0.5         # per HELLO attempt
    attempts: 6            # the Mega resets when the port opens; its bootloader takes ~1 s

telemetry:
  rate_hz: 100             # LCM messages (and run.lcmlog events) per second; 0 = every tick
  channel_prefix: ""       # "" gives DUAV_STATE, DUAV_COMMAND, ...
  lcm_url: ""              # "" = $LCM_DEFAULT_URL, else LCM's default
  publish: auto            # live only when paced (--realtime, the rig) or a bus is named (docs/telemetry.md)
