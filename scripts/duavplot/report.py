"""docs/reproduction.md: the paper's Table 4 beside duav's, the figures, and what moves each number.

    scripts/reproduce.sh              regenerate docs/reproduction.md and docs/img/ (runs duav_run)
    scripts/reproduce.sh --check      regenerate into a scratch folder and compare with the commit
    scripts/reproduce.sh --check --quick
                                      the showcase runs, their figures and one point per sweep
                                      only (what ctest runs)

The report is a pure function of docs/img/reproduction.json (every number of every run, and the
fingerprint of every figure): render() turns the data into Markdown, and every qualitative
sentence is tied to a condition on the data that render() checks, so a change in duav that
contradicts the text stops the regeneration instead of leaving a stale explanation behind.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import shutil
import sys
import tempfile
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import laws, study
from .cli import PNG_KEY, describe
from .figures import Figure, _new, fingerprint, make_figures
from .runs import CONTROLLER_NAMES, load_run

REPO_DIR = study.REPO_DIR
DOC = REPO_DIR / "docs" / "reproduction.md"
IMG_DIR = REPO_DIR / "docs" / "img"
DATA = IMG_DIR / "reproduction.json"

# Figures copied from each showcase's figures/ folder into docs/img/<showcase>_<stem>.png.
SHOWCASE_FIGURES = {
    "baseline": ("tracking", "corners", "error", "rms_error", "control", "delta2", "k2",
                 "phase_smc", "phase_fsmfc", "membership", "gain_schedule", "command_surface"),
    "nolag": ("tracking", "corners", "control", "k2", "phase_smc", "phase_fsmfc"),
    "direct": ("tracking", "error", "k2"),
}

# Deviation from Table 4 that counts as reproduced, and as close. The paper prints its RMSEs to
# 7 digits but gives neither the sample time, the friction nor where its filter sits; 2 % is
# what a plausible change of those alone (the sweeps below) moves an RMSE by.
REPRODUCED_REL = 0.02
CLOSE_REL = 0.10


class OutOfDate(RuntimeError):
    """The data no longer supports a sentence of the report."""


# ---- numbers derived from the showcase logs and from the scenario itself --------------------

def scenario_numbers(sample_time_s: float = 0.001) -> Dict[str, float]:
    """Exact properties of eq. (31) at the sample time: RMS of z_d (the RMSE of a vehicle that
    never lifts off) and the RMSE of the 1/(s+1) prefilter alone (of perfect tracking of the
    filtered reference), over the same samples as the metrics (t = k dt, k < 280 s / dt)."""
    n = int(round(280.0 / sample_time_s))
    t = np.arange(n) * sample_time_s
    corners_t = [0, 30, 60, 90, 130, 160, 190, 220, 250, 280]
    corners_z = [0, 300, 300, 600, 600, 400, 400, 200, 200, 0]
    z_d = np.interp(t, corners_t, corners_z)
    x = laws.prefilter_response(t, z_d, 1.0)
    b, c, mass = 0.024674, -0.442705, 2.39
    return {
        "rms_z_d_mm": float(np.sqrt(np.mean(z_d ** 2))),
        "prefilter_rmse_mm": float(np.sqrt(np.mean((x - z_d) ** 2))),
        # Static friction above this holds the vehicle on the ground even at full PWM (2000 us):
        # fbar_b / m > b (2000 - 1580) + c.
        "liftoff_friction_N": float((b * (2000.0 - 1580.0) + c) * mass / 1000.0),
    }


def _holds(run):
    """(z_d, +1 after an ascent or -1 after a descent, mask) for every hold of eq. (31) in the
    run's samples."""
    t, z_d = run["t_s"], run["z_d_mm"]
    holds = []
    for start, end, z_hold, sign in ((30, 60, 300, 1), (90, 130, 600, 1), (160, 190, 400, -1),
                                     (220, 250, 200, -1)):
        m = (t >= start) & (t < end)
        if m.any() and np.all(z_d[m] == z_hold):
            holds.append((z_hold, sign, m))
    return holds


def log_numbers(run) -> Dict[str, float]:
    """What the figures show that summary.json does not (from the 10-ms logged samples)."""
    running = run["phase"] == "running"
    e_track = (run["z_mm"] - run["z_cmd_mm"])[running]
    out = {
        "rmse_vs_tracked_mm": float(np.sqrt(np.mean(e_track ** 2))),
        "max_abs_e_ctrl_mm": float(np.max(np.abs(run["e_ctrl_mm"][running]))),
        "max_z_mm": float(np.max(run["z_mm"])),
        # Overshoot into each hold of eq. (31): above it after an ascent, below it after a
        # descent (the lag on arrival is not counted).
        "hold_overshoot_mm": [float(np.max(sign * (run["z_mm"][m] - z_hold)))
                              for z_hold, sign, m in _holds(run)],
    }
    if run.controller == "fsmfc":
        k = run["k"][running]
        out.update({"k2_min": float(np.min(k)), "k2_max": float(np.max(k)),
                    "delta2_min": float(np.min(run["delta"][running])),
                    "delta2_max": float(np.max(run["delta"][running])),
                    "share_beyond_rule1": float(np.mean(run["mu_k_1"][running] < 1.0))})
    return out


# ---- building the data ------------------------------------------------------------------------

def _plot_env() -> Dict[str, str]:
    env = dict(os.environ)
    env["DUAV_PLOT"] = str(REPO_DIR / "scripts" / "duav_plot.py")
    env["DUAV_PYTHON"] = sys.executable
    return env


