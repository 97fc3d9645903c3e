#!/usr/bin/env python3
"""duav_run with its defaults against the same run writing no CSV and publishing nothing
(`--set output.csv=false --set telemetry.publish=false`; run.lcmlog and summary.json are written by
both), back to back: N pairs, the order alternating from pair to pair, each run a fresh process.
Prints the median wall time and process CPU time (user + system, every thread) of each variant
and the median over the pairs of the ratio defaults / without, the figure of issue 16's goal
(at most 1.5x).

    .venv/bin/python bench/bench_duav_run.py build/apps/duav_run [--pairs 21] [--config FILE]

With --integrators cvode,rk4,arkode the variants are instead the same run (defaults) under each
`integrator.method`, in a rotating order; the ratios are to the first one.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import resource
import statistics
import subprocess
import sys
import tempfile
import time

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[1]


def timed(argv) -> tuple[float, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"{' '.join(map(str, argv))} exited {done.returncode}: {done.stderr}")
    if done.stderr:
        print(f"  (stderr: {done.stderr.strip()})", file=sys.stderr)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("duav_run")
    parser.add_argument("--pairs", type=int, default=21)
    parser.add_argument("--config", default=str(SOURCE_DIR / "configs" / "sim_pid.yaml"))
    parser.add_argument("--integrators", help="comma list of integrator.method values to compare")
    args = parser.parse_args()
    env_url = os.environ.get("LCM_DEFAULT_URL")
    with tempfile.TemporaryDirectory(prefix="duav_bench_run_") as tmp:
        variants = {
            "defaults": [args.duav_run, "--config", args.config, "--quiet", "-o", f"{tmp}/a"],
            "no CSV, no bus": [args.duav_run, "--config", args.config, "--quiet", "-o", f"{tmp}/b",
                               "--set", "output.csv=false", "--set", "telemetry.publish=false"],
        }
        if args.integrators:
            variants = {m: [args.duav_run, "--config", args.config, "--quiet", "-o", f"{tmp}/{m}",
                            "--set", f"integrator.method={m}"]
                        for m in args.integrators.split(",")}
        names = list(variants)
        timed(variants[names[0]])  # warm the page cache and the binary
        wall = {n: [] for n in names}
        cpu = {n: [] for n in names}
        ratios = {n: [] for n in names[1:]}
        cpu_ratios = {n: [] for n in names[1:]}
        for pair in range(args.pairs):
            k = pair % len(names)
            order = names[k:] + names[:k] if pair % 2 == 0 else (names[k:] + names[:k])[::-1]
            for n in order:
                w, c = timed(variants[n])
                wall[n].append(w)
                cpu[n].append(c)
            for n in names[1:]:
                ratios[n].append(wall[names[0]][-1] / wall[n][-1])
                cpu_ratios[n].append(cpu[names[0]][-1] / cpu[n][-1])
    load = os.getloadavg()[0]
    print(f"{args.config}, {args.pairs} interleaved pairs, load {load:.1f}"
          f"{', LCM_DEFAULT_URL=' + env_url if env_url else ''}")
    for n in names:
        q = statistics.quantiles(wall[n], n=4)
        print(f"  {n:16s} wall {statistics.median(wall[n]):.3f} s [{q[0]:.3f}, {q[2]:.3f}]"
              f"  CPU {statistics.median(cpu[n]):.3f} s")
    for n in names[1:]:
        q = statistics.quantiles(ratios[n], n=4)
        print(f"  ratio {names[0]} / {n}: wall {statistics.median(ratios[n]):.2f}x "
              f"[{q[0]:.2f}, {q[2]:.2f}], CPU {statistics.median(cpu_ratios[n]):.2f}x "
              f"(median [quartiles] of the per-pair ratios)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
