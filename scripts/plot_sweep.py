#!/usr/bin/env python3
"""Distribution of a metric (RMSE by default) per controller over the runs of a sweep
(`duav_run --sweep`): one histogram per config of the sweep, with the median and the 5th and
95th percentiles marked.

    plot_sweep.py SWEEP_OUT_DIR [--metric rmse_mm] [--output FILE.png]

Reads SWEEP_OUT_DIR/runs.csv; only completed runs are counted.
"""
import argparse
import csv
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

LABELS = {"pid": "PID", "smc": "SMC", "fsmfc": "F-SMFC"}
UNITS = {"rmse_mm": "RMSE [mm]", "mae_mm": "MAE [mm]", "max_abs_error_mm": "max |e| [mm]",
         "iae_mm_s": "IAE [mm s]", "chattering_us": "chattering [µs]",
         "control_effort_us2_s": "control effort [µs² s]"}


def load_runs(out_dir):
    """{arm name: {"controller": ..., "rows": [row, ...]}} in the order of runs.csv."""
    arms = {}
    with open(pathlib.Path(out_dir) / "runs.csv") as f:
        for row in csv.DictReader(f):
            if row["completed"] != "1":
                continue
            arms.setdefault(row["arm"], {"controller": row["controller"], "rows": []})
            arms[row["arm"]]["rows"].append(row)
    return arms


def make_figure(arms, metric="rmse_mm"):
    values = {name: np.array([float(r[metric]) for r in a["rows"]]) for name, a in arms.items()}
    everything = np.concatenate(list(values.values()))
    lo, hi = everything.min(), everything.max()
    if hi == lo:
        lo, hi = lo - 0.5, hi + 0.5
    # Values over more than a decade and a half (a controller that fails next to ones that
    # track) share a logarithmic axis, so that every histogram keeps its shape.
    log = lo > 0 and hi / lo > 30
    bins = np.geomspace(lo, hi, 61) if log else np.linspace(lo, hi, 41)
    fig, axes = plt.subplots(len(arms), 1, figsize=(9, 2.2 + 1.8 * len(arms)), sharex=True,
                             constrained_layout=True, squeeze=False)
    for ax, (name, arm), color in zip(axes[:, 0], arms.items(), ("C0", "C1", "C2", "C3", "C4")):
        v = values[name]
        ax.hist(v, bins=bins, color=color, alpha=0.75)
        p5, p50, p95 = np.percentile(v, [5, 50, 95])
        for x, style in ((p5, ":"), (p50, "-"), (p95, ":")):
            ax.axvline(x, color="k", lw=0.8, ls=style)
        label = LABELS.get(arm["controller"], arm["controller"])
        std = v.std(ddof=1) if v.size > 1 else 0.0
        ax.set_title(f"{label} ({name}): n = {v.size}, mean {v.mean():.3f} ± {std:.3f}, "
                     f"median {p50:.3f}, p5-p95 {p5:.3f}-{p95:.3f}", fontsize=9)
        ax.set_ylabel("runs")
    if log:
        axes[-1, 0].set_xscale("log")
    axes[-1, 0].set_xlabel(UNITS.get(metric, metric) + (" (log scale)" if log else ""))
    return fig


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir")
    parser.add_argument("--metric", default="rmse_mm")
    parser.add_argument("--output", help="figure file (default OUT_DIR/<metric>_distribution.png)")
    args = parser.parse_args()
    arms = load_runs(args.out_dir)
    if not arms:
        raise SystemExit(f"{args.out_dir}/runs.csv has no completed runs")
    fig = make_figure(arms, args.metric)
    output = args.output or str(pathlib.Path(args.out_dir) / f"{args.metric}_distribution.png")
    fig.savefig(output, dpi=110)
    print(output)


if __name__ == "__main__":
    main()