def build(duav_run: Optional[pathlib.Path], work: pathlib.Path, img_dir: Optional[pathlib.Path],
          jobs: int, cases: Optional[Sequence[study.Case]] = None, reuse: bool = False,
          log=print) -> Dict:
    """Runs the study (or, with reuse, takes the runs a previous build left in work), derives
    what the figures show and returns the data. With img_dir, the figures are rendered (by the
    compare mode's call of the plotting tool) and copied there; without, only their
    fingerprints are computed, in this process and from the same runs (what --check needs)."""
    raw_path = work / "runs.json"
    if reuse:
        raw = json.loads(raw_path.read_text())
    else:
        os.environ.update(_plot_env())  # the compare mode runs the plotting tool with these
        showcases = study.run_showcases(duav_run, work / "showcases", plots=img_dir is not None,
                                        log=log)
        cases_out = study.run_sweeps(duav_run, work / "sweeps", jobs=jobs, cases=cases, log=log)
        raw = {"showcases": {k: {c: study.strip_informative(r) for c, r in v.items()}
                             for k, v in showcases.items()},
               "cases": {k: study.strip_informative(r) for k, r in cases_out.items()}}
        # Kept, so that a sentence the data no longer support can be revised and the report
        # rendered again (--reuse) without rerunning the study.
        raw_path.write_text(json.dumps(raw, indent=1, sort_keys=True))
    derived = {"scenario": scenario_numbers(), "showcase": {}}
    manifest: Dict[str, Dict] = {}
    for sc in study.SHOWCASES:
        folder = work / "showcases" / sc.name
        runs = [load_run(folder / f"sim_{c}") for c in sc.controllers]
        derived["showcase"][sc.name] = {r.controller: log_numbers(r) for r in runs}
        if img_dir is not None:
            img_dir.mkdir(parents=True, exist_ok=True)
            rendered = json.loads((folder / "figures" / "manifest.json").read_text())
            for stem in SHOWCASE_FIGURES[sc.name]:
                target = f"{sc.name}_{stem}.png"
                shutil.copyfile(folder / "figures" / f"{stem}.png", img_dir / target)
                manifest[target] = {k: v for k, v in rendered[stem].items() if k != "file"}
        else:
            # The plotting tool's defaults, as the compare mode calls it.
            figs = make_figures(runs)
            for stem in SHOWCASE_FIGURES[sc.name]:
                manifest[f"{sc.name}_{stem}.png"] = describe(figs[stem])
            for fig in figs.values():
                fig.clf()
    data = {"schema": 1, **raw, "derived": derived}
    if all(f"{sw}/{v}/{c}" in data["cases"] for sw in ("sample_time", "sample_time_nolag")
           for v in study.SAMPLE_TIMES_MS for c in study.CONTROLLERS):
        fig = sample_time_figure(data)
        if img_dir is not None:
            fig.savefig(img_dir / "sweep_sample_time.png", dpi=110,
                        metadata={PNG_KEY: fingerprint(fig)})
        manifest["sweep_sample_time.png"] = describe(fig)
    data["figures"] = dict(sorted(manifest.items()))
    return data


def sample_time_figure(data: Dict) -> Figure:
    ms = [float(v) for v in study.SAMPLE_TIMES_MS]
    fig, axes = _new(1, 2, height_in=4.0, width_in=9.5)
    for ax, sweep, title in ((axes[0], "sample_time", "1/(s+1) as reference prefilter"),
                             (axes[1], "sample_time_nolag", "no 1/(s+1)")):
        for c, color in zip(study.CONTROLLERS, ("tab:blue", "tab:orange", "tab:green")):
            y = [data["cases"][f"{sweep}/{v}/{c}"]["rmse_mm"] for v in study.SAMPLE_TIMES_MS]
            ax.plot(ms, y, marker="o", color=color, label=CONTROLLER_NAMES[c])
        for c, color in zip(study.CONTROLLERS, ("tab:blue", "tab:orange", "tab:green")):
            ax.axhline(study.PAPER_TABLE4[c], color=color, ls=":", lw=1.0)
        ax.set_xscale("log")
        ax.set(xlabel="sample time [ms]", ylabel="RMSE [mm]", title=title)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(loc="center right", title="dotted: Table 4")
    fig.suptitle("RMSE against the sample time (duav runs, 280 s, eq. 31)")
    return fig


# ---- rendering ----------------------------------------------------------------------------------

def f4(v: float) -> str:
    return f"{v:.4f}"


def pct(value: float, paper: float) -> str:
    return f"{100.0 * (value - paper) / paper:+.1f} %"


