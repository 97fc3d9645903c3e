#!/usr/bin/env python3
"""The robustness study (configs/sweeps/robustness_*.yaml, 3603 runs, what scripts/robustness.sh
runs) three ways on this machine's cores: in-process threads (duav_run --sweep --threads N),
GNU parallel over the emitted jobs (--emit-jobs | parallel -j N, then --merge), and the
single-node Slurm of the tests (--emit-slurm, every sweep's submit.sh at once, until the last
merge job ends). Reports the wall time and the CPU time of each, per run, and the overhead per
run against the in-process sweep; the ways alternate within each repeat (medians over repeats)
and every way's merged runs.csv must equal the in-process one. CPU time: of every process the
way started (duav_run, parallel), and for Slurm what each task's duav_run reports (the daemons
and merges are not counted). A benchmark, not a test.

    .venv/bin/python bench/bench_cluster.py [--repeats 3] [--chunk-size 5000] [--threads 2]
                                            [--sweeps nominal,b] [--ways in-process,slurm]
                                            [--build build]

Needs root for the Slurm daemons (without it the Slurm column is skipped) and GNU parallel.
"""
import argparse
from contextlib import nullcontext
import os
import pathlib
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

SOURCE = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(SOURCE / "tests" / "integration" / "cluster"))
from single_node_slurm import Unavailable, single_node_slurm  # noqa: E402

SCENARIOS = ["nominal", "b", "c", "friction", "noise", "noise_filtered", "combined"]


def sh(cmd, env=None):
    r = subprocess.run(cmd, shell=True, capture_output=True, text=True, env=env)
    if r.returncode != 0:
        raise SystemExit(f"{cmd}: exit {r.returncode}\n{r.stderr[-2000:]}")
    return r.stdout


def in_process(duav, sweeps, out, threads, **_):
    for s in sweeps:
        sh(f"{duav} --sweep {s} --threads {threads} --output {out / s.stem} --quiet")


def parallel(duav, sweeps, out, threads, **_):
    out.mkdir(parents=True, exist_ok=True)
    emit = "; ".join(f"{duav} --sweep {s} --emit-jobs --output {out / s.stem} --quiet"
                     for s in sweeps)
    sh(f"({emit}) | parallel -j {threads} --joblog {out}/joblog --resume")
    for s in sweeps:
        sh(f"{duav} --sweep {s} --merge {out / s.stem}/jobs --output {out / s.stem} --quiet")


