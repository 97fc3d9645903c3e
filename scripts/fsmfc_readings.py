#!/usr/bin/env python3
"""The readings of the F-SMFC surface side by side (docs/controllers.md, "Readings of the F-SMFC
surface"): closed-form characteristic polynomials and their roots, alone, behind the 1/(s+1) of
section 4 (actuator or sensor: the same loop polynomial), behind a 50-ms motor lag, and sampled
with a zero-order hold at 1 ms and 10 ms; then duav_run flights of eq. (31) for the printed and
damped F-SMFC, PID and SMC on the committed configs under each placement of the 1/(s+1).

    .venv/bin/python scripts/fsmfc_readings.py [--duav-run build/apps/duav_run] > table.md

Nothing here is fitted: k2 = 12.65 (Table 3's k_M1, the gain at |e| < 3 mm) and lambda from
fsmfc_damping_lambda()'s rule, max(2 sqrt(k2), 2 T_L k2).
"""
from __future__ import annotations

import argparse
import concurrent.futures
import json
import math
import pathlib
import subprocess
import tempfile

import numpy as np

HERE = pathlib.Path(__file__).resolve().parents[1]
K2 = 12.65


def damping_lambda(k2: float, tolerated_lag_s: float) -> float:
    """The rule of include/duav/controller.hpp, fsmfc_damping_lambda()."""
    return max(2.0 * math.sqrt(k2), 2.0 * tolerated_lag_s * k2)


# Each reading linearised at sigma_2 = 0 (phi'(0) = 0, so the reaching term drops out) is the
# state feedback u = -(kp e + kd e') on e'' = u: (name, kp, kd, what it keeps, what it reads as
# a misprint).
READINGS = [
    ("printed", K2, 0.0),
    ("derivative (eq. 17)", 0.0, K2),
    ("damped, T_L = 0 (critical)", K2, damping_lambda(K2, 0.0)),
    ("damped, T_L = 1 s (chosen)", K2, damping_lambda(K2, 1.0)),
]

LAGS = [("alone", 0.0), ("1/(s+1) actuator or sensor", 1.0), ("50-ms motor", 0.05)]


def char_poly(kp: float, kd: float, lag_s: float) -> list[float]:
    """s^2 (T s + 1) + kd s + kp (T = 0: s^2 + kd s + kp)."""
    if lag_s == 0.0:
        return [1.0, kd, kp]
    return [lag_s, 1.0, kd, kp]


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of the Taylor series (no scipy needed)."""
    squarings = 12
    x = a / 2.0**squarings
    e = np.eye(len(a))
    term = np.eye(len(a))
    for i in range(1, 20):
        term = term @ x / i
        e = e + term
    for _ in range(squarings):
        e = e @ e
    return e


def sampled_rates(kp: float, kd: float, lag_s: float, dt: float) -> np.ndarray:
    """Continuous-equivalent poles log(z)/dt of the loop sampled with a ZOH at dt (the command
    computed from the sample and held over the period, as duav's loop does)."""
    if lag_s == 0.0:
        a = np.array([[0.0, 1.0], [0.0, 0.0]])
        b = np.array([0.0, 1.0])
        k = np.array([kp, kd])
    else:
        a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0 / lag_s]])
        b = np.array([0.0, 0.0, 1.0 / lag_s])
        k = np.array([kp, kd, 0.0])
    n = len(a)
    m = np.zeros((n + 1, n + 1))
    m[:n, :n] = a
    m[:n, n] = b
    e = expm(m * dt)
    z = np.linalg.eigvals(e[:n, :n] - np.outer(e[:n, n], k))
    return np.log(z.astype(complex)) / dt


def fmt_roots(roots) -> str:
    out = []
    for r in sorted(roots, key=lambda r: (round(r.real, 6), -r.imag)):
        if abs(r.imag) < 1e-9:
            out.append(f"{r.real:.4g}")
        elif r.imag > 0:
            out.append(f"{r.real:.4g} ± {r.imag:.4g}j")
    return ", ".join(out)