class Renderer:
    def __init__(self, data: Dict):
        self.d = data
        self.out: List[str] = []

    # -- helpers
    def rec(self, sweep: str, value: str, c: str) -> Dict:
        key = f"{sweep}/{value}/{c}"
        if key not in self.d["cases"]:
            raise OutOfDate(f"no result for {key}")
        return self.d["cases"][key]

    def rmse(self, sweep: str, value: str, c: str) -> float:
        return self.rec(sweep, value, c)["rmse_mm"]

    def base(self, c: str, showcase: str = "baseline") -> Dict:
        return self.d["showcases"][showcase][c]

    def log(self, c: str, showcase: str = "baseline") -> Dict:
        return self.d["derived"]["showcase"][showcase][c]

    @property
    def sc(self) -> Dict[str, float]:
        return self.d["derived"]["scenario"]

    def claim(self, condition: bool, sentence: str) -> str:
        if not condition:
            raise OutOfDate("the data no longer supports: " + sentence)
        return sentence

    def p(self, text: str = "") -> None:
        self.out.append(text)

    def table(self, header: Sequence[str], rows: Sequence[Sequence[str]],
              align: Optional[Sequence[str]] = None) -> None:
        align = align or ["---"] + ["---:"] * (len(header) - 1)
        self.p("| " + " | ".join(header) + " |")
        self.p("| " + " | ".join(align) + " |")
        for row in rows:
            self.p("| " + " | ".join(row) + " |")
        self.p()

    def cell(self, record: Dict) -> str:
        """RMSE with what else a reader must know about the run."""
        text = f4(record["rmse_mm"])
        notes = []
        if abs(record["rmse_mm"] - self.sc["rms_z_d_mm"]) < 0.5:
            notes.append("never lifts off")
        elif record["rmse_mm"] > 100.0:
            notes.append("does not fly the reference")
        if record["time_saturated_s"] >= 1.0 and not notes:
            notes.append(f"saturated {record['time_saturated_s']:.0f} s")
        if record["outcome"] != "completed":
            notes.append(record["outcome"])
        return text + (f" ({', '.join(notes)})" if notes else "")

    def sweep_table(self, sweep_name: str, value_title: str) -> None:
        sweep = next(s for s in study.SWEEPS if s.name == sweep_name)
        header = [value_title] + [CONTROLLER_NAMES[c] for c in sweep.controllers]
        rows = [[value] + [self.cell(self.rec(sweep_name, value, c)) for c in sweep.controllers]
                for value, _ in sweep.points]
        self.table(header, rows)

    def img(self, name: str, alt: str) -> None:
        if name not in self.d["figures"]:
            raise OutOfDate(f"figure {name} is not in the data")
        self.p(f"![{alt}](img/{name})")
        self.p()

    def verdict(self, value: float, paper: float) -> str:
        rel = abs(value - paper) / paper
        if rel <= REPRODUCED_REL:
            return "reproduced"
        if rel <= CLOSE_REL:
            return "close, not reproduced"
        return "not reproduced"

    # -- the document
    def render(self) -> str:
        self.header()
        self.verdicts()
        self.setup()
        self.baseline()
        self.figures()
        self.sweeps()
        self.conclusion()
        return "\n".join(self.out).rstrip() + "\n"

    def header(self) -> None:
        self.p("# Reproducing Table 4 and Figs. 9-16 of Tran et al. (2021)")
        self.p()
        self.p("<!-- Generated by scripts/reproduce.sh from docs/img/reproduction.json; "
               "do not edit by hand. -->")
        self.p()
        n = len(self.d["cases"]) + sum(len(v) for v in self.d["showcases"].values())
        self.p(f"Every number below comes from one of {n} `duav_run` simulations of the paper's "
               "280-s scenario (eq. 29-31, Table 3), regenerated by one command:")
        self.p()
        self.p("```sh")
        self.p("scripts/reproduce.sh            # builds duav_run, runs everything 2 at a time, "
               "rewrites this page and docs/img/")
        self.p("scripts/reproduce.sh --check    # regenerates into a scratch folder and compares")
        self.p("```")
        self.p()
        self.p("No parameter was tuned toward the paper's numbers. The readings duav uses where "
               "the paper is silent (docs/model.md, docs/controllers.md) were fixed before these "
               "runs; the sweeps below show how far each of them moves each number.")
        self.p()

    def verdicts(self) -> None:
        self.p("## Verdict")
        self.p()
        rows = []
        for c in study.CONTROLLERS:
            paper = study.PAPER_TABLE4[c]
            b = self.base(c)["rmse_mm"]
            nl = self.base(c, "nolag")["rmse_mm"]
            rows.append([CONTROLLER_NAMES[c], repr(paper), f"{f4(b)} ({pct(b, paper)})",
                         self.verdict(b, paper), f"{f4(nl)} ({pct(nl, paper)})",
                         self.verdict(nl, paper)])
        self.table(["controller", "Table 4 RMSE [mm]", "duav, configs as committed",
                    "verdict", "duav, no 1/(s+1)", "verdict"], rows)
        self.p(f"\"Reproduced\" means within {REPRODUCED_REL:.0%} of Table 4 and \"close\" within "
               f"{CLOSE_REL:.0%}; the paper does not give the sample time, the friction or where "
               "its 1/(s+1) sits, and the sweeps show that each of those moves the RMSEs by more "
               "than its printed digits.")
        self.p()
        pid, smc, fs = (self.base(c)["rmse_mm"] for c in study.CONTROLLERS)
        pid_n, smc_n, fs_n = (self.base(c, "nolag")["rmse_mm"] for c in study.CONTROLLERS)
        pf = self.sc["prefilter_rmse_mm"]
        fs_nolag = [self.rmse("sample_time_nolag", v, "fsmfc") for v in study.SAMPLE_TIMES_MS]
        self.p("In short:")
        self.p()
        self.p("- " + self.claim(
            abs(smc - pf) < 0.01 and abs(fs - pf) < 0.01,
            f"**With the committed configs no number of Table 4 is reproduced.** The SMC "
            f"({f4(smc)} mm) and the F-SMFC ({f4(fs)} mm) follow the prefiltered reference "
            f"so closely that their RMSE against eq. (31) is the RMSE of the 1/(s+1) prefilter "
            f"itself, {f4(pf)} mm: it measures the filter, not the controllers. The PID "
            f"({f4(pid)} mm) lags the filtered reference as well and lands "
            f"{pct(pid, study.PAPER_TABLE4['pid'])} from Table 4."))
        self.p("- " + self.claim(
            smc_n > pid_n and abs(smc_n - study.PAPER_TABLE4["smc"]) / study.PAPER_TABLE4["smc"]
            < CLOSE_REL,
            f"**Without the filter the SMC comes close** ({f4(smc_n)} mm, "
            f"{pct(smc_n, study.PAPER_TABLE4['smc'])}): its error is then set by its slow "
            f"sliding surface (1/k_1 = 7.9 s) after every corner of eq. (31), and it is the "
            f"worst of the three, as in the paper. The PID gets {f4(pid_n)} mm "
            f"({pct(pid_n, study.PAPER_TABLE4['pid'])})."))
        self.p("- " + self.claim(
            max(fs_nolag) - min(fs_nolag) > 3.0 and self.base("fsmfc", "nolag")["time_saturated_s"]
            > 100.0,
            f"**The F-SMFC is not reproduced under any reading**: without the filter it runs in "
            f"a saturated limit cycle ({self.base('fsmfc', 'nolag')['time_saturated_s']:.0f} s "
            f"of 280 s at the PWM limits) and its RMSE jumps between {f4(min(fs_nolag))} and "
            f"{f4(max(fs_nolag))} mm as the sample time goes from 0.1 to 10 ms ({f4(fs_n)} mm, "
            f"{pct(fs_n, study.PAPER_TABLE4['fsmfc'])}, at 1 ms)"
            + ("; that one of these lands near Table 4 would be chance, not a property of the "
               "controller" if any(abs(v - study.PAPER_TABLE4["fsmfc"])
                                   / study.PAPER_TABLE4["fsmfc"] <= CLOSE_REL for v in fs_nolag)
               else "")
            + ". The law "
            f"as printed has an undamped error dynamics e'' + k_2 e = 0 (docs/controllers.md, "
            f"\"Stability of F-SMFC as printed\"), so any excitation that is not fed forward "
            f"persists."))
        rank_b = sorted(study.CONTROLLERS, key=lambda c: self.base(c)["rmse_mm"])
        rank_n = sorted(study.CONTROLLERS, key=lambda c: self.base(c, "nolag")["rmse_mm"])
        paper_rank = sorted(study.CONTROLLERS, key=lambda c: study.PAPER_TABLE4[c])

        def ranking(rank: List[str]) -> str:
            return " < ".join(CONTROLLER_NAMES[c] for c in rank)

        def verdict(rank: List[str]) -> str:
            return "as in the paper" if rank == paper_rank else "not the paper's order"

        self.p(f"- The paper's ranking is {ranking(paper_rank)}. With the filter duav gets "
               f"{ranking(rank_b)} ({verdict(rank_b)}; SMC and F-SMFC differ by "
               f"{abs(smc - fs):.4f} mm, both at the filter's RMSE); without it "
               f"{ranking(rank_n)} ({verdict(rank_n)}"
               + ("; the F-SMFC's place there is that of the limit cycle above" if
                  rank_n == paper_rank else "") + ").")
        self.p()

    def setup(self) -> None:
        self.p("## What duav ran")
        self.p()
        self.p("The configs `configs/sim_pid.yaml`, `sim_smc.yaml`, `sim_fsmfc.yaml` (same "
               "scenario, seed and disturbance), with these readings of what the paper leaves "
               "open:")
        self.p()
        self.table(["reading", "value", "key", "swept below"], [
            ["units", "z in mm, PWM in us (b = 0.024674, c = -0.442705)", "-", "-"],
            ["sample time", "1 ms", "`run.sample_time_s`", "0.1-10 ms"],
            ["the 1/(s+1) of section 4", "prefilter on z_d", "`plant.lag.placement`",
             "none, reference, actuator, sensor"],
            ["Coulomb friction fbar_b", "0.0005 N (0.209 mm/s^2)", "`plant.friction_force_N`",
             "0-0.5 N"],
            ["sensing noise d_s", "none", "`noise.std_mm`", "0-1 mm"],
            ["velocity", "backward difference of the measured z", "`estimator.*`",
             "true state, 20-ms filter"],
            ["1/b in eq. (9)", "whole law", "`controller.smc.inverse_b_scope`", "reference only"],
            ["tau_v to tau_u, eq. (24)", "inverse dynamics (tau_v - c - f_b)/b",
             "`controller.fsmfc.mapping`", "direct"],
            ["fuzzy input", "abs(e)", "`controller.fsmfc.fuzzy_input`", "e"],
            ["delta_M of eq. (27)", "0.003, 0.0035, 0.004", "`controller.fsmfc.delta2_outputs`",
             "all 0.003, all 0.004"],
            ["integrator", "as each config says: CVODE (PID, F-SMFC), RK4 (SMC)",
             "`integrator.method`", "CVODE, RK4, RK4 x10"],
        ], align=["---", "---", "---", "---"])
        self.p("Metrics judge the true z against z_d as eq. (31) defines it (not against the "
               "prefiltered reference), over every 1-ms sample: e = z - z_d, RMSE = "
               "sqrt(mean e^2) as in Table 4.")
        self.p()

    def baseline(self) -> None:
        self.p("## Table 4 beside duav (configs as committed)")
        self.p()
        rows = [["RMSE (Table 4) [mm]"] + [repr(study.PAPER_TABLE4[c]) for c in study.CONTROLLERS]
                + [f4(self.base(c)["rmse_mm"]) for c in study.CONTROLLERS]]
        for key, title, digits in (("mae_mm", "MAE [mm]", 4),
                                   ("max_abs_error_mm", "max abs e [mm]", 3),
                                   ("iae_mm_s", "IAE [mm s]", 1),
                                   ("chattering_us", "chattering, total variation [us]", 0),
                                   ("mean_abs_tau_u_us", "mean abs tau_u [us]", 2),
                                   ("time_saturated_s", "time saturated [s]", 3)):
            rows.append([title] + ["-"] * 3 + [f"{self.base(c)[key]:.{digits}f}"
                                               for c in study.CONTROLLERS])
        rows.append(["RMSE against the tracked (prefiltered) reference [mm], 10-ms log"]
                    + ["-"] * 3 + [f4(self.log(c)["rmse_vs_tracked_mm"])
                                   for c in study.CONTROLLERS])
        self.table(["metric", "paper PID", "paper SMC", "paper F-SMFC", "duav PID", "duav SMC",
                    "duav F-SMFC"], rows)
        pf = self.sc["prefilter_rmse_mm"]
        smc_t, fs_t = self.log("smc")["rmse_vs_tracked_mm"], self.log("fsmfc")["rmse_vs_tracked_mm"]
        self.p(self.claim(
            smc_t < 0.05 and fs_t < 0.05,
            f"The last row is the key to this table. Against the reference they actually track, "
            f"the SMC and the F-SMFC are off by {smc_t:.4f} and {fs_t:.4f} mm RMS; a vehicle that "
            f"followed the filtered reference perfectly would score {f4(pf)} mm against eq. (31) "
            f"(computed exactly, without a plant). Were Table 4 scored against the filtered "
            f"reference, SMC and F-SMFC would be near 0; scored against eq. (31), they are at "
            f"the filter's {f4(pf)}. Neither is 14.2 or 11.3."))
        self.p()
        self.p("Per segment (RMSE [mm] over each ramp and hold of eq. 31):")
        self.p()
        segs = self.base("pid")["segments"]
        header = ["segment"] + [CONTROLLER_NAMES[c] for c in study.CONTROLLERS]
        rows = []
        for i, s in enumerate(segs):
            rows.append([f"{s['kind']} {s['start_s']:g}-{s['end_s']:g} s"]
                        + [f4(self.base(c)["segments"][i]["rmse_mm"]) for c in study.CONTROLLERS])
        self.table(header, rows)
        self.p("The ramps carry the error: the 1/(s+1) lags a ramp of slope v by v x 1 s "
               "(10 mm on the ascents, 6.7 mm on the descents), and every corner starts a "
               "transient.")
        self.p()

    def figures(self) -> None:
        self.p("## Figures (cf. Figs. 9-16)")
        self.p()
        cmd = " ".join(study.showcase_command("build/apps/duav_run", study.SHOWCASES[0],
                                              "out/compare"))
        self.p("Made by")
        self.p()
        self.p("```sh")
        self.p(cmd)
        self.p("```")
        self.p()
        self.p("which runs the three committed configs and then `scripts/duav_plot.py` on their "
               "`run.lcmlog`, writing `out/compare/figures/`; the no-filter and direct-mapping "
               "figures further down add `--set plant.lag.placement=none` and "
               "`--set controller.fsmfc.mapping=direct`. Fig. 9, the tracking:")
        self.p()
        self.img("baseline_tracking.png", "altitude tracking, PID, SMC and F-SMFC")
        dev = self.log("pid")["hold_overshoot_mm"]
        others = self.log("smc")["hold_overshoot_mm"] + self.log("fsmfc")["hold_overshoot_mm"]
        self.p(self.claim(
            len(dev) == 4 and min(dev) > 5.0 and max(others) < 0.5,
            f"Fig. 10, the corners A-D: the SMC and the F-SMFC lie on the dotted prefiltered "
            f"reference and arrive at each hold without overshoot (at most {max(others):.2f} mm); "
            f"the PID lags on the ramps and overshoots the four holds by "
            f"{', '.join(f'{v:.1f}' for v in dev)} mm."))
        self.p()
        self.img("baseline_corners.png", "corner details")
        self.p("Figs. 11 and 12, the error against eq. (31) and its running RMS:")
        self.p()
        self.img("baseline_error.png", "tracking error")
        self.img("baseline_rms_error.png", "running RMS error")
        self.p(self.claim(
            self.base("smc")["chattering_us"] > 100 * self.base("pid")["chattering_us"],
            f"Fig. 22, the control signal. The SMC's sign(sigma_1) switches the command by "
            f"2 delta_1/b = 57 us from one sample to the next: a total variation of "
            f"{self.base('smc')['chattering_us']:.3g} us over the run, against "
            f"{self.base('fsmfc')['chattering_us']:.3g} us for the F-SMFC and "
            f"{self.base('pid')['chattering_us']:.3g} us for the PID."))
        self.p()
        self.img("baseline_control.png", "control signal")
        lg = self.log("fsmfc")
        self.p(self.claim(
            lg["max_abs_e_ctrl_mm"] < 3.0 and lg["share_beyond_rule1"] == 0.0,
            f"Figs. 13-14, delta_2 and k_2. The F-SMFC's error against its tracked reference "
            f"never exceeds {lg['max_abs_e_ctrl_mm']:.3f} mm, inside the left shoulder of the "
            f"first membership function (peak at 3 mm), so the scheduler never leaves its first "
            f"rule: k_2 = {lg['k2_min']:g} and delta_2 = {lg['delta2_min']:g} throughout, unlike "
            f"the paper's Figs. 13-14, where both move."))
        self.p()
        self.img("baseline_delta2.png", "delta_2")
        self.img("baseline_k2.png", "k_2")
        es, ef = self.log("smc")["max_abs_e_ctrl_mm"], self.log("fsmfc")["max_abs_e_ctrl_mm"]
        self.p(self.claim(
            es < 0.1 and ef < 0.1,
            f"Figs. 15-16, phase portraits of the controller's error (measured z minus the "
            f"tracked reference) with the sliding line of eq. (5), and for the F-SMFC also in "
            f"the (int e, e') plane where its surface of eq. (16) is a line. Note the scales: "
            f"the errors stay below {1000 * es:.0f} um (SMC) and {1000 * ef:.0f} um (F-SMFC)."))
        self.p()
        self.img("baseline_phase_smc.png", "phase portrait SMC")
        self.img("baseline_phase_fsmfc.png", "phase portrait F-SMFC")
        self.p("Figs. 6-7, the membership functions of Table 3, the schedule they produce "
               "(with the logged samples of the run as points) and the F-SMFC command over "
               "(e, e') on a hold, after the PWM limits:")
        self.p()
        self.img("baseline_membership.png", "membership functions")
        self.img("baseline_gain_schedule.png", "gain schedule")
        self.img("baseline_command_surface.png", "command surface")

    def sweeps(self) -> None:
        self.p("## What moves each number")
        self.p()
        self.p("Each table is one `duav_run` per cell: the committed configs with the `--set` "
               "overrides the row names. A note in brackets says when a run is not a tracking "
               "run any more.")
        self.p()
        self.sample_time()
        self.lag()
        self.noise()
        self.friction()
        self.readings()
        self.integrator()

    def sample_time(self) -> None:
        self.p("### Sample time (0.1-10 ms)")
        self.p()
        self.p("With the 1/(s+1) as reference prefilter:")
        self.p()
        self.sweep_table("sample_time", "sample time [ms]")
        self.p("Without it:")
        self.p()
        self.sweep_table("sample_time_nolag", "sample time [ms]")
        self.img("sweep_sample_time.png", "RMSE against sample time")

        def spread(sweep, c, values=study.SAMPLE_TIMES_MS):
            v = [self.rmse(sweep, x, c) for x in values]
            return max(v) - min(v)

        fs10 = self.rec("sample_time", "10", "fsmfc")
        self.p(self.claim(
            spread("sample_time", "pid") < 0.1 and spread("sample_time", "smc") < 0.1
            and spread("sample_time_nolag", "pid") < 0.1
            and spread("sample_time_nolag", "smc") < 0.1,
            f"PID and SMC do not depend on the sample time (spread below 0.1 mm over two "
            f"decades): their closed loops are slow (PID poles at 23-26 s, SMC surface 7.9 s) "
            f"next to any of these samples. So the sample time cannot explain their distance "
            f"from Table 4."))
        self.p()
        self.p(self.claim(
            spread("sample_time", "fsmfc", study.SAMPLE_TIMES_MS[:5]) < 0.01
            and fs10["time_saturated_s"] > 10.0,
            f"The F-SMFC behind the prefilter is at the filter's RMSE up to 2 ms; at 10 ms it "
            f"starts to break ({f4(fs10['rmse_mm'])} mm, {fs10['time_saturated_s']:.0f} s "
            f"saturated): sampled with zero-order hold, its undamped loop grows by "
            f"|lambda| = sqrt(1 + k_2 T^2 / 2) per sample, e-folding in 32 s at 10 ms against "
            f"316 s at 1 ms. Without the filter the corners of eq. (31) kick it into a "
            f"saturated limit cycle at every sample time, and its RMSE is no longer a smooth "
            f"function of the sample time at all (see the verdict)."))
        self.p()

    def lag(self) -> None:
        self.p("### Where the 1/(s+1) sits")
        self.p()
        self.sweep_table("lag", "placement")
        act = self.rec("lag", "actuator", "fsmfc")
        sen = self.rec("lag", "sensor", "fsmfc")
        self.p(self.claim(
            act["rmse_mm"] > 100 and sen["rmse_mm"] > 100,
            f"Inside the loop (on the actuator or on the sensor) the filter destabilises the "
            f"F-SMFC ({f4(act['rmse_mm'])} and {f4(sen['rmse_mm'])} mm against eq. (31), saturated "
            f"{act['time_saturated_s']:.0f} and {sen['time_saturated_s']:.0f} s): "
            f"s^2 (s + 1) + k_2 has the right-half-plane roots 0.858 +- 1.981j, an e-folding "
            f"time of 1.2 s (docs/controllers.md). The paper's Figs. 9-16 show a tracking "
            f"F-SMFC, so its filter cannot have been in the loop with this law; that is why duav "
            f"places it on the reference."))
        self.p()
        pid = {p: self.rmse("lag", p, "pid") for p in ("none", "reference", "actuator", "sensor")}
        smc = {p: self.rmse("lag", p, "smc") for p in ("none", "reference", "actuator", "sensor")}
        smc_dev = max(abs(smc[p] - study.PAPER_TABLE4["smc"]) / study.PAPER_TABLE4["smc"]
                      for p in ("none", "actuator", "sensor"))
        self.p(self.claim(
            pid["none"] < study.PAPER_TABLE4["pid"] < pid["reference"] < pid["actuator"]
            and smc_dev < 0.35,
            f"For the PID, Table 4's {study.PAPER_TABLE4['pid']!r} mm lies between no filter "
            f"({f4(pid['none'])}) and the prefilter ({f4(pid['reference'])}); in the loop the "
            f"filter costs more ({f4(pid['actuator'])} on the actuator, {f4(pid['sensor'])} on "
            f"the sensor). The SMC goes from {f4(smc['reference'])} (prefilter) to "
            f"{f4(smc['none'])} (none), {f4(smc['sensor'])} (sensor) and {f4(smc['actuator'])} "
            f"(actuator): every placement but the prefilter puts it within "
            f"{100 * smc_dev:.0f} % of Table 4's 14.21."))
        self.p()

    def noise(self) -> None:
        self.p("### Sensing noise")
        self.p()
        self.p("d_s of eq. (3), Gaussian on the measured z, seeded; the paper gives no level. "
               "With the velocity as a raw backward difference of the measured z (the default):")
        self.p()
        self.sweep_table("noise", "std [mm]")
        self.p("With a 20-ms first-order filter on that difference "
               "(`estimator.filter_time_constant_s=0.02`):")
        self.p()
        self.sweep_table("noise_filtered", "std [mm]")
        p01 = self.rec("noise", "0.1", "pid")
        s01 = self.rec("noise", "0.1", "smc")
        f1 = self.rec("noise", "1", "fsmfc")
        self.p(self.claim(
            p01["time_saturated_s"] > 50 and s01["rmse_mm"] > 100 and f1["rmse_mm"] < 6.5,
            f"A backward difference at 1 ms turns 0.1 mm of noise into sqrt(2) x 0.1 / 0.001 = "
            f"141 mm/s of velocity noise. The PID multiplies it by K_D = 4.858 (690 us) and "
            f"saturates ({p01['time_saturated_s']:.0f} s); the SMC, whose k_1 e'/b term and "
            f"sign(sigma_1) see it too, is clipped asymmetrically by the PWM limits "
            f"(-580..+420 us around hover) and loses its mean thrust. The F-SMFC hardly notices "
            f"({f4(f1['rmse_mm'])} mm at 1 mm of noise): its law uses the velocity only inside "
            f"the negligible delta_2 term. Noise is therefore no route to Table 4: it moves the "
            f"PID and the SMC away from it and leaves the F-SMFC where it was."))
        self.p()

    def friction(self) -> None:
        self.p("### Coulomb friction")
        self.p()
        self.p("fbar_b of eq. (2): the paper names it but gives no value; duav defaults to "
               "0.0005 N. The controllers' nominal model follows the plant's value (SMC and "
               "F-SMFC compensate it as eq. (9) and (18) do; the PID has no model).")
        self.p()
        self.sweep_table("friction", "fbar_b [N]")
        self.p("Without the 1/(s+1):")
        self.p()
        self.sweep_table("friction_nolag", "fbar_b [N]")
        lift = self.sc["liftoff_friction_N"]
        p0, p5 = self.rmse("friction", "0", "pid"), self.rmse("friction", "0.0005", "pid")
        p50 = self.rmse("friction", "0.005", "pid")
        smc_spread = abs(self.rmse("friction", "0.005", "smc") - self.rmse("friction", "0", "smc"))
        self.p(self.claim(
            p0 < p5 < p50 and smc_spread < 0.1
            and self.rmse("friction", "0.05", "pid") > 300,
            f"Friction is the one open parameter the PID is sensitive to: {f4(p0)} mm without, "
            f"{f4(p5)} at 0.0005 N, {f4(p50)} at 0.005 N (stick-slip at every reversal of z'). "
            f"The model-based SMC and F-SMFC cancel it (change below 0.1 mm). Above "
            f"{lift:.4f} N no controller flies: static friction then exceeds the "
            f"b (2000 - 1580) + c = 9.92 mm/s^2 that full PWM gives, and the vehicle stays on "
            f"the ground (RMSE = RMS of z_d = {f4(self.sc['rms_z_d_mm'])} mm)."))
        self.p()
        n0, n5 = self.rec("friction_nolag", "0", "smc"), self.rec("friction_nolag", "0.005", "smc")
        self.p(self.claim(
            n5["rmse_mm"] > 100 and n0["rmse_mm"] < 20,
            f"Without the filter the SMC is not robust to friction: at 0.005 N it loses the "
            f"reference ({f4(n5['rmse_mm'])} mm, against {f4(n0['rmse_mm'])} without friction), "
            f"although it compensates the nominal value; behind the prefilter the same friction "
            f"costs it nothing."))
        self.p()

    def readings(self) -> None:
        self.p("### The readings of eq. (9), eq. (24), the scheduler, the disturbance, "
               "the velocity")
        self.p()
        rows = []
        for sweep, title in (("eq9", "eq. (9): 1/b multiplies"),
                             ("eq9_nolag", "eq. (9), no 1/(s+1)"),
                             ("eq24", "eq. (24): tau_v to tau_u"),
                             ("fuzzy_input", "fuzzy input"),
                             ("delta_m", "delta_M"),
                             ("disturbance", "d_sys"),
                             ("velocity", "velocity")):
            sw = next(s for s in study.SWEEPS if s.name == sweep)
            for value, _ in sw.points:
                cells = []
                for c in study.CONTROLLERS:
                    cells.append(self.cell(self.rec(sweep, value, c)) if c in sw.controllers
                                 else "")
                rows.append([title, value] + cells)
        self.table(["reading", "value", "PID", "SMC", "F-SMFC"], rows,
                   align=["---", "---", "---:", "---:", "---:"])
        ro = self.rec("eq9", "reference only", "smc")
        self.p(self.claim(
            ro["rmse_mm"] > 300,
            f"**Eq. (9) read literally** (1/b on z_d'' only) adds accelerations to "
            f"microseconds: the hover term becomes -c = 0.44 us instead of -c/b = 17.94 us and "
            f"the SMC cannot lift the vehicle ({f4(ro['rmse_mm'])} mm). The whole-law reading "
            f"is the only one that flies."))
        self.p()
        d = self.rec("eq24", "direct", "fsmfc")
        lg = self.log("fsmfc", "direct")
        self.p(self.claim(
            study.PAPER_TABLE4["fsmfc"] < d["rmse_mm"] < 1.2 * study.PAPER_TABLE4["fsmfc"]
            and lg["share_beyond_rule1"] > 0.0 and self.log("fsmfc")["share_beyond_rule1"] == 0,
            f"**Eq. (24) read literally** (tau_v sent to the ESC as microseconds) gives "
            f"{f4(d['rmse_mm'])} mm, {pct(d['rmse_mm'], study.PAPER_TABLE4['fsmfc'])} from "
            f"Table 4's 11.27, and the scheduler moves (k_2 from {lg['k2_min']:.4g} to "
            f"{lg['k2_max']:.4g}, first rule left in {100 * lg['share_beyond_rule1']:.0f} % of "
            f"the samples), as in the paper's Figs. 13-14 and unlike behind the inverse "
            f"dynamics of the committed config. But the loop is then e'' + b k_2 e = c + d: "
            f"undamped at "
            f"sqrt(b k_2) = 0.56 rad/s (period 11 s) with an uncompensated offset "
            f"c/(b k_2) = -1.4 mm, so the vehicle oscillates around the reference (figures "
            f"below). duav does not adopt it; the closeness to Table 4 is reported, not used."))
        self.p()
        self.img("direct_tracking.png", "F-SMFC with the direct mapping: tracking")
        self.img("direct_error.png", "F-SMFC with the direct mapping: error")
        self.img("direct_k2.png", "F-SMFC with the direct mapping: k_2")
        fi = [self.rmse("fuzzy_input", v, "fsmfc") for v in ("|e|", "e")]
        dm = [self.rmse("delta_m", v, "fsmfc") for v, _ in
              next(s for s in study.SWEEPS if s.name == "delta_m").points]
        self.p(self.claim(
            max(fi) - min(fi) < 1e-3 and max(dm) - min(dm) < 1e-3,
            "**The fuzzy input and delta_M** do not matter here: with the committed readings the "
            "scheduler never leaves its first rule (above), where |e| and e give the same "
            "degrees, and the delta_2 term is about delta_2 sigma_2^2 / xi_2, below 1e-5 of "
            "k_2 e_2. delta_M, which the paper omits, is therefore not a reason for any "
            "difference from Table 4."))
        self.p()
        dist = [abs(self.rmse("disturbance", "none", c) - self.rmse("disturbance", "0.5 sin t", c))
                for c in study.CONTROLLERS]
        vel = [abs(self.rmse("velocity", "true state", c)
                   - self.rmse("velocity", "backward difference", c)) for c in study.CONTROLLERS]
        self.p(self.claim(
            max(dist) < 0.2 and max(vel) < 0.05,
            f"The disturbance of eq. (29) moves no RMSE by more than {max(dist):.2f} mm, and "
            f"measuring the velocity exactly instead of differencing z by no more than "
            f"{max(vel):.3f} mm."))
        self.p()
        self.p("Without the filter (the reading under which the SMC comes closest), the "
               "figures show the F-SMFC's limit cycle:")
        self.p()
        self.img("nolag_tracking.png", "no filter: tracking")
        self.img("nolag_corners.png", "no filter: corners")
        self.img("nolag_control.png", "no filter: control signal")
        ln = self.log("fsmfc", "nolag")
        self.p(f"In the limit cycle the F-SMFC's error reaches {ln['max_abs_e_ctrl_mm']:.1f} mm "
               f"and its scheduler does move (k_2 from {ln['k2_min']:.4g} to "
               f"{ln['k2_max']:.4g}, first rule left in {100 * ln['share_beyond_rule1']:.0f} % "
               f"of the samples), but k_2 only changes the frequency of the undamped mode, "
               f"sqrt(k_2) = 3.56-3.63 rad/s, not its damping:")
        self.p()
        self.img("nolag_k2.png", "no filter: k_2")
        self.img("nolag_phase_fsmfc.png", "no filter: F-SMFC phase portrait")
        self.img("nolag_phase_smc.png", "no filter: SMC phase portrait")

    def integrator(self) -> None:
        self.p("### Integrator")
        self.p()
        self.sweep_table("integrator", "integrator")
        ev = self.rec("integrator", "cvode", "smc")["counters"].get("integrator_root_events", 0)
        self.p(f"The SMC's config integrates with RK4 because its relay (+-28.6 us every sample) "
               f"against friction makes the vehicle stick and slip through the holds: CVODE "
               f"locates {ev} friction events in one 280-s run of it.")
        self.p()
        self.p("Without the 1/(s+1):")
        self.p()
        self.sweep_table("integrator_nolag", "integrator")
        methods = ("cvode", "rk4", "rk4, 10 substeps")

        def span(values):
            return max(values) - min(values)

        spread = {c: span([self.rmse("integrator", v, c) for v in methods])
                  for c in study.CONTROLLERS}
        fn = [self.rmse("integrator_nolag", v, "fsmfc") for v in methods]
        self.p(self.claim(
            max(spread.values()) < 0.05,
            "With the prefilter the integrators agree to "
            + ", ".join(f"{spread[c]:.1e} mm ({CONTROLLER_NAMES[c]})" for c in study.CONTROLLERS)
            + ": no number above depends on how the plant is integrated."))
        self.p()
        self.p(self.claim(
            max(fn) - min(fn) > 10 * max(max(spread.values()), 1e-6),
            f"Without the filter the F-SMFC's limit cycle is sensitive to everything, the "
            f"integrator included ({', '.join(f4(v) for v in fn)} mm for CVODE, RK4 and RK4 "
            f"with 10 substeps): another sign that no digit of its RMSE there means anything."))
        self.p()

    def conclusion(self) -> None:
        self.p("## Which numbers are reproduced, and why not")
        self.p()
        pf = self.sc["prefilter_rmse_mm"]
        for c in study.CONTROLLERS:
            paper = study.PAPER_TABLE4[c]
            b = self.base(c)["rmse_mm"]
            nl = self.base(c, "nolag")["rmse_mm"]
            name = CONTROLLER_NAMES[c]
            if c == "pid":
                slope = self.rmse("friction", "0.0005", "pid") - self.rmse("friction", "0", "pid")
                text = (f"**PID, Table 4 {paper!r} mm: not reproduced.** duav gets {f4(b)} with "
                        f"the prefilter and {f4(nl)} without; the paper's value lies between. "
                        f"Its RMSE depends on the filter placement and on friction (the unknown "
                        f"fbar_b moves it by {slope:.2f} mm from 0 to 0.0005 N), not on "
                        f"the sample time, the noise-free velocity or the disturbance. A "
                        f"friction or filter setting between duav's could hit 12.72; duav does "
                        f"not search for one, because nothing in the paper fixes it.")
            elif c == "smc":
                text = (f"**SMC, Table 4 {paper!r} mm: not reproduced with the committed "
                        f"configs ({f4(b)}), close without the filter ({f4(nl)}, "
                        f"{pct(nl, paper)}).** Behind the prefilter the SMC tracks the "
                        f"filtered reference to micrometres and its RMSE is the filter's "
                        f"{f4(pf)} mm. Without the filter its RMSE comes from the slow "
                        f"reaching and sliding after each corner of eq. (31) (the no-filter "
                        f"figures above). Eq. (9) read literally does not fly at all.")
            else:
                text = (f"**F-SMFC, Table 4 {paper!r} mm: not reproduced.** Behind the "
                        f"prefilter it equals the SMC ({f4(b)}, the filter's RMSE), which "
                        f"contradicts the paper's claim that it beats the SMC. Without the filter "
                        f"it runs in a saturated limit cycle whose RMSE ({f4(nl)} at 1 ms) is "
                        f"not a stable function of the sample time or the integrator. Inside the "
                        f"loop the filter makes it diverge. The literal eq. (24) gives "
                        f"{f4(self.rmse('eq24', 'direct', 'fsmfc'))}, by an undamped "
                        f"oscillation. The cause is the law itself: the surface "
                        f"sigma_2 = e' + k_2 int e gives e'' + k_2 e = 0 on the surface, which "
                        f"no gain schedule inside [12.5, 13.2] can damp.")
            self.p(f"- {text}")
        self.p()
        self.p("What would settle it: the paper's sample time, its friction value, where its "
               "1/(s+1) sits, and whether its RMSE is scored against z_d of eq. (31) or "
               "against the filtered reference. Each of those is one `--set` away in duav.")