def slurm(duav, sweeps, out, threads, cluster, chunk, **_):
    # Emitting writes scripts only (no run): part of the set-up, as submitting is.
    merges = []
    for s in sweeps:
        sh(f"{duav} --sweep {s} --emit-slurm --chunk-size {chunk} --output {out / s.stem} --quiet")
    start = time.monotonic()
    for s in sweeps:
        line = sh(f"bash {out / s.stem}/slurm/submit.sh", env=cluster.env)
        merges.append(re.search(r"merge job (\d+)", line).group(1))
    for m in merges:
        state = cluster.wait_done(m, timeout=24 * 3600)
        if state != {m: "COMPLETED"}:
            raise SystemExit(f"merge job {m}: {state}\n{cluster.logs()}")
    wall = time.monotonic() - start
    # The tasks are slurmd's processes, not ours: their CPU time is what each task printed.
    cpu = sum(float(x) for log in out.glob("*/slurm/logs/task-*.out")
              for x in re.findall(r"([0-9.]+) s of CPU since duav_run started", log.read_text()))
    return wall, cpu


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", default=os.environ.get("DUAV_BUILD_DIR", str(SOURCE / "build")))
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--chunk-size", type=int, default=5000, help="runs per array task (5000: "
                    "duav_run's default)")
    ap.add_argument("--sweeps", default=",".join(SCENARIOS))
    ap.add_argument("--ways", default="in-process,parallel,slurm",
                    help="which of in-process, parallel, slurm (in-process always runs: the "
                         "reference every other way's runs.csv must equal)")
    args = ap.parse_args()
    duav = pathlib.Path(args.build) / "apps" / "duav_run"
    sweeps = [SOURCE / "configs" / "sweeps" / f"robustness_{n}.yaml" for n in args.sweeps.split(",")]
    if not shutil.which("parallel"):
        raise SystemExit("GNU parallel is missing (scripts/setup.sh installs it)")
    runs = 0
    for s in sweeps:
        runs += len(sh(f"{duav} --sweep {s} --emit-jobs --output /nonexistent --quiet").splitlines())
    print(f"{runs} runs ({', '.join(s.stem for s in sweeps)}), {args.threads} workers, "
          f"Slurm chunks of {args.chunk_size}; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    methods = {"in-process": in_process, "GNU parallel": parallel, "Slurm": slurm}
    ways = set(args.ways.split(",")) | {"in-process"}
    for name, key in (("GNU parallel", "parallel"), ("Slurm", "slurm")):
        if key not in ways:
            del methods[name]
    times = {m: [] for m in methods}
    cpus = {m: [] for m in methods}
    with tempfile.TemporaryDirectory(prefix="duav-bench-cluster-") as tmp, \
            (contextlib_or_none() if "Slurm" in methods else nullcontext()) as cluster:
        if cluster is None and "Slurm" in methods:
            del methods["Slurm"], times["Slurm"]
        for rep in range(args.repeats):
            order = list(methods)
            order = order[rep % len(order):] + order[:rep % len(order)]  # rotate: interleaved
            outs = {}
            for m in order:
                out = pathlib.Path(tmp) / f"{rep}-{m.replace(' ', '_')}"
                load = os.getloadavg()[0]
                t0, c0 = time.monotonic(), children_cpu()
                t = methods[m](duav, sweeps, out, args.threads, cluster=cluster,
                               chunk=args.chunk_size)
                wall, cpu = t if t is not None else (time.monotonic() - t0, children_cpu() - c0)
                times[m].append(wall)
                cpus[m].append(cpu)
                outs[m] = out
                print(f"  repeat {rep + 1}: {m:13s} {wall:8.1f} s wall, {cpu:7.1f} s CPU  "
                      f"(load average before {load:.1f})", flush=True)
            for m in outs:  # every way gives the same runs
                for s in sweeps:
                    a = (outs["in-process"] / s.stem / "runs.csv").read_bytes()
                    if (outs[m] / s.stem / "runs.csv").read_bytes() != a:
                        raise SystemExit(f"{m}: {s.stem}/runs.csv differs from the in-process one")
            for m in outs:
                shutil.rmtree(outs[m], ignore_errors=True)
    base = statistics.median(times["in-process"])
    base_cpu = statistics.median(cpus["in-process"])
    print(f"\n| way | wall (median of {args.repeats}) | per run | overhead per run | "
          "CPU per run | CPU overhead per run |")
    print("| --- | --- | --- | --- | --- | --- |")
    for m, ts in times.items():
        w, c = statistics.median(ts), statistics.median(cpus[m])
        ref = m == "in-process"
        print(f"| {m} | {w:.1f} s | {w / runs * 1000:.1f} ms | "
              f"{'-' if ref else f'{(w - base) / runs * 1000:+.1f} ms'} | "
              f"{c / runs * 1000:.1f} ms | "
              f"{'-' if ref else f'{(c - base_cpu) / runs * 1000:+.1f} ms'} |")


class contextlib_or_none:
    """single_node_slurm(), or None (with the reason printed) where it cannot run."""

    def __enter__(self):
        try:
            self._cm = single_node_slurm()
            return self._cm.__enter__()
        except Unavailable as e:
            print(f"Slurm skipped: {e}")
            self._cm = None
            return None

    def __exit__(self, *exc):
        return self._cm.__exit__(*exc) if self._cm else False


if __name__ == "__main__":
    main()
