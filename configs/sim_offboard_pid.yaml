# The paper's simulation scenario (Tran et al. 2021, section 4) flown by an external controller
# over LCM (docs/offboard.md): examples/offboard_pid.py, the Ziegler-Nichols PID of sim_pid.yaml
# in Python. duav starts it for the run (run from the repository root with the venv active).
# Units: z in mm, t in s, PWM in microseconds (docs/model.md says why).
name: sim_offboard_pid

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
  type: external           # another process answers every tick over LCM (docs/offboard.md)
  external:
    command: [python3, examples/offboard_pid.py]   # started per run; [] = attach to one started by hand
    lcm_url: ""            # "" = a private udpm port of this run (ttl=0) when duav starts the command
    channel: DUAV_CONTROL  # inputs; replies on DUAV_CONTROL_REPLY (a per-run suffix when duav starts it)
    timing: auto           # lockstep in simulation, deadline on the rig
    timeout_s: 5           # lockstep: longest wait for one reply (and for the first contact)
    deadline_s: 0          # deadline: reply due this long after the publish; 0 = half a period
    hold_ticks: 10         # ticks without a valid reply that hold the last command; then failsafe landing

telemetry:
  rate_hz: 100             # LCM messages (and run.lcmlog events) per second; 0 = every tick
  channel_prefix: ""       # "" gives DUAV_STATE, DUAV_COMMAND, ...
  lcm_url: ""              # "" = $LCM_DEFAULT_URL, else LCM's default
  publish: true
