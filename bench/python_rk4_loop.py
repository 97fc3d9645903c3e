#!/usr/bin/env python3
"""The baseline of issue 2's fixed-step target: a plain-Python RK4 loop of the paper's ZOH
closed loop, the same loop as bench_plant's `hand rk4` row.

Eq. (1) with the held PWM u, z'' = b (u - tau0) + c + 0.5 sin t (eq. 29), no friction, no lag,
stops out of reach; eq. (31) as reference; PID of Table 3 on e = z - z_d with e' = z' - z_d'
from a backward difference of z; PWM clamped to 1000..2000 us; 280 s at 1 ms; one RK4 step per
sample. Prints the CPU time (best of --repeats) and the RMSE, which must equal bench_plant's
`hand rk4 x1` RMSE (11.868599575 mm) to the printed digits: that is the check that both loops
are the same computation, so that the time ratio compares languages, not algorithms.

Usage: .venv/bin/python bench/python_rk4_loop.py [--repeats 5] [--substeps 1]
"""
import argparse
import math
import time

B, C, TAU0 = 0.024674, -0.442705, 1580.0  # eq. (1), eq. (30)
KP, KI, KD = 2.809, 0.118, 4.858  # Table 3
PWM_MIN, PWM_MAX = 1000.0, 2000.0
# Eq. (31) as (t, z) corners; z_d is linear between them.
CORNERS = [(0, 0), (30, 300), (60, 300), (90, 600), (130, 600), (160, 400), (190, 400),
           (220, 200), (250, 200), (280, 0)]


def reference(t, seg):
    """z_d, z_d' at t and the segment index, searched forward from seg (t only grows)."""
    while seg + 1 < len(CORNERS) - 1 and t >= CORNERS[seg + 1][0]:
        seg += 1
    (t0, z0), (t1, z1) = CORNERS[seg], CORNERS[seg + 1]
    if t >= t1:
        return z1, 0.0, seg
    slope = (z1 - z0) / (t1 - t0)
    return z0 + slope * (t - t0), slope, seg


def run(substeps, dt=0.001, duration=280.0):
    n = int(round(duration / dt))
    z = v = 0.0
    last_z = 0.0
    integral = 0.0
    saturation = 0
    seg = 0
    sum_e2 = 0.0
    t_plant = 0.0
    for k in range(n):
        t = k * dt
        zd, zd_dot, seg = reference(t, seg)
        zdot = 0.0 if k == 0 else (z - last_z) / dt
        last_z = z
        e = z - zd
        edot = zdot - zd_dot
        step = e * dt
        if not (saturation * (-KI * step) > 0.0):  # conditional anti-windup
            integral += step
        tau_u = -(KP * e + KI * integral + KD * edot)
        pwm = TAU0 + tau_u
        saturation = 1 if pwm > PWM_MAX else (-1 if pwm < PWM_MIN else 0)
        pwm = min(max(pwm, PWM_MIN), PWM_MAX)
        sum_e2 += e * e
        # RK4 on (z, z') over the sample, u held.
        t_end = (k + 1) * dt
        h = (t_end - t_plant) / substeps
        a0 = B * (pwm - TAU0) + C
        for j in range(substeps):
            ts = t_plant + j * h
            k1z, k1v = v, a0 + 0.5 * math.sin(ts)
            k2z, k2v = v + 0.5 * h * k1v, a0 + 0.5 * math.sin(ts + 0.5 * h)
            k3z, k3v = v + 0.5 * h * k2v, a0 + 0.5 * math.sin(ts + 0.5 * h)
            k4z, k4v = v + h * k3v, a0 + 0.5 * math.sin(ts + h)
            z += h / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z)
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        t_plant = t_end
    return math.sqrt(sum_e2 / n)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--substeps", type=int, default=1)
    args = ap.parse_args()
    best = math.inf
    rmse = None
    for _ in range(args.repeats):
        c0 = time.process_time()
        rmse = run(args.substeps)
        best = min(best, time.process_time() - c0)
    print(f"python rk4 x{args.substeps}: cpu {best:.4f} s (best of {args.repeats}), "
          f"rmse {rmse:.9f} mm")


if __name__ == "__main__":
    main()
