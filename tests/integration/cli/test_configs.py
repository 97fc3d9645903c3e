"""Every config in configs/ runs briefly and writes its outputs."""
import csv
import json
import pathlib
import subprocess

import pytest

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[3]
SIM_CONFIGS = sorted((SOURCE_DIR / "configs").glob("sim_*.yaml"))


def test_every_config_is_covered():
    # sim_* run here; hw_* fly the emulated rig in the rig tests (tests/rig.cmake).
    for cfg in (SOURCE_DIR / "configs").glob("*.yaml"):
        assert cfg.name.startswith(("sim_", "hw_")), f"{cfg.name}: no test runs it"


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
