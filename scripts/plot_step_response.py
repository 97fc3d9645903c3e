#!/usr/bin/env python3
"""Figure of `duav_run --tune-zn`: the step response, its FOPDT fits (tangent method and least
squares), the tangent at the steepest point, and L and T marked.

    plot_step_response.py OUT_DIR [--output FILE.png]

Reads OUT_DIR/step_response.csv and OUT_DIR/tune_zn.json.
"""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import figure_cli  # noqa: E402


def load(out_dir):
    return figure_cli.load(out_dir, "step_response.csv", "tune_zn.json")


def make_figure(data, summary):
    t = data["t_s"]
    tan = summary["tangent"]
    t_step = summary["step_time_s"]
    fig, ax = plt.subplots(figsize=(10, 5.5), constrained_layout=True)
    ax.plot(t, data["z_mm"], color="0.6", lw=0.7, label="measured z")
    ax.plot(t, data["tangent_fit_mm"], color="C0", lw=1.2, label="FOPDT, tangent method")
    if np.isfinite(data["lsq_fit_mm"]).any():
        ax.plot(t, data["lsq_fit_mm"], color="C3", lw=1.2, ls="--", label="FOPDT, least squares")
    y0 = tan["y0_mm"]
    y_final = y0 + tan["gain_K_mm_per_us"] * summary["step_us"]
    t_l = t_step + tan["delay_L_s"]
    t_t = t_l + tan["time_constant_T_s"]
    ax.plot([t_l, t_t], [y0, y_final], color="C1", lw=1.0, label="tangent at the steepest point")
    ax.plot([tan["inflection_t_s"]], [tan["inflection_z_mm"]], "o", color="C1")
    for x in (t_step, t_l, t_t):
        ax.axvline(x, color="k", lw=0.4, ls=":")
    ax.annotate("", xy=(t_l, y0), xytext=(t_step, y0), arrowprops=dict(arrowstyle="<->"))
    ax.text(0.5 * (t_step + t_l), y0, f" L = {tan['delay_L_s']:.3g} s", va="bottom", ha="center")
    ax.annotate("", xy=(t_t, y_final), xytext=(t_l, y_final), arrowprops=dict(arrowstyle="<->"))
    ax.text(0.5 * (t_l + t_t), y_final, f"T = {tan['time_constant_T_s']:.3g} s", va="bottom",
            ha="center")
    gains = summary["table1"]
    classic = summary["classic_zn_pid_total"]
    ax.text(0.99, 0.03,
            f"Table 1: Kp {gains['kp_us_per_mm']:.4g}, KI {gains['ki_us_per_mm_s']:.4g}, "
            f"KD {gains['kd_us_s_per_mm']:.4g}\n"
            f"classic ZN + stabiliser: Kp {classic['kp_us_per_mm']:.4g}, "
            f"KI {classic['ki_us_per_mm_s']:.4g}, KD {classic['kd_us_s_per_mm']:.4g}",
            transform=ax.transAxes, ha="right", va="bottom", fontsize=8, family="monospace",
            bbox=dict(facecolor="white", alpha=0.8, lw=0))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("altitude z [mm]")
    ax.set_title(f"Reaction curve: τ_u step of {summary['step_us']:g} µs on the stabilised vehicle")
    ax.legend(loc="center right")
    return fig


if __name__ == "__main__":
    figure_cli.main(__doc__, load, make_figure, "step_response.png")
