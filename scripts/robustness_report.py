#!/usr/bin/env python3
"""Writes docs/robustness.md and its figures from the robustness sweeps (scripts/robustness.sh
runs them first):

    robustness_report.py OUT_DIR [--doc docs/robustness.md] [--img docs/img]

OUT_DIR holds one folder per scenario (nominal, b, c, friction, noise, noise_filtered, combined),
each the output of `duav_run --sweep configs/sweeps/robustness_<scenario>.yaml`. Every number in
the report is computed here from those runs and from the configs; nothing is typed in.
"""
import argparse
import csv
import json
import os
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(SOURCE_DIR / "scripts"))
import plot_sweep  # noqa: E402

# The paper's three laws as printed, then the damped F-SMFC (docs/controllers.md, "Readings of
# the F-SMFC surface"), which the paper's claims about "F-SMFC" below are not judged on.
PAPER_CONTROLLERS = [("sim_pid", "PID"), ("sim_smc", "SMC"), ("sim_fsmfc", "F-SMFC")]
CONTROLLERS = PAPER_CONTROLLERS + [("sim_fsmfc_damped", "F-SMFC damped")]
COLORS = {"sim_pid": "C0", "sim_smc": "C1", "sim_fsmfc": "C2", "sim_fsmfc_damped": "C3"}
SCENARIOS = [
    ("b", "b ±20 %", "plant b of eq. (1) drawn from U(0.8, 1.2) × 0.024674 mm/s²/µs"),
    ("c", "c ±20 %", "plant c of eq. (1) drawn from U(0.8, 1.2) × (-0.442705) mm/s²"),
    ("friction", "friction", "plant fbar_b of eq. (2) drawn from U(0, 0.005) N (0 to 10× duav's 0.0005 N)"),
    ("noise", "noise", "1 mm Gaussian sensing noise d_s of eq. (3), 200 seeds, raw differenced velocity"),
    ("noise_filtered", "noise, filtered z'",
     "the same noise, velocity estimate low-pass filtered at 0.1 s (estimator.filter_time_constant_s)"),
    ("combined", "combined", "b and c ±20 %, fbar_b 0-0.005 N and 1 mm noise at once (raw velocity)"),
]
PARAM_AXES = {"b": ("plant.b_mm_s2_per_us", 1 / 0.024674, "b / b_nominal"),
              "c": ("plant.c_mm_s2", 1 / -0.442705, "c / c_nominal"),
              "friction": ("plant.friction_force_N", 1.0, "fbar_b [N]")}


def load(out_dir, scenario):
    folder = pathlib.Path(out_dir) / scenario
    rows = list(csv.DictReader(open(folder / "runs.csv")))
    sweep = json.loads((folder / "sweep.json").read_text())
    return rows, sweep


def values(rows, arm, metric="rmse_mm"):
    return np.array([float(r[metric]) for r in rows if r["arm"] == arm and r["completed"] == "1"])


def config_value(name, dotted, default):
    node = yaml.safe_load((SOURCE_DIR / "configs" / name).read_text())
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return default
        node = node[part]
    return node


def claim(condition, sentence):
    """A qualitative sentence of the report, printed only while the runs support it."""
    if not condition:
        sys.exit("robustness_report: the runs no longer support: " + sentence[:300]
                 + "\n  revise the text in scripts/robustness_report.py")
    return sentence


def fmt(x, digits=2):
    return f"{x:.{digits}f}"