def render(data: Dict) -> str:
    return Renderer(data).render()


# ---- check --------------------------------------------------------------------------------------

def _close(a, b, rel: float = 1e-9) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k], rel) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y, rel) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        if not (isinstance(a, (int, float)) and isinstance(b, (int, float))):
            return False
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return abs(a - b) <= rel * max(abs(a), abs(b), 1e-300)
    return a == b


def diff_data(committed: Dict, fresh: Dict, sections: Sequence[str]) -> List[str]:
    """Where fresh differs from committed, for the keys fresh has in the given sections."""
    problems = []
    for section in sections:
        for key, value in fresh.get(section, {}).items():
            old = committed.get(section, {}).get(key)
            if old is None:
                problems.append(f"{section}/{key}: not in the committed data")
            elif not _close(old, value):
                problems.append(f"{section}/{key}: committed {json.dumps(old)[:300]} "
                                f"regenerated {json.dumps(value)[:300]}")
    return problems


def png_fingerprint(path: pathlib.Path) -> Optional[str]:
    from PIL import Image

    with Image.open(path) as im:
        return im.text.get(PNG_KEY)


def quick_cases() -> List[study.Case]:
    """One point per sweep (its last), skipping sample times below 1 ms: every sweep's wiring is
    exercised in seconds."""
    chosen = []
    for sweep in study.SWEEPS:
        points = [p for p in sweep.points
                  if not any(s.startswith("run.sample_time_s=") and float(s.split("=")[1]) < 1e-3
                             for s in p[1])]
        value, sets = points[-1]
        chosen += [study.Case(sweep.name, value, c, sets) for c in sweep.controllers]
    return chosen


