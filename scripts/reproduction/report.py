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

from duav.plot import laws
from duav.plot.cli import PNG_KEY, describe
from duav.plot.figures import Figure, _new, fingerprint, make_figures
from duav.plot.runs import CONTROLLER_NAMES, load_run

from . import study

REPO_DIR = study.REPO_DIR
DOC = REPO_DIR / "docs" / "reproduction.md"
IMG_DIR = REPO_DIR / "docs" / "img"
DATA = IMG_DIR / "reproduction.json"

# Figures copied from each showcase's figures/ folder into docs/img/<showcase>_<stem>.png.
SHOWCASE_FIGURES = {
    "baseline": ("tracking", "corners", "error", "rms_error", "control", "delta2", "k2",
                 "phase_smc", "phase_fsmfc", "membership", "gain_schedule", "command_surface"),
    "prefilter": ("tracking", "corners", "control", "k2", "phase_smc", "phase_fsmfc"),
    "direct": ("tracking", "error", "k2"),
    "damped": ("tracking", "corners", "error", "rms_error", "control", "delta2", "k2",
               "phase_sim_fsmfc", "phase_sim_fsmfc_damped"),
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
        "max_abs_e_ctrl_mm": float(np.max(np.abs(run["control_error_mm"][running]))),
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
        if len({r.controller for r in runs}) < len(runs):
            # The compare mode labels runs of one kind by their run names; so must the
            # fingerprints computed here.
            runs = [load_run(folder / f"sim_{c}", label=f"sim_{c}") for c in sc.controllers]
        derived["showcase"][sc.name] = {c: log_numbers(r) for c, r in zip(sc.controllers, runs)}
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
    if all(f"{sw}/{v}/{c}" in data["cases"] for sw in ("sample_time", "sample_time_prefilter")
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
    for ax, sweep, title in ((axes[0], "sample_time", "no 1/(s+1) (committed configs)"),
                             (axes[1], "sample_time_prefilter", "1/(s+1) as reference prefilter")):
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

    def heading(self, title: str) -> None:
        """A Markdown heading ("## ...") and the blank line after it."""
        self.p(title)
        self.p()

    def para(self, condition: bool, sentence: str, *figures: Tuple[str, str]) -> None:
        """A paragraph that states a claim about the data (claim: it stops the rendering when the
        data no longer support it), then the figures (name, alt text) that show it."""
        self.p(self.claim(condition, sentence))
        self.p()
        for name, alt in figures:
            self.img(name, alt)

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
        self.damped()
        self.prefilter()
        self.sweeps()
        self.conclusion()
        return "\n".join(self.out).rstrip() + "\n"

    # -- facts several sections rely on
    PLACEMENTS = ("none", "reference", "actuator", "sensor")

    def near(self, value: float, c: str, rel: float = CLOSE_REL) -> bool:
        paper = study.PAPER_TABLE4[c]
        return abs(value - paper) / paper <= rel

    def placements_near_table4(self) -> List[str]:
        """The placements of the 1/(s+1) under which both PID and SMC are close to Table 4."""
        return [p for p in self.PLACEMENTS
                if self.near(self.rmse("lag", p, "pid"), "pid")
                and self.near(self.rmse("lag", p, "smc"), "smc")]

    def is_baseline(self, sweep: str, value: str) -> bool:
        """The sweep point is the committed configs' own run (same numbers, same solver work)."""
        return all(self.rec(sweep, value, c)["rmse_mm"] == self.base(c)["rmse_mm"]
                   and self.rec(sweep, value, c)["counters"] == self.base(c)["counters"]
                   for c in study.CONTROLLERS)

    def fsmfc_limit_cycle_runs(self) -> List[Tuple[str, Dict]]:
        """Every distinct F-SMFC run of the study without the prefilter that ran saturated for
        most of the 280 s (the limit cycle), as (sweep and value, record). Sweep points that
        repeat the committed config (or each other) are counted once."""
        out: List[Tuple[str, Dict]] = []
        def identity(rec: Dict):
            return rec["rmse_mm"], rec["chattering_us"], json.dumps(rec["counters"], sort_keys=True)

        seen = {identity(self.base("fsmfc"))}
        for key, rec in sorted(self.d["cases"].items()):
            sweep, value, c = key.split("/")
            sets = next(s for s in study.SWEEPS if s.name == sweep).points
            overrides = dict(sets)[value]
            if (c == "fsmfc" and study.PREFILTER not in overrides
                    and not any(o.startswith("plant.lag.placement=") and o != "plant.lag.placement=none"
                                for o in overrides)
                    and rec["time_saturated_s"] > 100.0 and rec["rmse_mm"] < 100.0
                    and identity(rec) not in seen):
                seen.add(identity(rec))
                out.append((f"`{sweep}` {value}", rec))
        return [("the committed config", self.base("fsmfc"))] + out

    def header(self) -> None:
        self.heading("# Reproducing Table 4 and Figs. 9-16 of Tran et al. (2021)")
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
        near = self.placements_near_table4()
        self.para(
            near == ["none"] and self.is_baseline("lag", "none"),
            "No parameter was tuned toward the paper's numbers, but one reading was chosen with "
            "them in view, and this page says so wherever it matters: where the 1/(s+1) of "
            "section 4 sits (`plant.lag.placement`). The committed configs have no filter at "
            "all, because of the four placements only that one puts both the PID and the SMC "
            "near Table 4 (the verdict and \"Where the 1/(s+1) sits\" below show all four). "
            "Every other reading duav uses where the paper is silent (docs/model.md, "
            "docs/controllers.md) was fixed before these runs; the sweeps below show how far "
            "each of them moves each number.")

    def verdicts(self) -> None:
        self.heading("## Verdict")

        def cell(record: Dict, c: str) -> str:
            text = f"{f4(record['rmse_mm'])} ({pct(record['rmse_mm'], study.PAPER_TABLE4[c])})"
            if record["time_saturated_s"] >= 1.0:
                text += f", saturated {record['time_saturated_s']:.0f} s"
            return text

        rows = []
        for c in study.CONTROLLERS:
            paper = study.PAPER_TABLE4[c]
            b, pf = self.base(c), self.base(c, "prefilter")
            rows.append([CONTROLLER_NAMES[c], repr(paper), cell(b, c),
                         self.verdict(b["rmse_mm"], paper), cell(pf, c),
                         self.verdict(pf["rmse_mm"], paper)])
        self.table(["controller", "Table 4 RMSE [mm]", "duav, configs as committed (no 1/(s+1))",
                    "verdict", "duav, 1/(s+1) as prefilter on z_d", "verdict"], rows)
        self.p(f"\"Reproduced\" means within {REPRODUCED_REL:.0%} of Table 4 and \"close\" within "
               f"{CLOSE_REL:.0%}; the paper does not give the sample time, the friction or where "
               "its 1/(s+1) sits, and the sweeps show that each of those moves the RMSEs by more "
               "than its printed digits.")
        self.p()
        t4 = study.PAPER_TABLE4
        pid, smc, fs = (self.base(c)["rmse_mm"] for c in study.CONTROLLERS)
        pid_p, smc_p, fs_p = (self.base(c, "prefilter")["rmse_mm"] for c in study.CONTROLLERS)
        pf = self.sc["prefilter_rmse_mm"]
        act, sen = self.rmse("lag", "actuator", "fsmfc"), self.rmse("lag", "sensor", "fsmfc")
        self.p("In short:")
        self.p()
        self.p("- " + self.claim(
            self.placements_near_table4() == ["none"] and pid < smc
            and abs(smc_p - pf) < 0.01 and abs(fs_p - pf) < 0.01 and act > 100 and sen > 100,
            f"**The committed configs read the 1/(s+1) as no filter, and that reading was chosen "
            f"knowing Table 4.** The paper does not say where its filter sits. Without it the PID "
            f"({f4(pid)} mm) and the SMC ({f4(smc)} mm) land within {CLOSE_REL:.0%} of Table 4 "
            f"and in its order (PID better than SMC); under no other placement do both. The "
            f"alternatives fail on the paper's own evidence too: as a prefilter on z_d the SMC "
            f"({f4(smc_p)} mm) and the F-SMFC ({f4(fs_p)} mm) follow the filtered reference so "
            f"closely that both score the RMSE of the filter itself, {f4(pf)} mm, so Table 4 "
            f"would measure the filter, not the controllers; in the loop (actuator, sensor) the "
            f"printed F-SMFC diverges ({f4(act)} and {f4(sen)} mm), which contradicts the "
            f"tracking F-SMFC of Figs. 9-16. Because Table 4 informed the choice, the closeness "
            f"of PID and SMC to it is partly a consequence of the choice, not an independent "
            f"confirmation."))
        self.p("- " + self.claim(
            all(self.verdict(self.base(c)["rmse_mm"], t4[c]) == "close, not reproduced"
                for c in ("pid", "smc")),
            f"**PID and SMC are close, not reproduced** ({pct(pid, t4['pid'])} and "
            f"{pct(smc, t4['smc'])}). Neither depends on the sample time; the PID moves with the "
            f"unknown friction, the SMC's error is set by its slow sliding surface "
            f"(1/k_1 = 7.9 s) after every corner of eq. (31), which makes it the worst of the "
            f"three, as in the paper."))
        fs_st = [self.rmse("sample_time", v, "fsmfc") for v in study.SAMPLE_TIMES_MS]
        cycle = self.fsmfc_limit_cycle_runs()
        near_cycle = [f"{k}: {f4(r['rmse_mm'])} mm" for k, r in cycle
                      if self.near(r["rmse_mm"], "fsmfc")]
        sat = self.base("fsmfc")["time_saturated_s"]
        self.p("- " + self.claim(
            max(fs_st) - min(fs_st) > 3.0 and sat > 100.0 and self.verdict(fs, t4["fsmfc"])
            == "not reproduced" and self.verdict(fs_p, t4["fsmfc"]) == "not reproduced",
            f"**The F-SMFC is not reproduced under any reading.** Without the filter it runs in "
            f"a saturated limit cycle ({sat:.0f} s of 280 s at the PWM limits) and its RMSE "
            f"({f4(fs)} mm at 1 ms) jumps between {f4(min(fs_st))} and {f4(max(fs_st))} mm as "
            f"the sample time goes from 0.1 to 10 ms, and as far with the integrator, the noise "
            f"or the friction"
            + (f"; {len(near_cycle)} of the {len(cycle)} distinct limit-cycle runs of this "
               f"study land within {CLOSE_REL:.0%} of Table 4 ({'; '.join(near_cycle)}), which "
               f"is chance, not a property of the controller" if near_cycle else "")
            + ". The law as printed has undamped error dynamics e'' + k_2 e = 0 "
            "(docs/controllers.md, \"Stability of F-SMFC as printed\"): every corner of eq. (31) "
            "changes z_d' in one sample, kicks a mode that nothing damps, and the PWM limits cap "
            f"it. Behind the prefilter the same law tracks smoothly ({f4(fs_p)} mm), because the "
            f"filtered reference has no corners left to kick it, but it then scores the filter's "
            f"RMSE, like the SMC."))
        rank_b = sorted(study.CONTROLLERS, key=lambda c: self.base(c)["rmse_mm"])
        rank_p = sorted(study.CONTROLLERS, key=lambda c: self.base(c, "prefilter")["rmse_mm"])
        paper_rank = sorted(study.CONTROLLERS, key=lambda c: study.PAPER_TABLE4[c])

        def ranking(rank: List[str]) -> str:
            return " < ".join(CONTROLLER_NAMES[c] for c in rank)

        def verdict(rank: List[str]) -> str:
            return "as in the paper" if rank == paper_rank else "not the paper's order"

        self.p(f"- The paper's ranking is {ranking(paper_rank)}. With the committed configs duav "
               f"gets {ranking(rank_b)} ({verdict(rank_b)}"
               + ("; the F-SMFC's place there is that of the limit cycle above" if
                  rank_b[0] == "fsmfc" else "")
               + f"); behind the prefilter {ranking(rank_p)} ({verdict(rank_p)}; SMC and F-SMFC "
               f"differ by {abs(smc_p - fs_p):.4f} mm, both at the filter's RMSE).")
        self.p()

    def setup(self) -> None:
        self.heading("## What duav ran")
        self.p("The configs `configs/sim_pid.yaml`, `sim_smc.yaml`, `sim_fsmfc.yaml` (same "
               "scenario, seed and disturbance), with these readings of what the paper leaves "
               "open:")
        self.p()
        cvode = self.is_baseline("integrator", "cvode")
        self.table(["reading", "value", "key", "swept below"], [
            ["units", "z in mm, PWM in us (b = 0.024674, c = -0.442705)", "-", "-"],
            ["sample time", "1 ms", "`run.sample_time_s`", "0.1-10 ms"],
            ["the 1/(s+1) of section 4", "none (chosen knowing Table 4: see the verdict)",
             "`plant.lag.placement`", "none, reference, actuator, sensor"],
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
            ["integrator", self.claim(cvode, "CVODE (every config)"),
             "`integrator.method`", "CVODE, RK4, RK4 x10"],
        ], align=["---", "---", "---", "---"])
        self.p("Metrics judge the true z against z_d as eq. (31) defines it (behind the "
               "prefilter too, not against the filtered reference), over every 1-ms sample: "
               "e = z - z_d, RMSE = sqrt(mean e^2) as in Table 4.")
        self.p()

    def metric_rows(self, showcase: str) -> List[List[str]]:
        rows = [["RMSE (Table 4) [mm]"] + [repr(study.PAPER_TABLE4[c]) for c in study.CONTROLLERS]
                + [f4(self.base(c, showcase)["rmse_mm"]) for c in study.CONTROLLERS]]
        for key, title, digits in (("mae_mm", "MAE [mm]", 4),
                                   ("max_abs_error_mm", "max abs e [mm]", 3),
                                   ("iae_mm_s", "IAE [mm s]", 1),
                                   ("chattering_us", "chattering, total variation [us]", 0),
                                   ("mean_abs_tau_u_us", "mean abs tau_u [us]", 2),
                                   ("time_saturated_s", "time saturated [s]", 3)):
            rows.append([title] + ["-"] * 3 + [f"{self.base(c, showcase)[key]:.{digits}f}"
                                               for c in study.CONTROLLERS])
        return rows

    METRIC_HEADER = ["metric", "paper PID", "paper SMC", "paper F-SMFC", "duav PID", "duav SMC",
                     "duav F-SMFC"]

    def segment_table(self, showcase: str) -> List[float]:
        segs = self.base("pid", showcase)["segments"]
        header = ["segment"] + [CONTROLLER_NAMES[c] for c in study.CONTROLLERS]
        rows = []
        for i, s in enumerate(segs):
            rows.append([f"{s['kind']} {s['start_s']:g}-{s['end_s']:g} s"]
                        + [f4(self.base(c, showcase)["segments"][i]["rmse_mm"])
                           for c in study.CONTROLLERS])
        self.table(header, rows)
        return segs

    def seg(self, c: str, start_s: float, showcase: str = "baseline") -> float:
        for s in self.base(c, showcase)["segments"]:
            if s["start_s"] == start_s:
                return s["rmse_mm"]
        raise OutOfDate(f"no segment starting at {start_s} s")

    def baseline(self) -> None:
        self.heading("## Table 4 beside duav (configs as committed)")
        self.table(self.METRIC_HEADER, self.metric_rows("baseline"))
        self.p("Per segment (RMSE [mm] over each ramp and hold of eq. 31):")
        self.p()
        self.segment_table("baseline")
        pid_r = [self.seg("pid", t) for t in (0, 60)]
        pid_h = [self.seg("pid", t) for t in (30, 90)]
        smc_r, smc_h = self.seg("smc", 0), self.seg("smc", 30)
        # The printed F-SMFC's segments, ranked against the other two from the data: its limit
        # cycle, not its tracking, sets them, so which segments it wins is not a property to assume.
        segs = self.base("pid")["segments"]
        per = {c: [s["rmse_mm"] for s in self.base(c)["segments"]] for c in study.CONTROLLERS}
        wins = sum(f < min(a, b) for a, b, f in zip(per["pid"], per["smc"], per["fsmfc"]))
        lo, hi = int(np.argmin(per["fsmfc"])), int(np.argmax(per["fsmfc"]))
        def name(i: int) -> str:
            return f"{segs[i]['kind']} {segs[i]['start_s']:g}-{segs[i]['end_s']:g} s"
        self.para(
            min(pid_r) > max(pid_h) and smc_h > smc_r
            and self.base("fsmfc")["time_saturated_s"] > 140.0,
            f"Without a filter the controllers meet the corners of eq. (31) as they are: z_d' "
            f"changes by 10 or 20/3 mm/s from one sample to the next. The PID lags every ramp; "
            f"its worst segments are the two ascents ({f4(pid_r[0])} and {f4(pid_r[1])} mm). The "
            f"SMC's error outlasts the corners: after each one its state must reach the surface "
            f"sigma_1 = e' + k_1 e and then slides in with the time constant 1/k_1 = 7.9 s, so "
            f"the hold after the first ascent carries more error than the ascent itself "
            f"({f4(smc_h)} against {f4(smc_r)} mm). The F-SMFC's segment RMSEs measure its "
            f"limit cycle (Figures, below), not tracking: from {f4(per['fsmfc'][lo])} mm "
            f"({name(lo)}) to {f4(per['fsmfc'][hi])} mm ({name(hi)}), the smallest of the three "
            f"in {wins} of {len(segs)} segments.")

    def figures(self) -> None:
        self.heading("## Figures (cf. Figs. 9-16)")
        cmd = " ".join(study.showcase_command("build/apps/duav_run", study.SHOWCASES[0],
                                              "out/compare"))
        self.p("Made by")
        self.p()
        self.p("```sh")
        self.p(cmd)
        self.p("```")
        self.p()
        self.p("which runs the three committed configs and then `scripts/duav_plot.py` on their "
               "`run.lcmlog`, writing `out/compare/figures/`; the prefilter and direct-mapping "
               "figures further down add `--set " + study.PREFILTER + "` and "
               "`--set controller.fsmfc.mapping=direct`. Fig. 9, the tracking:")
        self.p()
        self.img("baseline_tracking.png", "altitude tracking, PID, SMC and F-SMFC")
        pid, smc, fs = (self.log(c)["hold_overshoot_mm"] for c in study.CONTROLLERS)
        # Where the printed F-SMFC's overshoot ranks against the other two, corner by corner: a
        # phase of its limit cycle, so the ranking is read from the data, not assumed.
        least = [k for k, a, b, f in zip("ABCD", pid, smc, fs) if f < min(a, b)]
        most = [k for k, a, b, f in zip("ABCD", pid, smc, fs) if f > max(a, b)]
        if len(least) == 4:
            rank = "overshoots least at every corner"
        else:
            rank = (f"overshoots less than both at {', '.join(least) or 'no corner'}"
                    + (f" and more than both at {', '.join(most)}" if most else ""))
        self.para(
            len(pid) == len(smc) == len(fs) == 4 and min(pid + smc) > 5.0
            and self.base("fsmfc")["time_saturated_s"] > 140.0,
            f"Fig. 10, the corners A-D: without a prefilter every controller overshoots the "
            f"holds of eq. (31): the PID by {', '.join(f'{v:.1f}' for v in pid)} mm, the SMC by "
            f"{', '.join(f'{v:.1f}' for v in smc)} mm (it arrives late and slides in slowly), "
            f"the F-SMFC by {', '.join(f'{v:.1f}' for v in fs)} mm. The paper's F-SMFC makes "
            f"\"the quickest responses\" at the corners (section 4); duav's does not settle: "
            f"it oscillates about every hold, the limit cycle (saturated more than half the "
            f"run), so its overshoot is where that cycle happens to be when a hold begins: it "
            f"{rank}.",
            ("baseline_corners.png", "corner details"))
        self.p("Figs. 11 and 12, the error against eq. (31) and its running RMS:")
        self.p()
        self.img("baseline_error.png", "tracking error")
        self.img("baseline_rms_error.png", "running RMS error")
        b = {c: self.base(c) for c in study.CONTROLLERS}
        self.para(
            b["smc"]["chattering_us"] > 100 * b["pid"]["chattering_us"]
            and b["fsmfc"]["mean_abs_tau_u_us"] > 5 * b["pid"]["mean_abs_tau_u_us"],
            f"Fig. 22, the control signal. The SMC's sign(sigma_1) switches the command by "
            f"2 delta_1/b = 57 us from one sample to the next: a total variation of "
            f"{b['smc']['chattering_us']:.3g} us over the run, against "
            f"{b['pid']['chattering_us']:.3g} us for the PID. The F-SMFC's limit cycle swings "
            f"the command between the PWM limits ({b['fsmfc']['time_saturated_s']:.0f} s "
            f"saturated, mean abs tau_u {b['fsmfc']['mean_abs_tau_u_us']:.0f} us against the "
            f"PID's {b['pid']['mean_abs_tau_u_us']:.0f} us).",
            ("baseline_control.png", "control signal"))
        lg = self.log("fsmfc")
        same = (self.rec("fuzzy_input", "e", "fsmfc") == self.rec("fuzzy_input", "|e|", "fsmfc"))
        self.para(
            lg["share_beyond_rule1"] > 0.0 and lg["max_abs_e_ctrl_mm"] > 3.0 and same,
            f"Figs. 13-14, delta_2 and k_2. The scheduler does move, as in the paper's "
            f"Figs. 13-14: the limit cycle's error reaches {lg['max_abs_e_ctrl_mm']:.1f} mm, "
            f"beyond the first membership function's peak at 3 mm, so k_2 runs from "
            f"{lg['k2_min']:.4g} to {lg['k2_max']:.4g} and delta_2 from {lg['delta2_min']:g} to "
            f"{lg['delta2_max']:g} (first rule left in {100 * lg['share_beyond_rule1']:.0f} % of "
            f"the samples). It changes nothing: beyond |e| = 3 mm, where the rules differ, the "
            f"k_2 e_2 term alone asks for at least 12.65 x 3 / b = 1538 us from hover, far "
            f"outside the PWM range (-598..+402 us around hover), so the applied command is the "
            f"same whatever k_2. "
            f"Reading the fuzzy input as e instead of |e| gives a bit-identical run (below). And "
            f"k_2 could only change the frequency of the undamped mode, sqrt(k_2) = 3.56-3.63 "
            f"rad/s, not its damping.",
            ("baseline_delta2.png", "delta_2"),
            ("baseline_k2.png", "k_2"))
        es, ef = self.log("smc")["max_abs_e_ctrl_mm"], self.log("fsmfc")["max_abs_e_ctrl_mm"]
        self.para(
            es > ef,
            f"Figs. 15-16, phase portraits of the controller's error (measured z minus z_d) "
            f"with the sliding line of eq. (5), and for the F-SMFC also in the (int e, e') plane "
            f"where its surface of eq. (16) is a line. The SMC's error reaches "
            f"{es:.1f} mm after the corners and slides back along its line; the F-SMFC's "
            f"({ef:.1f} mm at most) circles instead of converging.",
            ("baseline_phase_smc.png", "phase portrait SMC"),
            ("baseline_phase_fsmfc.png", "phase portrait F-SMFC"))
        self.p("Figs. 6-7, the membership functions of Table 3, the schedule they produce "
               "(with the logged samples of the run as points) and the F-SMFC command over "
               "(e, e') on a hold, after the PWM limits:")
        self.p()
        self.img("baseline_membership.png", "membership functions")
        self.img("baseline_gain_schedule.png", "gain schedule")
        self.img("baseline_command_surface.png", "command surface")

    def damped(self) -> None:
        fs = study.FSMFC_DAMPED
        self.heading("## The damped F-SMFC beside the printed law")
        sc = next(s for s in study.SHOWCASES if s.name == "damped")
        self.p("`configs/sim_fsmfc_damped.yaml` is `sim_fsmfc.yaml` with "
               "`controller.fsmfc.surface: damped`: sigma_2 = e_2' + lambda e_2 + k_2 int e_2 with "
               "lambda = max(2 sqrt(k_2), 2 T_L k_2), T_L = 1 s (docs/controllers.md, \"Readings "
               "of the F-SMFC surface\", derives it and compares the readings). Everything else, "
               "Table 3 included, is the printed law's. Made by")
        self.p()
        self.p("```sh")
        self.p(" ".join(study.showcase_command("build/apps/duav_run", sc, "out/compare_damped")))
        self.p("```")
        self.p()
        pr, dm = self.base("fsmfc", "damped"), self.base(fs, "damped")
        keys = (("rmse_mm", "RMSE [mm]", 4), ("mae_mm", "MAE [mm]", 4),
                ("max_abs_error_mm", "max abs e [mm]", 3), ("iae_mm_s", "IAE [mm s]", 1),
                ("chattering_us", "chattering, total variation [us]", 0),
                ("mean_abs_tau_u_us", "mean abs tau_u [us]", 2),
                ("time_saturated_s", "time saturated [s]", 3))
        rows = [[title, repr(study.PAPER_TABLE4["fsmfc"]) if key == "rmse_mm" else "-",
                 f"{pr[key]:.{d}f}", f"{dm[key]:.{d}f}"] for key, title, d in keys]
        self.table(["metric", "paper F-SMFC", "duav F-SMFC printed", "duav F-SMFC damped"], rows)
        b = {c: self.base(c) for c in study.CONTROLLERS}
        self.para(
            pr == b["fsmfc"] and dm["time_saturated_s"] < 0.05 * 280.0
            and pr["time_saturated_s"] > 0.5 * 280.0,
            f"The printed column is the baseline's F-SMFC run, unchanged. The damped law touches "
            f"the PWM limits only at the corners of eq. (31), where z_d' jumps and the vehicle "
            f"needs about a second at full thrust to turn: {dm['time_saturated_s']:.1f} s of "
            f"280 s ({100 * dm['time_saturated_s'] / 280:.1f} %), against the printed law's "
            f"{pr['time_saturated_s']:.0f} s.")
        self.para(
            dm["rmse_mm"] < min(b["pid"]["rmse_mm"], b["smc"]["rmse_mm"])
            and dm["chattering_us"] < b["smc"]["chattering_us"]
            and dm["chattering_us"] < 0.2 * pr["chattering_us"]
            and abs(dm["rmse_mm"] - study.PAPER_TABLE4["fsmfc"]) > 5.0,
            f"Against the paper's claims: its RMSE ({f4(dm['rmse_mm'])} mm) is below the PID's "
            f"and the SMC's ({f4(b['pid']['rmse_mm'])} and {f4(b['smc']['rmse_mm'])} mm), its "
            f"total variation ({dm['chattering_us']:.3g} us) below the SMC's "
            f"({b['smc']['chattering_us']:.3g} us) and the printed law's "
            f"({pr['chattering_us']:.3g} us). It is nowhere near Table 4's "
            f"{study.PAPER_TABLE4['fsmfc']} mm, and neither number was aimed at: with Table 3's "
            f"k_2 any Hurwitz surface tracks eq. (31) to well under a millimetre between the "
            f"corners, so the damped law's RMSE is no evidence about how the paper scored its "
            f"F-SMFC.")
        self.p("Figs. 9-12 and 22 for both laws: tracking, the corners, the error and its running "
               "RMS, the control signal.")
        self.p()
        for stem, alt in (("tracking", "altitude tracking, printed and damped F-SMFC"),
                          ("corners", "corner details"), ("error", "tracking error"),
                          ("rms_error", "running RMS error"), ("control", "control signal")):
            self.img(f"damped_{stem}.png", alt)
        lg = self.log(fs, "damped")
        self.para(
            lg["k2_max"] > lg["k2_min"] and lg["share_beyond_rule1"] < 0.05,
            f"Figs. 13-14: the damped law's schedule moves only at the corners, where |e| "
            f"passes 3 mm (max {lg['max_abs_e_ctrl_mm']:.1f} mm): k_2 from {lg['k2_min']:.4g} to "
            f"{lg['k2_max']:.4g}, the first rule left in {100 * lg['share_beyond_rule1']:.1f} % "
            f"of the samples.",
            ("damped_delta2.png", "delta_2, printed and damped"),
            ("damped_k2.png", "k_2, printed and damped"))
        self.p("Fig. 16, the phase portraits: the printed law circles; the damped law's error "
               "returns to the origin after every corner along the slow eigenvector e' = -0.51 e "
               "of s^2 + lambda s + k_2 (poles -0.51 and -24.8 1/s), a stable node. In the right "
               "panel its sigma_2 stays off the surface line: the saturated seconds at the "
               "corners wind up int e, and delta_2 phi(sigma_2) (at most 0.004 |sigma_2|) is too "
               "weak to bring sigma_2 back; the e-dynamics e'' + lambda e' + k_2 e = sigma_2' do "
               "not need it (docs/controllers.md).")
        self.p()
        self.img("damped_phase_sim_fsmfc.png", "phase portrait, printed F-SMFC")
        self.img("damped_phase_sim_fsmfc_damped.png", "phase portrait, damped F-SMFC")

    def prefilter(self) -> None:
        self.heading("## The alternative reading: the 1/(s+1) as a prefilter on z_d")
        self.p(f"`--set {study.PREFILTER}`: the controllers track z_d through 1/(s+1) (its "
               "value, slope and acceleration, so z_d'' fed forward is finite at the corners), "
               "while the metrics still judge z against eq. (31). This is the reading under "
               "which the printed F-SMFC flies smoothly, and the one the rig configs "
               "`configs/hw_*.yaml` keep (docs/model.md says why).")
        self.p()
        rows = self.metric_rows("prefilter")
        rows.append(["RMSE against the tracked (prefiltered) reference [mm], 10-ms log"]
                    + ["-"] * 3 + [f4(self.log(c, "prefilter")["rmse_vs_tracked_mm"])
                                   for c in study.CONTROLLERS])
        self.table(self.METRIC_HEADER, rows)
        pf = self.sc["prefilter_rmse_mm"]
        smc_t = self.log("smc", "prefilter")["rmse_vs_tracked_mm"]
        fs_t = self.log("fsmfc", "prefilter")["rmse_vs_tracked_mm"]
        pid_p = self.base("pid", "prefilter")["rmse_mm"]
        self.para(
            smc_t < 0.05 and fs_t < 0.05 and not self.near(pid_p, "pid"),
            f"The last row is the key to this table. Against the reference they actually track, "
            f"the SMC and the F-SMFC are off by {smc_t:.4f} and {fs_t:.4f} mm RMS; a vehicle that "
            f"followed the filtered reference perfectly would score {f4(pf)} mm against eq. (31) "
            f"(computed exactly, without a plant). Were Table 4 scored against the filtered "
            f"reference, SMC and F-SMFC would be near 0; scored against eq. (31), they are at "
            f"the filter's {f4(pf)}. Neither is 14.2 or 11.3, and the PID lands "
            f"{pct(pid_p, study.PAPER_TABLE4['pid'])} from Table 4: this is why the committed "
            f"configs do not use this reading.")
        self.p("Per segment:")
        self.p()
        self.segment_table("prefilter")
        self.p("The ramps carry the error: the 1/(s+1) lags a ramp of slope v by v x 1 s "
               "(10 mm on the ascents, 6.7 mm on the descents), and every corner starts a "
               "transient.")
        self.p()
        self.img("prefilter_tracking.png", "prefilter: tracking")
        dev = self.log("pid", "prefilter")["hold_overshoot_mm"]
        others = (self.log("smc", "prefilter")["hold_overshoot_mm"]
                  + self.log("fsmfc", "prefilter")["hold_overshoot_mm"])
        self.para(
            len(dev) == 4 and min(dev) > 5.0 and max(others) < 0.5,
            f"At the corners the SMC and the F-SMFC lie on the dotted prefiltered reference and "
            f"arrive at each hold without overshoot (at most {max(others):.2f} mm); the PID lags "
            f"on the ramps and overshoots the four holds by "
            f"{', '.join(f'{v:.1f}' for v in dev)} mm.",
            ("prefilter_corners.png", "prefilter: corners"))
        ev = self.base("smc", "prefilter")["counters"].get("integrator_root_events", 0)
        ev_b = self.base("smc")["counters"].get("integrator_root_events", 0)
        self.para(
            ev > 100 * max(ev_b, 1),
            f"The control signal: the SMC tracks to micrometres, so its relay switches around "
            f"the vehicle's friction at almost every sample of the holds, and the vehicle sticks "
            f"and slips ({ev} friction events in the run, against {ev_b} without the filter); "
            f"the F-SMFC stays in its linear range "
            f"({self.base('fsmfc', 'prefilter')['time_saturated_s']:.1f} s saturated).",
            ("prefilter_control.png", "prefilter: control signal"))
        lg = self.log("fsmfc", "prefilter")
        self.para(
            lg["max_abs_e_ctrl_mm"] < 3.0 and lg["share_beyond_rule1"] == 0.0,
            f"The F-SMFC's error against its tracked reference never exceeds "
            f"{lg['max_abs_e_ctrl_mm']:.3f} mm, inside the left shoulder of the first membership "
            f"function, so the scheduler never leaves its first rule: k_2 = {lg['k2_min']:g} and "
            f"delta_2 = {lg['delta2_min']:g} throughout, unlike the paper's Figs. 13-14, where "
            f"both move.",
            ("prefilter_k2.png", "prefilter: k_2"))
        es = self.log("smc", "prefilter")["max_abs_e_ctrl_mm"]
        ef = lg["max_abs_e_ctrl_mm"]
        self.para(
            es < 0.1 and ef < 0.1,
            f"Phase portraits (error against the tracked reference): the errors stay below "
            f"{1000 * es:.0f} um (SMC) and {1000 * ef:.0f} um (F-SMFC).",
            ("prefilter_phase_smc.png", "prefilter: SMC phase portrait"),
            ("prefilter_phase_fsmfc.png", "prefilter: F-SMFC phase portrait"))

    def sweeps(self) -> None:
        self.heading("## What moves each number")
        self.p("Each table is one `duav_run` per cell: the committed configs with the `--set` "
               "overrides the row names. A note in brackets says when a run is not a tracking "
               "run any more, or ran saturated for a second or more.")
        self.p()
        self.sample_time()
        self.lag()
        self.noise()
        self.friction()
        self.readings()
        self.integrator()

    def sample_time(self) -> None:
        self.heading("### Sample time (0.1-10 ms)")
        self.p("Without the 1/(s+1) (the committed configs):")
        self.p()
        self.sweep_table("sample_time", "sample time [ms]")
        self.p("With the 1/(s+1) as reference prefilter:")
        self.p()
        self.sweep_table("sample_time_prefilter", "sample time [ms]")
        self.img("sweep_sample_time.png", "RMSE against sample time")

        def spread(sweep, c, values=study.SAMPLE_TIMES_MS):
            v = [self.rmse(sweep, x, c) for x in values]
            return max(v) - min(v)

        fs10 = self.rec("sample_time_prefilter", "10", "fsmfc")
        fs_sat = [self.rec("sample_time", v, "fsmfc")["time_saturated_s"]
                  for v in study.SAMPLE_TIMES_MS]
        self.para(
            all(spread(sw, c) < 0.1 for sw in ("sample_time", "sample_time_prefilter")
                for c in ("pid", "smc")),
            f"PID and SMC do not depend on the sample time (spread below 0.1 mm over two "
            f"decades, with or without the filter): their closed loops are slow (PID poles at "
            f"23-26 s, SMC surface 7.9 s) next to any of these samples. So the sample time cannot "
            f"explain their distance from Table 4.")
        self.para(
            min(fs_sat) > 100.0 and spread("sample_time_prefilter", "fsmfc",
                                           study.SAMPLE_TIMES_MS[:5]) < 0.01
            and fs10["time_saturated_s"] > 10.0,
            f"Without the filter the corners of eq. (31) kick the F-SMFC into its saturated "
            f"limit cycle at every sample time ({min(fs_sat):.0f}-{max(fs_sat):.0f} s of 280 s "
            f"saturated), and its RMSE is no smooth function of the sample time at all. Behind "
            f"the prefilter it is at the filter's RMSE up to 2 ms; at 10 ms it starts to break "
            f"({f4(fs10['rmse_mm'])} mm, {fs10['time_saturated_s']:.0f} s saturated): sampled "
            f"with zero-order hold, its undamped loop grows by |lambda| = sqrt(1 + k_2 T^2 / 2) "
            f"per sample, e-folding in 32 s at 10 ms against 316 s at 1 ms.")

    def lag(self) -> None:
        self.heading("### Where the 1/(s+1) sits")
        self.sweep_table("lag", "placement")
        act = self.rec("lag", "actuator", "fsmfc")
        sen = self.rec("lag", "sensor", "fsmfc")
        self.para(
            act["rmse_mm"] > 100 and sen["rmse_mm"] > 100,
            f"Inside the loop (on the actuator or on the sensor) the filter destabilises the "
            f"F-SMFC ({f4(act['rmse_mm'])} and {f4(sen['rmse_mm'])} mm against eq. (31), "
            f"saturated {act['time_saturated_s']:.0f} and {sen['time_saturated_s']:.0f} s): "
            f"s^2 (s + 1) + k_2 has the right-half-plane roots 0.858 +- 1.981j, an e-folding "
            f"time of 1.2 s (docs/controllers.md). The paper's Figs. 9-16 show a tracking "
            f"F-SMFC, so its filter cannot have been in the loop with this law, whatever eq. "
            f"(30)'s initial tau_u suggests.")
        pid = {p: self.rmse("lag", p, "pid") for p in self.PLACEMENTS}
        smc = {p: self.rmse("lag", p, "smc") for p in self.PLACEMENTS}
        t4 = study.PAPER_TABLE4
        near = self.placements_near_table4()
        self.para(
            near == ["none"] and pid["none"] < t4["pid"] < pid["reference"] and pid["none"]
            < smc["none"] and smc["reference"] < pid["reference"],
            f"**This table, Table 4 included, is the evidence for the committed reading.** For "
            f"the PID, Table 4's {t4['pid']!r} mm lies between no filter ({f4(pid['none'])}) and "
            f"the prefilter ({f4(pid['reference'])}); in the loop the filter costs more "
            f"({f4(pid['actuator'])} on the actuator, {f4(pid['sensor'])} on the sensor). The "
            f"SMC scores {f4(smc['none'])} without the filter, {f4(smc['reference'])} behind the "
            f"prefilter (the filter's RMSE), {f4(smc['actuator'])} and {f4(smc['sensor'])} in the "
            f"loop. Only `none` puts both within {CLOSE_REL:.0%} of Table 4 and orders them as "
            f"the paper does (PID better than SMC; the prefilter reverses them). Had the paper "
            f"printed no Table 4, `reference`, under which all three of its laws track smoothly, "
            f"would have been as defensible a reading; the choice of `none` rests on the paper's "
            f"results as much as on its text, and the F-SMFC pays for it with its limit cycle.")

    def noise(self) -> None:
        self.heading("### Sensing noise")
        self.p("d_s of eq. (3), Gaussian on the measured z, seeded; the paper gives no level. "
               "With the velocity as a raw backward difference of the measured z (the default):")
        self.p()
        self.sweep_table("noise", "std [mm]")
        self.p("With a 20-ms first-order filter on that difference "
               "(`estimator.filter_time_constant_s=0.02`):")
        self.p()
        self.sweep_table("noise_filtered", "std [mm]")
        values = [v for v, _ in next(s for s in study.SWEEPS if s.name == "noise").points]
        p01 = self.rec("noise", "0.1", "pid")
        s01 = self.rec("noise", "0.1", "smc")
        fs = [self.rmse("noise", v, "fsmfc") for v in values]
        self.para(
            p01["time_saturated_s"] > 50 and s01["rmse_mm"] > 100 and max(fs) < 30.0,
            f"A backward difference at 1 ms turns 0.1 mm of noise into sqrt(2) x 0.1 / 0.001 = "
            f"141 mm/s of velocity noise. The PID multiplies it by K_D = 4.858 (690 us) and "
            f"saturates ({p01['time_saturated_s']:.0f} s); the SMC, whose k_1 e'/b term and "
            f"sign(sigma_1) see it too, is clipped asymmetrically by the PWM limits "
            f"(-580..+420 us around tau_ESC0) and loses its mean thrust. The F-SMFC keeps following "
            f"the trapezoid at every level (at most {max(fs):.1f} mm RMS), in the same saturated "
            f"limit cycle, whose RMSE the noise moves up and down "
            f"({', '.join(f4(v) for v in fs)} mm) as erratically as the sample time does: it is "
            f"a relay already, and uses the velocity only inside its delta_2 term. Noise is "
            f"therefore no route to Table 4: it moves the PID and the SMC away from it.")
        pf1 = self.rec("noise_filtered", "1", "pid")
        sf1 = self.rec("noise_filtered", "1", "smc")
        self.para(
            self.near(pf1["rmse_mm"], "pid") and not self.near(sf1["rmse_mm"], "smc"),
            f"The velocity filter keeps the PID near its noise-free value up to 1 mm of noise "
            f"({f4(pf1['rmse_mm'])} mm); the SMC, whose sign(sigma_1) switches on the filtered "
            f"velocity too, still degrades ({f4(sf1['rmse_mm'])} mm at 1 mm).")

    def friction(self) -> None:
        self.heading("### Coulomb friction")
        self.p("fbar_b of eq. (2): the paper names it but gives no value; duav defaults to "
               "0.0005 N. The controllers' nominal model follows the plant's value (SMC and "
               "F-SMFC compensate it as eq. (9) and (18) do; the PID has no model).")
        self.p()
        self.sweep_table("friction", "fbar_b [N]")
        self.p("With the 1/(s+1) as reference prefilter:")
        self.p()
        self.sweep_table("friction_prefilter", "fbar_b [N]")
        lift = self.sc["liftoff_friction_N"]
        p0, p5 = self.rmse("friction", "0", "pid"), self.rmse("friction", "0.0005", "pid")
        p50 = self.rmse("friction", "0.005", "pid")
        s0, s50 = self.rmse("friction", "0", "smc"), self.rmse("friction", "0.005", "smc")
        sp50 = self.rmse("friction_prefilter", "0.005", "smc")
        sp0 = self.rmse("friction_prefilter", "0", "smc")
        fs = [self.rmse("friction", v, "fsmfc") for v in ("0", "0.0005", "0.005")]
        self.para(
            p0 < p5 < p50 and self.rmse("friction", "0.05", "pid") > 300
            and all(self.rmse("friction", "0.05", c) > 300 for c in study.CONTROLLERS),
            f"Friction is the one open parameter the PID is sensitive to: {f4(p0)} mm without, "
            f"{f4(p5)} at 0.0005 N, {f4(p50)} at 0.005 N (stick-slip at every reversal of z'). "
            f"Above {lift:.4f} N no controller flies: static friction then exceeds the "
            f"b (2000 - 1580) + c = 9.92 mm/s^2 that full PWM gives, and the vehicle stays on "
            f"the ground (RMSE = RMS of z_d = {f4(self.sc['rms_z_d_mm'])} mm).")
        self.para(
            s50 > 100 and s0 < 20 and abs(sp50 - sp0) < 0.1,
            f"Without the filter the SMC is not robust to friction: at 0.005 N it loses the "
            f"reference ({f4(s50)} mm, against {f4(s0)} without friction), although its model "
            f"compensates the same value; behind the prefilter the same friction costs it "
            f"{abs(sp50 - sp0):.4f} mm. The F-SMFC's RMSE moves erratically "
            f"({', '.join(f4(v) for v in fs)} mm for 0, 0.0005 and 0.005 N), as everything "
            f"moves its limit cycle.")

    def readings(self) -> None:
        self.p("### The readings of eq. (9), eq. (24), the scheduler, the disturbance, "
               "the velocity")
        self.p()
        rows = []
        for sweep, title in (("eq9", "eq. (9): 1/b multiplies"),
                             ("eq9_prefilter", "eq. (9), behind the prefilter"),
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
        rp = self.rec("eq9_prefilter", "reference only", "smc")
        self.para(
            ro["rmse_mm"] > 300 and rp["rmse_mm"] > 300,
            f"**Eq. (9) read literally** (1/b on z_d'' only) adds accelerations to "
            f"microseconds: the hover term becomes -c = 0.44 us instead of -c/b = 17.94 us and "
            f"the SMC cannot lift the vehicle ({f4(ro['rmse_mm'])} mm, {f4(rp['rmse_mm'])} behind "
            f"the prefilter). The whole-law reading is the only one that flies.")
        d = self.rec("eq24", "direct", "fsmfc")
        lg = self.log("fsmfc", "direct")
        paper = study.PAPER_TABLE4["fsmfc"]
        self.para(
            paper < d["rmse_mm"] < 1.2 * paper and lg["share_beyond_rule1"] > 0.5
            and d["time_saturated_s"] < 1.0 and min(lg["hold_overshoot_mm"]) > 5.0,
            f"**Eq. (24) read literally** (tau_v sent to the ESC as microseconds) gives "
            f"{f4(d['rmse_mm'])} mm, {pct(d['rmse_mm'], paper)} from Table 4's 11.27 "
            f"({self.verdict(d['rmse_mm'], paper)}), without saturating, and its scheduler "
            f"moves over its whole range (k_2 from {lg['k2_min']:.4g} to {lg['k2_max']:.4g}, "
            f"first rule left in {100 * lg['share_beyond_rule1']:.0f} % of the samples), as in "
            f"the paper's Figs. 13-14. But the loop is then e'' + b k_2 e = c + d: undamped at "
            f"sqrt(b k_2) = 0.56 rad/s (period 11 s) with an uncompensated offset "
            f"c/(b k_2) = -1.4 mm, so the vehicle oscillates around the reference and "
            f"overshoots the holds by {', '.join(f'{v:.1f}' for v in lg['hold_overshoot_mm'])} mm "
            f"(figures below). duav does not adopt it: eq. (18) and (23) derive the inverse "
            f"dynamics (docs/controllers.md), and the closeness to Table 4 is reported, not "
            f"used.",
            ("direct_tracking.png", "F-SMFC with the direct mapping: tracking"),
            ("direct_error.png", "F-SMFC with the direct mapping: error"),
            ("direct_k2.png", "F-SMFC with the direct mapping: k_2"))
        fi = [self.rec("fuzzy_input", v, "fsmfc") for v in ("|e|", "e")]
        dm = {v: self.rec("delta_m", v, "fsmfc") for v, _ in
              next(s for s in study.SWEEPS if s.name == "delta_m").points}
        dm_same = dm["0.003, 0.003, 0.003"] == dm["0.003, 0.0035, 0.004"]
        dm_all4 = dm["0.004, 0.004, 0.004"]["rmse_mm"]
        self.para(
            fi[0] == fi[1] and dm_same and dm_all4 != dm["0.003, 0.0035, 0.004"]["rmse_mm"]
            and self.log("fsmfc", "prefilter")["share_beyond_rule1"] == 0.0,
            f"**The fuzzy input and delta_M.** Reading the input as e instead of |e|, or "
            f"setting delta_M to 0.003 throughout, gives bit-identical runs: the readings differ "
            f"only beyond |e| = 3 mm, where the command is saturated whatever the rules say "
            f"(Figs. 13-14 above). Only a different first consequent changes anything: all "
            f"0.004 gives {f4(dm_all4)} mm, because the limit cycle turns any change into "
            f"another trajectory. Behind the prefilter "
            f"the scheduler never leaves its first rule. delta_M, which the paper omits, is "
            f"therefore not a reason for any difference from Table 4.")
        dist = {c: abs(self.rmse("disturbance", "none", c) - self.rmse("disturbance", "0.5 sin t", c))
                for c in study.CONTROLLERS}
        vel = {c: abs(self.rmse("velocity", "true state", c)
                      - self.rmse("velocity", "backward difference", c))
               for c in study.CONTROLLERS}
        self.para(
            max(dist["pid"], dist["smc"]) < 0.25 and max(vel["pid"], vel["smc"]) < 0.05,
            f"For the PID and the SMC, the disturbance of eq. (29) moves no RMSE by more than "
            f"{max(dist['pid'], dist['smc']):.2f} mm, and measuring the velocity exactly instead "
            f"of differencing z by no more than {max(vel['pid'], vel['smc']):.3f} mm. The "
            f"F-SMFC's limit cycle moves by {dist['fsmfc']:.2f} and {vel['fsmfc']:.2f} mm.")

    def integrator(self) -> None:
        self.heading("### Integrator")
        self.sweep_table("integrator", "integrator")
        self.p("With the 1/(s+1) as reference prefilter:")
        self.p()
        self.sweep_table("integrator_prefilter", "integrator")
        methods = ("cvode", "rk4", "rk4, 10 substeps")

        def span(values):
            return max(values) - min(values)

        spread_p = {c: span([self.rmse("integrator_prefilter", v, c) for v in methods])
                    for c in study.CONTROLLERS}
        spread_b = {c: span([self.rmse("integrator", v, c) for v in methods])
                    for c in ("pid", "smc")}
        fn = [self.rmse("integrator", v, "fsmfc") for v in methods]
        ev = self.rec("integrator_prefilter", "cvode", "smc")["counters"].get(
            "integrator_root_events", 0)
        self.para(
            max(spread_p.values()) < 0.05 and max(spread_b.values()) < 0.05,
            "Every config integrates with CVODE. The integrators agree to "
            + ", ".join(f"{spread_b[c]:.1e} mm ({CONTROLLER_NAMES[c]})" for c in ("pid", "smc"))
            + " without the filter and to "
            + ", ".join(f"{spread_p[c]:.1e} mm ({CONTROLLER_NAMES[c]})" for c in study.CONTROLLERS)
            + f" behind it, where CVODE locates {ev} friction events in the SMC's run: no "
              f"number above depends on how the plant is integrated, except the next.")
        self.para(
            span(fn) > 10 * max(max(spread_p.values()), 1e-6),
            f"Without the filter the F-SMFC's limit cycle is sensitive to everything, the "
            f"integrator included ({', '.join(f4(v) for v in fn)} mm for CVODE, RK4 and RK4 "
            f"with 10 substeps): another sign that no digit of its RMSE there means anything.")

    def conclusion(self) -> None:
        self.heading("## Which numbers are reproduced, and why not")
        pf = self.sc["prefilter_rmse_mm"]
        for c in study.CONTROLLERS:
            paper = study.PAPER_TABLE4[c]
            b = self.base(c)["rmse_mm"]
            p = self.base(c, "prefilter")["rmse_mm"]
            v = self.verdict(b, paper)
            if c == "pid":
                slope = self.rmse("friction", "0.0005", "pid") - self.rmse("friction", "0", "pid")
                p50 = self.rmse("friction", "0.005", "pid")
                text = (f"**PID, Table 4 {paper!r} mm: {v}** ({f4(b)}, {pct(b, paper)}). Behind "
                        f"the prefilter it would be {f4(p)}; the paper's value lies between. "
                        f"Its RMSE depends on friction (the unknown fbar_b moves it by "
                        f"{slope:.2f} mm from 0 to 0.0005 N, to {f4(p50)} at 0.005 N) and on "
                        f"the filter, not on the "
                        f"sample time, the noise-free velocity or the disturbance. A friction "
                        f"value could bring it to 12.72; duav does not search for one, because "
                        f"nothing in the paper fixes it (the filter placement was chosen with "
                        f"Table 4 in view, the friction was not).")
            elif c == "smc":
                text = (f"**SMC, Table 4 {paper!r} mm: {v}** ({f4(b)}, {pct(b, paper)}). Its "
                        f"RMSE comes from the slow reaching and sliding after each corner of "
                        f"eq. (31) (figures above). Behind the prefilter it would track the "
                        f"filtered reference to micrometres and score the filter's {f4(pf)} mm. "
                        f"Eq. (9) read literally does not fly at all.")
            else:
                text = (f"**F-SMFC, Table 4 {paper!r} mm: {v}.** Without the filter it runs "
                        f"in a saturated limit cycle whose RMSE ({f4(b)} at 1 ms) is not a "
                        f"stable function of the sample time, the integrator, the noise or the "
                        f"friction. Behind the prefilter it tracks smoothly and scores the "
                        f"filter's RMSE ({f4(p)}), like the SMC, which contradicts the paper's "
                        f"claim that it beats the SMC. Inside the loop the filter makes it "
                        f"diverge. The literal eq. (24) gives "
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
        print(f"reproduce: {e}\n  revise the text in scripts/reproduction/report.py, then "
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