def results_table(data, nominal):
    lines = ["| scenario | controller | runs | nominal | mean ± std | p5 | median | p95 | max | "
             "worst vs nominal | median time saturated [s] |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for key, label, _ in SCENARIOS:
        rows = data[key][0]
        for arm, name in CONTROLLERS:
            v = values(rows, arm)
            sat = values(rows, arm, "time_saturated_s")
            n_all = sum(1 for r in rows if r["arm"] == arm)
            p5, p50, p95 = np.percentile(v, [5, 50, 95])
            worst = (v.max() / nominal[arm] - 1) * 100
            lines.append(
                f"| {label} | {name} | {v.size}/{n_all} | {fmt(nominal[arm])} | {fmt(v.mean())} ± "
                f"{fmt(v.std(ddof=1))} | {fmt(p5)} | {fmt(p50)} | {fmt(p95)} | {fmt(v.max())} | "
                f"{worst:+.0f} % | {np.median(sat):.0f} |")
    return "\n".join(lines)


def figure_boxes(data, nominal, path):
    fig, axes = plt.subplots(1, len(SCENARIOS), figsize=(16, 4.8), sharey=True,
                             constrained_layout=True)
    for ax, (key, label, _) in zip(axes, SCENARIOS):
        rows = data[key][0]
        series = [values(rows, arm) for arm, _ in CONTROLLERS]
        box = ax.boxplot(series, whis=(5, 95), showfliers=True, patch_artist=True,
                         flierprops=dict(markersize=2))
        for patch, (arm, _) in zip(box["boxes"], CONTROLLERS):
            patch.set_facecolor(COLORS[arm])
            patch.set_alpha(0.6)
        for i, (arm, _) in enumerate(CONTROLLERS, start=1):
            ax.plot([i - 0.4, i + 0.4], [nominal[arm]] * 2, color="k", lw=1.0, ls="--")
        ax.set_xticks(range(1, len(CONTROLLERS) + 1), [n for _, n in CONTROLLERS])
        ax.set_title(label)
        ax.set_yscale("log")
        ax.grid(axis="y", which="both", alpha=0.3)
    axes[0].set_ylabel("RMSE [mm] (log scale)")
    fig.suptitle("RMSE over 200 draws per scenario (box: quartiles, whiskers: p5-p95; dashed: nominal)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_sensitivity(data, nominal, path):
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), constrained_layout=True)
    for ax, key in zip(axes, ("b", "c", "friction")):
        column, scale, xlabel = PARAM_AXES[key]
        rows = data[key][0]
        for arm, name in CONTROLLERS:
            sel = [r for r in rows if r["arm"] == arm and r["completed"] == "1"]
            x = np.array([float(r[column]) * scale for r in sel])
            y = np.array([float(r["rmse_mm"]) for r in sel])
            ax.plot(x, y, ".", ms=4, color=COLORS[arm], label=name)
        ax.set_xlabel(xlabel)
        ax.set_yscale("log")
        ax.grid(which="both", alpha=0.3)
        ax.set_title(dict(SCENARIOS_BY_KEY)[key])
    axes[0].set_ylabel("RMSE [mm] (log scale)")
    axes[0].legend()
    fig.suptitle("RMSE against the perturbed plant parameter (controllers keep the nominal model)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


SCENARIOS_BY_KEY = [(k, label) for k, label, _ in SCENARIOS]


def reference_rms():
    # RMS of eq. (31) itself: what the RMSE is when the vehicle stays on the ground.
    t = np.arange(0.0, 280.0, 0.001)
    zd = np.interp(t, [0, 30, 60, 90, 130, 160, 190, 220, 250, 280],
                   [0, 300, 300, 600, 600, 400, 400, 200, 200, 0])
    return float(np.sqrt(np.mean(zd ** 2)))


def smc_friction_threshold():
    # The sliding condition of eq. (12) holds while the unmodelled friction |F - F_nominal| stays
    # below delta_1 (eq. 9 compensates the nominal F only): F* = F_nominal + delta_1.
    delta1 = float(config_value("sim_smc.yaml", "controller.smc.delta1_mm_s2", 0.705))
    friction = float(config_value("sim_smc.yaml", "plant.friction_force_N", 0.0005))
    mass = float(config_value("sim_smc.yaml", "plant.mass_kg", 2.39))
    f_nominal = 1000 * friction / mass
    return delta1, f_nominal, (f_nominal + delta1) * mass / 1000, mass


def findings(data, nominal, nominal_sat):
    out = []
    # b and c: spread of each controller.
    def spread(key):
        rows = data[key][0]
        parts = []
        for arm, name in CONTROLLERS:
            v = values(rows, arm)
            parts.append(f"{name} {fmt(v.min())}-{fmt(v.max())} mm "
                         f"({(v.max() / nominal[arm] - 1) * 100:+.0f} % worst)")
        return f"- **{dict(SCENARIOS_BY_KEY)[key]}**: RMSE ranges " + "; ".join(parts) + "."

    sat = nominal_sat["sim_fsmfc"]
    out.append(claim(
        sat > 100.0 and nominal_sat["sim_pid"] < 1.0 and nominal_sat["sim_smc"] < 1.0,
        f"- **F-SMFC on the nominal plant is already a limit cycle.** With the configs' reading "
        f"of the 1/(s+1) (none, docs/model.md) every corner of eq. (31) kicks the printed law's "
        f"undamped error dynamics (docs/controllers.md, \"Stability of F-SMFC as printed\"), "
        f"and at this study's 10 ms it spends {sat:.0f} of 280 s at the PWM limits (PID and SMC: "
        f"{nominal_sat['sim_pid']:.0f} and {nominal_sat['sim_smc']:.0f} s). Its nominal "
        f"{fmt(nominal['sim_fsmfc'])} mm is one point of a response that jumps by several mm "
        f"with any change (docs/reproduction.md), so its \"worst vs nominal\" below measures "
        f"that spread as much as robustness."))
    out.append(spread("b"))
    # Direction of the b sensitivity for F-SMFC.
    rows = data["b"][0]
    sel = [r for r in rows if r["arm"] == "sim_fsmfc"]
    factor = np.array([float(r["plant.b_mm_s2_per_us"]) / 0.024674 for r in sel])
    rmse = np.array([float(r["rmse_mm"]) for r in sel])
    low, high = rmse[factor < 0.9], rmse[factor > 1.1]
    out.append(
        f"  F-SMFC maps its virtual input through the nominal b (tau_u = (tau_v - c - f_b)/b, "
        f"eq. 24 with the inverse of eq. 1), so a plant b off by a factor r scales every gain of "
        f"eq. (24) by r and leaves (1 - r) c as an unmodelled constant acceleration. Its median RMSE "
        f"is {fmt(np.median(low))} mm for r < 0.9 and {fmt(np.median(high))} mm for r > 1.1, against "
        f"{fmt(nominal['sim_fsmfc'])} mm nominal, but the spread is erratic rather than monotonic in "
        f"r: where the limit cycle settles depends on the loop gain, as on every other change.")
    out.append(spread("c"))
    # Friction and the SMC threshold.
    delta1, f_nominal, threshold_N, mass = smc_friction_threshold()
    rows = data["friction"][0]
    sel = [r for r in rows if r["arm"] == "sim_smc"]
    fr = np.array([float(r["plant.friction_force_N"]) for r in sel])
    e = np.array([float(r["rmse_mm"]) for r in sel])
    below, above = e[fr < threshold_N], e[fr >= threshold_N]
    fsmfc = values(rows, "sim_fsmfc")
    pid = values(rows, "sim_pid")
    friction_N = f_nominal * mass / 1000
    fs_sel = [r for r in rows if r["arm"] == "sim_fsmfc" and r["completed"] == "1"]
    fs_fr = np.array([float(r["plant.friction_force_N"]) for r in fs_sel])
    fs_e = np.array([float(r["rmse_mm"]) for r in fs_sel])
    fs_low, fs_high = fs_e[fs_fr < friction_N], fs_e[fs_fr >= friction_N]
    out.append(
        f"- **friction**: SMC compensates the nominal f̄_b/m = {f_nominal:.3f} mm/s² and its "
        f"switching gain δ_1 = {delta1} mm/s² covers the rest only while the true friction stays "
        f"below {threshold_N * 1000:.2f} mN (= ({f_nominal:.3f} + {delta1}) mm/s² × {mass} kg): "
        f"its median RMSE is {fmt(np.median(below))} mm for the {below.size} draws below that and "
        f"{fmt(np.median(above))} mm (max {fmt(above.max())} mm) for the {above.size} above, where "
        f"the sliding condition of eq. (12) fails and the vehicle falls behind. F-SMFC stays at "
        f"median {fmt(np.median(fsmfc))} mm (max {fmt(fsmfc.max())} mm), but not by rejecting "
        f"the force: the friction it does not compensate, (f̄_b - f̄_b,nominal)/m sign(z'), is the "
        f"only damping its undamped loop gets. " + claim(
            np.median(fs_low) > 2 * np.median(fs_high),
            f"Above the nominal {friction_N * 1000:.2f} mN it compensates, that excess damps the "
            f"limit cycle (median {fmt(np.median(fs_high))} mm); below it the over-compensation "
            f"pushes with the motion and feeds the cycle (median {fmt(np.median(fs_low))} mm, "
            f"max {fmt(fs_low.max())} mm, {fs_low.size} draws).")
        + f" PID's integrator absorbs a constant force, more slowly (median "
        f"{fmt(np.median(pid))} mm).")
    # Noise.
    k2 = config_value("sim_fsmfc.yaml", "controller.fsmfc.k2_bounds", [12.5, 13.2])
    b = 0.024674
    for key in ("noise", "noise_filtered"):
        rows = data[key][0]
        parts = []
        for arm, name in CONTROLLERS:
            v = values(rows, arm)
            sat = np.median(values(rows, arm, "time_saturated_s"))
            parts.append(f"{name} median {fmt(np.median(v))} mm (p95 {fmt(np.percentile(v, 95))}, "
                         f"saturated {sat:.0f} of 280 s)")
        out.append(f"- **{dict(SCENARIOS_BY_KEY)[key]}**: " + "; ".join(parts) + ".")
    smc_noise = np.median(values(data["noise"][0], "sim_smc"))
    k1 = float(config_value("sim_smc.yaml", "controller.smc.k1_per_s", 0.126))
    out.append(
        f"  At 10 ms the backward difference turns 1 mm of noise into √2 · 1 mm / 0.01 s = 141 mm/s "
        f"of velocity noise. SMC multiplies it by k_1/b = {k1 / b:.1f} µs per mm/s (eq. 9 with the "
        f"whole law divided by b), some 700 µs, and saturates at the PWM limits, which are asymmetric "
        f"about tau_ESC0 (-580/+420 µs): the clipped command has a negative mean and the vehicle "
        f"never leaves the ground: SMC's median RMSE {fmt(smc_noise)} mm is the RMS of z_d itself "
        f"({fmt(reference_rms())} mm). PID's derivative term sees the same noise, but its integrator "
        f"restores the mean command. Filtering the velocity at 0.1 s removes most of this (the "
        f"filter also changes the noise-free loops, so their RMSE is not directly the nominal one). "
        f"F-SMFC's position gain k_2/b = {k2[0] / b:.0f}-{k2[1] / b:.0f} µs per mm of error "
        f"(eq. 24 through 1/b) turns 1 mm of noise into hundreds of µs, but it rides the PWM "
        f"limits without noise already; it keeps tracking in its limit cycle, the noise seed "
        f"moving its RMSE about as much as any other change does.")
    rows = data["combined"][0]
    parts = [f"{name} median {fmt(np.median(values(rows, arm)))} mm, p95 "
             f"{fmt(np.percentile(values(rows, arm), 95))} mm" for arm, name in CONTROLLERS]
    out.append("- **combined**: " + "; ".join(parts) + ".")
    return "\n".join(out)


def verdict(data, nominal):
    """The paper's two statements, each checked against a stated criterion."""
    lines = []
    # (1) Section 3.3: eq. (24) "is not affected by the physical parameters of the system".
    worst = {}
    for key in ("b", "c"):
        v = values(data[key][0], "sim_fsmfc")
        worst[key] = (v.max() / nominal["sim_fsmfc"] - 1) * 100
    unaffected = all(w <= 5.0 for w in worst.values())
    lines.append(
        f"1. *\"Not affected by the physical parameters\"* (section 3.3, of eq. 24). Criterion: "
        f"F-SMFC's worst RMSE under ±20 % b and ±20 % c within 5 % of its nominal. Measured: "
        f"{worst['b']:+.0f} % (b), {worst['c']:+.0f} % (c). **{'Holds' if unaffected else 'Does not hold'}"
        f"**{'' if unaffected else ': eq. (24) contains no b or c, but turning its tau_v into a command needs the nominal b and c (eq. 1 inverted), a wrong b changes the loop gain, and in the limit cycle any change, c included, moves the RMSE by several mm'}.")
    # (2) Abstract: F-SMFC "can cope with the unknown physical parameter of the system" -- read
    # comparatively: the best (lowest) p95 RMSE of the three controllers in each scenario.
    best_in, not_best = [], []
    for key, label, _ in SCENARIOS:
        p95 = {arm: np.percentile(values(data[key][0], arm), 95) for arm, _ in PAPER_CONTROLLERS}
        winner = min(p95, key=p95.get)
        (best_in if winner == "sim_fsmfc" else not_best).append(
            f"{label} ({dict(PAPER_CONTROLLERS)[winner]} {fmt(p95[winner])} mm"
            + ("" if winner == "sim_fsmfc" else f", F-SMFC {fmt(p95['sim_fsmfc'])} mm") + ")")
    holds = len(not_best) == 0
    within = [label for key, label, _ in SCENARIOS
              if np.percentile(values(data[key][0], "sim_fsmfc"), 95) <= 2 * nominal["sim_fsmfc"]]
    lines.append(
        f"2. *\"Can cope with the unknown physical parameter of the system\"* (abstract), read as: "
        f"F-SMFC has the lowest 95th-percentile RMSE of the three controllers in every scenario. "
        f"F-SMFC is best in {len(best_in)} of {len(SCENARIOS)}: " + "; ".join(best_in) + "."
        + (f" It is not in: " + "; ".join(not_best) + "." if not_best else "")
        + f" **{'Holds' if holds else 'Holds only in part'}.** Read absolutely instead (F-SMFC's "
        f"95th-percentile RMSE within twice its nominal {fmt(nominal['sim_fsmfc'])} mm), it holds in "
        f"{len(within)} of {len(SCENARIOS)} scenarios"
        + (f" (not in: " + "; ".join(l for _, l, _ in SCENARIOS if l not in within) + ")"
           if len(within) < len(SCENARIOS) else "") + ".")
    # (3) The same comparative reading for the damped F-SMFC, beside the three printed laws.
    damped_best = []
    for key, label, _ in SCENARIOS:
        p95 = {arm: np.percentile(values(data[key][0], arm), 95) for arm, _ in CONTROLLERS}
        if min(p95, key=p95.get) == "sim_fsmfc_damped":
            damped_best.append(label)
    lines.append(
        f"3. The damped F-SMFC, which is not the law the paper printed, read the same way: lowest "
        f"95th-percentile RMSE of the four controllers in {len(damped_best)} of {len(SCENARIOS)} "
        f"scenarios" + (f" ({', '.join(damped_best)})" if damped_best else "") + ".")
    return "\n".join(lines)


def damped_findings(data, nominal, nominal_sat):
    """What the damped F-SMFC does in each scenario (docs/controllers.md: its lambda e2'/b is
    1025 us per mm/s of velocity error, so a noisy velocity estimate reaches the ESC)."""
    arm = "sim_fsmfc_damped"
    sat = nominal_sat[arm]
    out = [claim(
        sat < 0.05 * 280.0 and nominal[arm] < min(nominal[a] for a, _ in PAPER_CONTROLLERS),
        f"- **The damped F-SMFC on the nominal plant tracks** ({fmt(nominal[arm])} mm, saturated "
        f"{sat:.1f} of 280 s at the corners of eq. 31, against the printed law's "
        f"{nominal_sat['sim_fsmfc']:.0f} s).")]
    parts = []
    for key, label, _ in SCENARIOS:
        v = values(data[key][0], arm)
        s = np.median(values(data[key][0], arm, "time_saturated_s"))
        parts.append(f"{label}: median {fmt(np.median(v))} mm, p95 {fmt(np.percentile(v, 95))} mm, "
                     f"saturated {s:.0f} s")
    out.append("  Under perturbation: " + "; ".join(parts) + ". Sensing noise reaches its "
               "command through lambda e_2'/b, about 1000 µs per mm/s of velocity error at "
               "T_L = 1 s, and through k_2 e_2/b, 513 µs per mm.")
    return "\n".join(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir")
    parser.add_argument("--doc", default=str(SOURCE_DIR / "docs" / "robustness.md"))
    parser.add_argument("--img", default=str(SOURCE_DIR / "docs" / "img"))
    args = parser.parse_args()
    data = {key: load(args.out_dir, key) for key, _, _ in SCENARIOS}
    nominal_rows, nominal_sweep = load(args.out_dir, "nominal")
    nominal = {arm: values(nominal_rows, arm)[0] for arm, _ in CONTROLLERS}
    nominal_sat = {arm: values(nominal_rows, arm, "time_saturated_s")[0] for arm, _ in CONTROLLERS}
    img = pathlib.Path(args.img)
    img.mkdir(parents=True, exist_ok=True)
    figure_boxes(data, nominal, img / "robustness_rmse.png")
    figure_sensitivity(data, nominal, img / "robustness_sensitivity.png")
    fig = plot_sweep.make_figure(plot_sweep.load_runs(pathlib.Path(args.out_dir) / "combined"))
    fig.suptitle("Combined scenario: RMSE distribution per controller (200 draws)")
    fig.savefig(img / "robustness_distribution.png", dpi=110)
    plt.close(fig)

    doc = pathlib.Path(args.doc)
    rel = os.path.relpath(img, doc.parent)
    runs = sum(len(data[k][0]) for k, _, _ in SCENARIOS) + len(nominal_rows)
    overrides = ", ".join(f"`{o}`" for o in nominal_sweep["overrides"] if o != "run.realtime_factor=0")
    settings = dict(o.split("=", 1) for o in nominal_sweep["overrides"])
    period_ms = 1000 * float(settings["run.sample_time_s"])
    substep_ms = period_ms / int(settings.get("integrator.rk4_substeps", 1))
    placements = {config_value(arm + ".yaml", "plant.lag.placement", "none")
                  for arm, _ in CONTROLLERS}
    if len(placements) != 1:
        sys.exit(f"robustness_report: the configs read the 1/(s+1) differently: {placements}")
    (placement,) = placements
    shipped = ", ".join(
        f"{name} at {1000 * float(config_value(arm + '.yaml', 'run.sample_time_s', 0.001)):g} ms "
        f"with {config_value(arm + '.yaml', 'integrator.method', 'cvode').upper()}"
        for arm, name in CONTROLLERS)
    scen = "\n".join(f"| {label} | {what} | `configs/sweeps/robustness_{key}.yaml` |"
                     for key, label, what in SCENARIOS)
    text = f"""# Robustness study

Does each controller of the paper keep tracking the trapezoid of eq. (31) when the plant differs
from the model it was designed on? The paper claims F-SMFC "can cope with the unknown physical
parameter of the system" (abstract) and that its control rule eq. (24) "is not affected by the
physical parameters" (section 3.3). This page tests both claims on duav's model.

Regenerate everything on this page (numbers, tables, figures) with one command:

    scripts/robustness.sh

It runs the seven sweeps of `configs/sweeps/robustness_*.yaml` ({runs} simulated 280-s runs; a
minute or a few on 2 cores) and then `scripts/robustness_report.py`, which computes every number
below from the runs. `scripts/robustness.sh --check` does the same in a scratch folder and fails
unless this page comes out identical (ctest runs it as `report.robustness`).

## Set-up

- The three controllers exactly as `configs/sim_pid.yaml`, `sim_smc.yaml` and `sim_fsmfc.yaml`
  define them (Table 3 gains), on the paper's scenario: eq. (31), d_sys = 0.5 sin t (eq. 29); and
  as a fourth, the damped F-SMFC of `configs/sim_fsmfc_damped.yaml` (the same Table 3 values on a
  Hurwitz surface, docs/controllers.md, "Readings of the F-SMFC surface").
- Every run also sets {overrides}: a **{period_ms:g} ms control period** and the fixed-step
  **RK4 integrator** on {substep_ms:g} ms substeps (friction and contact events resolved per
  substep), which keeps the study to minutes. The shipped configs run {shipped}; the nominal
  RMSE here therefore differs from theirs (`configs/sweeps/sample_time.yaml` sweeps the period).
- The 1/(s+1) of section 4 as the configs read it: `plant.lag.placement: {placement}`
  (docs/model.md says why, and that Table 4 informed the choice).
- **Only the plant is perturbed.** Each controller keeps its nominal model (b, c, f̄_b/m of its
  config): the sweeps pin `controller.model.*` (`controller_model: nominal`), which otherwise
  follows the plant.
- 200 draws per scenario; draw *i* is the same plant for every controller (common random
  numbers) and runs with noise seed *i*.

| scenario | what varies | sweep file |
| --- | --- | --- |
{scen}

## Results

RMSE in mm over the whole 280 s (Table 4's measure), per scenario and controller. "nominal" is the
unperturbed, noise-free plant at the same 10 ms; "worst vs nominal" is max / nominal - 1.

{results_table(data, nominal)}

![RMSE per scenario]({rel}/robustness_rmse.png)

![RMSE against the perturbed parameter]({rel}/robustness_sensitivity.png)

![RMSE distribution, combined scenario]({rel}/robustness_distribution.png)

## What the numbers say

{findings(data, nominal, nominal_sat)}
{damped_findings(data, nominal, nominal_sat)}

## Does the paper's robustness claim hold under duav's model?

Tested on the committed reading (`plant.lag.placement: {placement}`), under which the nominal
F-SMFC at 10 ms is the saturated limit cycle above:

{verdict(data, nominal)}

Caveats: these are properties of duav's model (docs/controllers.md): the readings of eq. (9) and
eq. (24) it implements, where it puts the 1/(s+1), its friction and contact model, and the 10 ms
period of this study. The paper gives no friction value, no noise level and no sample time, so
the ranges above are choices (stated in each sweep file), not the paper's. The raw runs of the last regeneration are in
`out/robustness/<scenario>/runs.csv` (`duav_run --sweep` output, one row per run).
"""
    doc.write_text(text)
    print(doc)


if __name__ == "__main__":
    main()
