"""The reproduction study behind docs/reproduction.md: which of Table 4's numbers duav reproduces,
and what moves them. Every number comes from a duav_run process (the compare mode for the three
baseline runs, one duav_run --config ... --set ... per sweep point), run two at a time.

The sweeps are data (SWEEPS below); report.py turns their results into the Markdown.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

REPO_DIR = pathlib.Path(__file__).resolve().parents[2]

CONTROLLERS = ("pid", "smc", "fsmfc")
# The damped F-SMFC (docs/controllers.md, "Readings of the F-SMFC surface") is shown beside the
# printed law in its own showcase; the sweeps and Table 4's columns stay the three printed laws.
FSMFC_DAMPED = "fsmfc_damped"
CONFIGS = {c: f"configs/sim_{c}.yaml" for c in CONTROLLERS + (FSMFC_DAMPED,)}

# Table 4 of the paper (simulation RMSE, mm).
PAPER_TABLE4 = {"pid": 12.72049, "smc": 14.21293, "fsmfc": 11.268998}

# Every run of the study: no bus (nothing listens). Everything else as the configs say unless a
# sweep changes it: no 1/(s+1) (plant.lag.placement: none, the reading of the committed configs)
# and CVODE; the *_prefilter sweeps and showcase add the alternative reading, PREFILTER.
STUDY_SETS: Tuple[str, ...] = ("telemetry.publish=false",)
# The sweeps need summary.json only.
SWEEP_SETS: Tuple[str, ...] = STUDY_SETS + ("output.csv=false",)
# The showcases keep their CSV as the configs write it: one row per 10 control ticks, the same
# 10-ms ticks as the log (telemetry.rate_hz 100).
SHOWCASE_SETS: Tuple[str, ...] = STUDY_SETS

METRICS = ("rmse_mm", "mae_mm", "max_abs_error_mm", "iae_mm_s", "itae_mm_s2",
           "control_effort_us2_s", "mean_abs_tau_u_us", "chattering_us", "time_saturated_s")


@dataclass(frozen=True)
class Case:
    sweep: str
    value: str  # the sweep point, as shown in the report
    controller: str
    sets: Tuple[str, ...]

    @property
    def key(self) -> str:
        return f"{self.sweep}/{self.value}/{self.controller}"


@dataclass(frozen=True)
class Sweep:
    name: str
    title: str
    points: Tuple[Tuple[str, Tuple[str, ...]], ...]  # (value shown, --set overrides)
    controllers: Tuple[str, ...] = CONTROLLERS


SAMPLE_TIMES_MS = ("0.1", "0.2", "0.5", "1", "2", "5", "10")
INTEGRATORS = (("cvode", ("integrator.method=cvode",)), ("rk4", ("integrator.method=rk4",)),
               ("rk4, 10 substeps", ("integrator.method=rk4", "integrator.rk4_substeps=10")))

# The documented alternative reading of section 4's 1/(s+1): a prefilter on z_d.
PREFILTER = "plant.lag.placement=reference"

SWEEPS: Tuple[Sweep, ...] = (
    Sweep("sample_time", "sample time, no 1/(s+1) (the committed reading)",
          tuple((ms, (f"run.sample_time_s={float(ms) / 1000:g}",)) for ms in SAMPLE_TIMES_MS)),
    Sweep("sample_time_prefilter", "sample time, 1/(s+1) as reference prefilter",
          tuple((ms, (f"run.sample_time_s={float(ms) / 1000:g}", PREFILTER))
                for ms in SAMPLE_TIMES_MS)),
    Sweep("lag", "placement of the 1/(s+1) of section 4 (1 ms)",
          tuple((p, (f"plant.lag.placement={p}",))
                for p in ("none", "reference", "actuator", "sensor"))),
    Sweep("noise", "sensing noise d_s, Gaussian std [mm] (velocity: raw backward difference)",
          tuple((s, (f"noise.std_mm={s}",)) for s in ("0", "0.01", "0.1", "0.3", "1"))),
    Sweep("noise_filtered",
          "sensing noise with a 20 ms first-order filter on the velocity estimate",
          tuple((s, (f"noise.std_mm={s}", "estimator.filter_time_constant_s=0.02"))
                for s in ("0", "0.01", "0.1", "0.3", "1"))),
    Sweep("friction", "Coulomb friction fbar_b of eq. (2) [N] (plant and controller model alike)",
          tuple((f, (f"plant.friction_force_N={f}",))
                for f in ("0", "0.0005", "0.005", "0.05", "0.5"))),
    Sweep("friction_prefilter", "Coulomb friction fbar_b [N], 1/(s+1) as reference prefilter",
          tuple((f, (f"plant.friction_force_N={f}", PREFILTER))
                for f in ("0", "0.0005", "0.005"))),
    Sweep("disturbance", "d_sys of eq. (29)",
          (("0.5 sin t", ()), ("none", ("disturbance=[]",)))),
    Sweep("velocity", "velocity the controllers use",
          (("backward difference", ()), ("true state", ("estimator.velocity=true_state",)))),
    Sweep("eq9", "what 1/b multiplies in eq. (9) (SMC)",
          (("whole law", ("controller.smc.inverse_b_scope=whole_law",)),
           ("reference only", ("controller.smc.inverse_b_scope=reference_only",))),
          controllers=("smc",)),
    Sweep("eq9_prefilter", "eq. (9) readings behind the prefilter (SMC)",
          (("whole law", ("controller.smc.inverse_b_scope=whole_law", PREFILTER)),
           ("reference only", ("controller.smc.inverse_b_scope=reference_only", PREFILTER))),
          controllers=("smc",)),
    Sweep("eq24", "how tau_v of eq. (24) becomes tau_u (F-SMFC)",
          (("inverse dynamics", ("controller.fsmfc.mapping=inverse_dynamics",)),
           ("direct", ("controller.fsmfc.mapping=direct",))),
          controllers=("fsmfc",)),
    Sweep("fuzzy_input", "input of the fuzzy scheduler (F-SMFC)",
          (("|e|", ("controller.fsmfc.fuzzy_input=abs_error",)),
           ("e", ("controller.fsmfc.fuzzy_input=error",))),
          controllers=("fsmfc",)),
    Sweep("delta_m", "delta_M, the consequents of eq. (27) the paper omits (F-SMFC)",
          (("0.003, 0.0035, 0.004", ()),
           ("0.003, 0.003, 0.003", ("controller.fsmfc.delta2_outputs=[0.003,0.003,0.003]",)),
           ("0.004, 0.004, 0.004", ("controller.fsmfc.delta2_outputs=[0.004,0.004,0.004]",))),
          controllers=("fsmfc",)),
    Sweep("integrator", "integrator at 1 ms", INTEGRATORS),
    Sweep("integrator_prefilter", "integrator at 1 ms, 1/(s+1) as reference prefilter",
          tuple((v, sets + (PREFILTER,)) for v, sets in INTEGRATORS)),
)


def all_cases(sweeps: Iterable[Sweep] = SWEEPS) -> List[Case]:
    return [Case(s.name, value, c, sets) for s in sweeps for value, sets in s.points
            for c in s.controllers]


def find_duav_run() -> pathlib.Path:
    """$DUAV_RUN, else build/apps/duav_run, else the newest build*/apps/duav_run."""
    if os.environ.get("DUAV_RUN"):
        return pathlib.Path(os.environ["DUAV_RUN"])
    default = REPO_DIR / "build" / "apps" / "duav_run"
    if default.exists():
        return default
    found = sorted(REPO_DIR.glob("build*/apps/duav_run"), key=lambda p: p.stat().st_mtime)
    if not found:
        raise FileNotFoundError("duav_run not built: run scripts/build.sh or set DUAV_RUN")
    return found[-1]


def _summary_record(summary: Dict, wall_s: float) -> Dict:
    record = {m: summary["metrics"][m] for m in METRICS}
    record["outcome"] = summary["outcome"]
    record["samples"] = summary["metrics"]["samples"]
    record["counters"] = summary["counters"]  # integrator work: deterministic, unlike wall time
    record["segments"] = [{"kind": s["kind"], "start_s": s["start_s"], "end_s": s["end_s"],
                           "rmse_mm": s["rmse_mm"]} for s in summary["segments"]]
    record["wall_s"] = wall_s  # informative only: never rendered, never compared
    return record


def run_case(duav_run: pathlib.Path, case: Case, out_dir: pathlib.Path) -> Dict:
    """One duav_run process; its summary.json, trimmed to what the report uses."""
    run_dir = out_dir / case.key.replace("/", "__").replace(" ", "_").replace("|", "abs")
    cmd = [str(duav_run), "--config", str(REPO_DIR / CONFIGS[case.controller]),
           "--output", str(run_dir), "--quiet"]
    for s in SWEEP_SETS + case.sets:
        cmd += ["--set", s]
    start = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - start
    summary_path = run_dir / "summary.json"
    if not summary_path.exists():
        raise RuntimeError(f"{case.key}: duav_run exited {proc.returncode} without a summary: "
                           f"{proc.stderr.strip()}\n  command: {' '.join(cmd)}")
    record = _summary_record(json.loads(summary_path.read_text()), wall)
    record["exit_code"] = proc.returncode
    # The sweeps keep only numbers; the log of a 0.1 ms run is tens of MB.
    shutil.rmtree(run_dir, ignore_errors=True)
    return record


@dataclass(frozen=True)
class Showcase:
    """A set of runs kept whole (logs and CSV) for figures: one duav_run --compare."""

    name: str
    title: str
    controllers: Tuple[str, ...]
    sets: Tuple[str, ...]


SHOWCASES: Tuple[Showcase, ...] = (
    Showcase("baseline", "the configs as committed (no 1/(s+1))", CONTROLLERS, ()),
    Showcase("prefilter", "the 1/(s+1) as reference prefilter", CONTROLLERS, (PREFILTER,)),
    Showcase("direct", "F-SMFC with tau_u = tau_v (eq. 24 read literally)", ("fsmfc",),
             ("controller.fsmfc.mapping=direct",)),
    Showcase("damped", "the printed and the damped F-SMFC side by side", ("fsmfc", FSMFC_DAMPED),
             ()),
)


def showcase_command(duav_run: str, showcase: Showcase, out_dir: str) -> List[str]:
    """The duav_run --compare command line of a showcase (config paths relative to the
    repository, as the report prints it)."""
    cmd = [duav_run, "--compare"] + [CONFIGS[c] for c in showcase.controllers]
    for s in SHOWCASE_SETS + showcase.sets:
        cmd += ["--set", s]
    return cmd + ["--output", out_dir]


def run_showcase(duav_run: pathlib.Path, showcase: Showcase, out_dir: pathlib.Path,
                 plots: bool = True) -> Dict:
    """The showcase's configs through duav_run --compare, every output kept, figures included
    (the compare mode runs scripts/duav_plot.py on the runs' logs: $DUAV_PLOT, $DUAV_PYTHON).
    The CSV gets every logged tick (10 ms) too."""
    cmd = showcase_command(str(duav_run), showcase, str(out_dir)) + ["--quiet"]
    if not plots:
        cmd.append("--no-plots")
    start = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO_DIR)
    wall = time.monotonic() - start
    # Exit 1 with figures: a run aborted, which the report shows. Without figures: the plotting
    # tool failed.
    if proc.returncode not in (0, 1) or (plots and
                                         not (out_dir / "figures" / "manifest.json").is_file()):
        raise RuntimeError(f"duav_run --compare failed ({proc.returncode}): {proc.stderr.strip()}"
                           f"\n  command: {' '.join(cmd)}")
    records = {}
    for c in showcase.controllers:
        summary = json.loads((out_dir / f"sim_{c}" / "summary.json").read_text())
        records[c] = _summary_record(summary, wall / len(showcase.controllers))
    return records


def run_showcases(duav_run: pathlib.Path, work_dir: pathlib.Path,
                  showcases: Sequence[Showcase] = SHOWCASES, plots: bool = True,
                  log=print) -> Dict[str, Dict]:
    """Every showcase into work_dir/<name>/; returns {name: {controller: record}}."""
    work_dir.mkdir(parents=True, exist_ok=True)
    out = {}
    for sc in showcases:
        out[sc.name] = run_showcase(duav_run, sc, work_dir / sc.name, plots=plots)
        log(f"  {sc.name}: " + ", ".join(f"{c} {r['rmse_mm']:.4f} mm"
                                          for c, r in out[sc.name].items()))
    return out


def run_sweeps(duav_run: pathlib.Path, work_dir: pathlib.Path, jobs: int = 2,
               cases: Optional[Sequence[Case]] = None, log=print) -> Dict[str, Dict]:
    """The sweep cases (default: all), `jobs` duav_run processes at a time."""
    work_dir.mkdir(parents=True, exist_ok=True)
    cases = list(all_cases() if cases is None else cases)
    # The slowest runs (0.1 ms) first, so that two workers finish together.
    order = sorted(cases, key=lambda c: -_cost(c))
    sweep_dir = pathlib.Path(tempfile.mkdtemp(prefix="sweeps-", dir=work_dir))
    results: Dict[str, Dict] = {}
    start = time.monotonic()
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        for case, record in zip(order, pool.map(lambda c: run_case(duav_run, c, sweep_dir), order)):
            results[case.key] = record
    log(f"  {len(cases)} sweep runs in {time.monotonic() - start:.1f} s ({jobs} at a time)")
    shutil.rmtree(sweep_dir, ignore_errors=True)
    return {c.key: results[c.key] for c in cases}


def _cost(case: Case) -> float:
    for s in case.sets:
        if s.startswith("run.sample_time_s="):
            return 1.0 / float(s.split("=", 1)[1])
    return 1000.0


def strip_informative(record: Dict) -> Dict:
    """A record without what legitimately differs between two regenerations (wall time)."""
    return {k: v for k, v in record.items() if k != "wall_s"}