def slowest(roots) -> str:
    worst = max(r.real for r in roots)
    if abs(worst) < 1e-9:
        return "0 (marginal)"
    return f"{worst:+.4g}" + (" **unstable**" if worst > 0 else "")


def pole_table() -> str:
    lines = ["| reading | loop | characteristic polynomial | roots (continuous) | slowest Re, "
             "continuous | at 1 ms | at 10 ms |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, kp, kd in READINGS:
        for lag_name, lag in LAGS:
            p = char_poly(kp, kd, lag)
            roots = np.roots(p)
            poly = " + ".join(f"{c:.4g} s^{len(p) - 1 - i}" if len(p) - 1 - i > 1 else
                              (f"{c:.4g} s" if len(p) - 1 - i == 1 else f"{c:.4g}")
                              for i, c in enumerate(p) if c != 0.0)
            rates = [slowest(sampled_rates(kp, kd, lag, dt)) for dt in (0.001, 0.01)]
            lines.append(f"| {name} | {lag_name} | {poly} | {fmt_roots(roots)} | "
                         f"{slowest(roots)} | {rates[0]} | {rates[1]} |")
    return "\n".join(lines)


# The flights: committed configs, each placement of section 4's 1/(s+1).
CONTROLLERS = [("PID", "sim_pid.yaml"), ("SMC", "sim_smc.yaml"),
               ("F-SMFC printed", "sim_fsmfc.yaml"), ("F-SMFC damped", "sim_fsmfc_damped.yaml")]
PLACEMENTS = ["none", "reference", "actuator", "sensor"]


def fly(duav_run: str, out: pathlib.Path, config: str, sets: list[str]) -> dict:
    args = [duav_run, "--config", str(HERE / "configs" / config), "--output", str(out), "--quiet",
            "--lcm-url", "memq://", "--set", "output.csv=false"]
    for s in sets:
        args += ["--set", s]
    r = subprocess.run(args, capture_output=True, text=True, timeout=600)
    if r.returncode != 0 and not (out / "summary.json").exists():
        raise RuntimeError(f"{config} {sets}: {r.stderr}")
    return json.loads((out / "summary.json").read_text())["metrics"]


def flight_table(duav_run: str, jobs: int) -> str:
    cases = [(label, cfg, pl, dt) for pl in PLACEMENTS for label, cfg in CONTROLLERS
             for dt in (0.001, 0.01)]
    with tempfile.TemporaryDirectory() as tmp, \
            concurrent.futures.ThreadPoolExecutor(jobs) as pool:
        futures = [pool.submit(fly, duav_run, pathlib.Path(tmp) / str(i), cfg,
                               [f"plant.lag.placement={pl}", f"run.sample_time_s={dt}"])
                   for i, (_, cfg, pl, dt) in enumerate(cases)]
        results = [f.result() for f in futures]
    lines = ["| 1/(s+1) placement | sample time | controller | RMSE [mm] | time saturated [s] (share) "
             "| total variation [us] | max \\|e\\| [mm] |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for (label, _, pl, dt), m in zip(cases, results):
        share = 100.0 * m["time_saturated_s"] / m["duration_s"]
        lines.append(f"| {pl} | {dt * 1000:g} ms | {label} | {m['rmse_mm']:.3f} | "
                     f"{m['time_saturated_s']:.2f} ({share:.1f} %) | {m['chattering_us']:.4g} | "
                     f"{m['max_abs_error_mm']:.3f} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duav-run", default=str(HERE / "build" / "apps" / "duav_run"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--poles-only", action="store_true")
    a = ap.parse_args()
    print(f"Linearised loops, k2 = {K2} (Table 3's k_M1):\n")
    print(pole_table())
    if not a.poles_only:
        print("\nFlights of eq. (31), 280 s (configs/sim_*.yaml with plant.lag.placement and "
              "run.sample_time_s set):\n")
        print(flight_table(a.duav_run, a.jobs))


if __name__ == "__main__":
    main()
