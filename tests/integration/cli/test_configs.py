"""Every config in configs/ runs briefly and writes its outputs."""
import csv
import json
import pathlib
import subprocess

import pytest

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[3]
CONFIGS = SOURCE_DIR / "configs"
# sim_offboard_pid.yaml needs its controller process on an LCM bus, which the offboard tests
# give it inside a network namespace (udpm must not leave the machine).
SIM_CONFIGS = sorted(c for c in CONFIGS.glob("sim_*.yaml") if c.name != "sim_offboard_pid.yaml")
SWEEPS = sorted((CONFIGS / "sweeps").glob("*.yaml"))
# Where the configs this file does not run are run (each briefly, through real processes).
ELSEWHERE = {
    "hw_*.yaml": "tests/integration/rig/test_rig.py (every hw_* config flies the emulated rig)",
    "experiments/identify_sim*.yaml": "tests/integration/analysis/test_identify_tune_cli.py",
    "experiments/tune_zn_sim.yaml": "tests/integration/analysis/test_identify_tune_cli.py",
    "experiments/identify_hw.yaml": "tests/integration/rig/test_rig.py (against duav_emulator)",
    "sim_offboard_pid.yaml": "tests/integration/offboard/test_offboard.py (in a network namespace)",
}


def test_every_config_is_covered():
    """A new config needs a test that runs it: here (sim_*, sweeps/*) or one listed in ELSEWHERE,
    whose test must name the file."""
    for cfg in sorted(CONFIGS.rglob("*.yaml")):
        rel = cfg.relative_to(CONFIGS).as_posix()
        if cfg in SIM_CONFIGS or cfg in SWEEPS:
            continue
        owner = next((where for pattern, where in ELSEWHERE.items()
                      if cfg.relative_to(CONFIGS).match(pattern)), None)
        assert owner is not None, f"configs/{rel}: no test runs it"
        test_file = SOURCE_DIR / owner.split(" ")[0]
        assert cfg.name in test_file.read_text() or "hw_" in cfg.name, (
            f"configs/{rel}: {test_file} does not mention it")


@pytest.mark.parametrize("cfg", SIM_CONFIGS, ids=lambda p: p.name)
def test_config_runs_briefly(duav_run, tmp_path, cfg):
    out = tmp_path / "out"
    r = subprocess.run([str(duav_run), "--config", str(cfg), "--output", str(out), "--duration", "3",
                        "--lcm-url", "memq://", "--quiet"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "completed"
    assert summary["metrics"]["samples"] > 0
    assert summary["metrics"]["duration_s"] == pytest.approx(3.0, abs=1e-6)
    with open(out / "timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) > 10
    assert (out / "run.lcmlog").stat().st_size > 0


def test_summary_echoes_config_and_seed(duav_run, tmp_path):
    out = tmp_path / "out"
    r = subprocess.run([str(duav_run), "--config", str(SOURCE_DIR / "configs/sim_pid.yaml"),
                        "--output", str(out), "--duration", "1", "--seed", "42", "--lcm-url", "memq://",
                        "--set", "noise.std_mm=0.5", "--quiet"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 42
    assert "std_mm: 0.5" in summary["config"]
    assert summary["controller"] == "pid"
    for key in ("rmse_mm", "mae_mm", "max_abs_error_mm", "iae_mm_s", "itae_mm_s2",
                "control_effort_us2_s", "chattering_us", "time_saturated_s"):
        assert key in summary["metrics"]


def test_a_saturated_run_says_so(duav_run, tmp_path):
    """More than 5 % of the run saturated (metrics.hpp, kSaturationWarningShare): the console
    summary, the quiet run's stderr and summary.json carry the share. An upper PWM limit of
    1590 us, below the hover command (1598 us), keeps the PID saturated all run."""
    def run(out, *extra):
        return subprocess.run([str(duav_run), "--config", str(CONFIGS / "sim_pid.yaml"),
                               "--output", str(out), "--duration", "2", "--lcm-url", "memq://",
                               *extra], capture_output=True, text=True, timeout=120)
    r = run(tmp_path / "sat", "--set", "actuator.pwm_max_us=1590")
    assert r.returncode == 0, r.stderr
    assert "  warning: saturated 100.0 % of the run (2.00 s of 2.00 s, more than 5 %)" in r.stdout
    warnings = json.loads((tmp_path / "sat" / "summary.json").read_text())["warnings"]
    assert len(warnings) == 1 and warnings[0].startswith("saturated 100.0 % of the run")
    r = run(tmp_path / "quiet", "--set", "actuator.pwm_max_us=1590", "--quiet")
    assert r.returncode == 0 and r.stdout == ""
    assert "duav_run: warning: saturated 100.0 % of the run" in r.stderr
    r = run(tmp_path / "ok")  # the PID at hover from the ground: never saturated
    assert r.returncode == 0 and "warning" not in r.stdout + r.stderr
    assert json.loads((tmp_path / "ok" / "summary.json").read_text())["warnings"] == []


@pytest.mark.parametrize("sweep", SWEEPS, ids=lambda p: p.name)
def test_sweep_config_runs_briefly(duav_run, tmp_path, sweep):
    # Four runs of the plan (one of each of the robustness sweeps' four controllers), 2 s each:
    # the file parses, its keys exist, and the outputs a full sweep writes are there, one row per
    # run.
    out = tmp_path / "out"
    r = subprocess.run([str(duav_run), "--sweep", str(sweep), "--max-runs", "4", "--duration", "2",
                        "--threads", "2", "--output", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    with open(out / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4
    for row in rows:
        assert row["outcome"] == "completed", row
        assert float(row["duration_s"]) == pytest.approx(2.0, abs=1e-6)
        assert float(row["rmse_mm"]) > 0.0
    stats = json.loads((out / "stats.json").read_text())
    assert stats