def check(duav_run: pathlib.Path, jobs: int, quick: bool, log=print) -> List[str]:
    problems: List[str] = []
    committed = json.loads(DATA.read_text())
    text = DOC.read_text()
    try:
        if render(committed) != text:
            problems.append("docs/reproduction.md is not the rendering of "
                            "docs/img/reproduction.json (edited by hand, or the renderer "
                            "changed: rerun scripts/reproduce.sh)")
    except OutOfDate as e:
        problems.append(f"the committed data contradicts the report's text: {e}")
    for name, info in committed["figures"].items():
        path = IMG_DIR / name
        if not path.is_file() or path.stat().st_size == 0:
            problems.append(f"docs/img/{name} is missing or empty")
        elif png_fingerprint(path) != info["data_sha256"]:
            problems.append(f"docs/img/{name} does not show the data recorded for it")
    with tempfile.TemporaryDirectory(prefix="duav-reproduce-") as tmp:
        work = pathlib.Path(tmp) / "work"
        fresh = build(duav_run, work, None, jobs, cases=quick_cases() if quick else None, log=log)
        problems += diff_data(committed, fresh, ["showcases", "cases"])
        problems += diff_data(committed["derived"], fresh["derived"], ["scenario", "showcase"])
        for name, info in fresh["figures"].items():
            old = committed["figures"].get(name)
            if old is None or old["data_sha256"] != info["data_sha256"]:
                problems.append(f"figure {name}: regenerated data differ from the committed")
        if not quick:
            try:
                if render(fresh) != text:
                    problems.append("the regenerated report differs from docs/reproduction.md")
            except OutOfDate as e:
                problems.append(f"the regenerated data contradict the report's text: {e}")
    return problems


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="reproduce", description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true",
                        help="regenerate into a scratch folder and compare with the commit")
    parser.add_argument("--quick", action="store_true",
                        help="with --check: showcases and one point per sweep only")
    parser.add_argument("--jobs", type=int, default=2, help="duav_run processes at a time")
    parser.add_argument("--work", help="keep the runs in this folder (default: a scratch folder)")
    parser.add_argument("--reuse", metavar="WORK",
                        help="render from the data and figures a previous --work run left")
    parser.add_argument("--duav-run", help="the duav_run to use (default $DUAV_RUN, build/)")
    args = parser.parse_args(argv)
    duav_run = (pathlib.Path(args.duav_run) if args.duav_run
                else None if args.reuse else study.find_duav_run())

    if args.check:
        problems = check(duav_run, args.jobs, args.quick)
        for p in problems:
            print(f"reproduce --check: {p}", file=sys.stderr)
        print("reproduce --check: " + ("FAILED" if problems else "the committed report matches"))
        return 1 if problems else 0

    scratch = None
    if args.work or args.reuse:
        work = pathlib.Path(args.work or args.reuse)
    else:
        scratch = tempfile.TemporaryDirectory(prefix="duav-reproduce-")
        work = pathlib.Path(scratch.name)
    try:
        staging = work / "img"
        data = build(duav_run, work, staging, args.jobs, reuse=bool(args.reuse))
        text = render(data)  # before anything is replaced: a stale sentence stops here
        IMG_DIR.mkdir(parents=True, exist_ok=True)
        # docs/img is shared with other documents: remove only figures this report made before
        # (its previous data name them) and no longer shows.
        previous = json.loads(DATA.read_text())["figures"] if DATA.is_file() else {}
        for name in set(previous) - set(data["figures"]):
            (IMG_DIR / name).unlink(missing_ok=True)
        for name in data["figures"]:
            shutil.copyfile(staging / name, IMG_DIR / name)
        DATA.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
        DOC.write_text(text)
    except OutOfDate as e:
        print(f"reproduce: {e}\n  revise the text in scripts/duavplot/report.py, then "
              f"`scripts/reproduce.sh --reuse {work}`" + ("" if args.work else
                                                            " (after rerunning with --work DIR)"),
              file=sys.stderr)
        return 1
    finally:
        if scratch is not None:
            scratch.cleanup()
    print(f"reproduce: wrote {DOC.relative_to(REPO_DIR)} and {len(data['figures'])} figures in "
          f"{IMG_DIR.relative_to(REPO_DIR)}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
