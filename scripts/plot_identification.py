#!/usr/bin/env python3
"""Fit-quality figure of `duav_run --identify`: measured and fitted altitude, the command, the
residuals over time and their distribution against the noise level the fit implies.

    plot_identification.py OUT_DIR [--output FILE.png]

Reads OUT_DIR/identification.csv and OUT_DIR/identification.json.
"""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import figure_cli  # noqa: E402


def load(out_dir):
    return figure_cli.load(out_dir, "identification.csv", "identification.json")


def estimate_text(summary):
    lines = []
    truth = summary.get("truth", {})
    for key, label, unit in (("b_mm_s2_per_us", "b", "mm/s²/µs"), ("c_mm_s2", "c", "mm/s²"),
                             ("friction_accel_mm_s2", "fbar_b/m", "mm/s²")):
        e = summary[key]
        text = f"{label} = {e['value']:.6g} ± {e['std_error']:.2g} {unit}"
        if key in truth:
            t = truth[key]
            z = t["z_score"]
            text += f"   (true {t['true']:.6g}" + (f", {z:+.2f} σ)" if z is not None else ")")
        lines.append(text)
    for h, d in enumerate(summary.get("disturbance", [])):
        for part in ("sine", "cosine"):
            e = d[f"{part}_mm_s2"]
            text = f"d_sys {part[:3]} {d['frequency_rad_s']:g}t = {e['value']:.4g} ± {e['std_error']:.2g} mm/s²"
            td = truth.get("disturbance", [])
            if h < len(td):
                t = td[h][f"{part}_mm_s2"]
                z = t["z_score"]
                text += f"   (true {t['true']:.4g}" + (f", {z:+.2f} σ)" if z is not None else ")")
            lines.append(text)
    lines.append(f"residual {summary['residual_std_mm']:.3g} mm, noise estimate "
                 f"{summary['noise_std_estimate_mm']:.3g} mm, {summary['stretches']} stretches "
                 f"({summary['stretches_up']} up, {summary['stretches_down']} down)")
    return "\n".join(lines)


def make_figure(data, summary):
    t = data["t_s"]
    used = data["stretch"] >= 0
    resid = data["residual_mm"]
    fig, axes = plt.subplots(4, 1, figsize=(10, 11), constrained_layout=True,
                             gridspec_kw={"height_ratios": [3, 1.5, 1.5, 2]})
    ax = axes[0]
    ax.plot(t, data["z_mm"], color="0.6", lw=0.6, label="measured z")
    fit = np.where(used, data["z_fit_mm"], np.nan)
    ax.plot(t, fit, color="C3", lw=1.0, label="fitted z (eq. 1-2, per stretch)")
    ax.set_ylabel("altitude z [mm]")
    ax.set_title("Identification of eq. (1)-(2): fit quality")
    ax.legend(loc="upper left")
    ax.text(0.99, 0.03, estimate_text(summary), transform=ax.transAxes, ha="right", va="bottom",
            fontsize=8, family="monospace", bbox=dict(facecolor="white", alpha=0.8, lw=0))

    ax = axes[1]
    ax.step(t, data["tau_u_us"], where="post", color="C0", lw=0.7)
    ax.set_ylabel("τ_u [µs]")

    ax = axes[2]
    ax.plot(t[used], resid[used], ".", ms=1, color="C2")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_ylabel("residual [mm]")
    ax.set_xlabel("time [s]")

    ax = axes[3]
    r = resid[used & np.isfinite(resid)]
    sigma = summary["residual_std_mm"]
    if r.size and sigma > 0:
        lim = max(4 * sigma, np.abs(r).max())
        ax.hist(r, bins=80, range=(-lim, lim), density=True, color="C2", alpha=0.6,
                label="residuals")
        x = np.linspace(-lim, lim, 400)
        ax.plot(x, np.exp(-0.5 * (x / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi)), color="k",
                lw=1.0, label=f"N(0, {sigma:.3g}²)")
        ax.legend(loc="upper right")
    ax.set_xlabel("residual [mm]")
    ax.set_ylabel("density [1/mm]")
    return fig


if __name__ == "__main__":
    figure_cli.main(__doc__, load, make_figure, "identification.png")
