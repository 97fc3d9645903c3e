"""Bad input to duav_run: one clear error line naming file, key and line; exit code 2; no files."""
import pathlib
import subprocess

import pytest

GOOD = """\
name: t
run: {duration_s: 5, sample_time_s: 0.01}
reference: {type: hold, z_mm: 100}
controller:
  type: pid
"""

CASES = {
    "unknown_key": (GOOD + "  pidd: {}\n", "controller.pidd", 6, "unknown key"),
    "wrong_type": (GOOD.replace("sample_time_s: 0.01", "sample_time_s: fast"),
                   "run.sample_time_s", 2, "expected a number"),
    "negative_gain": (GOOD + "  pid:\n    kp_us_per_mm: -1\n", "controller.pid.kp_us_per_mm", 7,
                      "out of range"),
    "zero_sample_time": (GOOD.replace("sample_time_s: 0.01", "sample_time_s: 0"),
                         "run.sample_time_s", 2, "out of range"),
    "breakpoints_not_ascending": (
        GOOD.replace("type: pid", "type: fsmfc")
        + "  fsmfc:\n    k2_membership: [[0, 3, 8], [5, 10, 20], [14, 50, 20]]\n",
        "controller.fsmfc.k2_membership", 7, "ascend"),
    "unknown_fsmfc_surface": (
        GOOD.replace("type: pid", "type: fsmfc") + "  fsmfc:\n    surface: undamped\n",
        "controller.fsmfc.surface", 7, "expected one of printed, derivative, damped"),
    "duration_short_of_reference": (
        GOOD.replace("reference: {type: hold, z_mm: 100}", "reference: {type: trapezoid_eq31}"),
        "run.duration_s", 2, "does not cover the reference"),
}


def run(duav_run, *args, cwd):
    return subprocess.run([str(duav_run), *args], cwd=cwd, capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_config_file(duav_run, tmp_path, case):
    text, key, line, phrase = CASES[case]
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(text)
    out = tmp_path / "out"
    r = run(duav_run, "--config", str(cfg), "--output", str(out), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    assert len(lines) == 1, r.stderr
    assert f"{cfg}:{line}" in lines[0]
    assert f"key '{key}'" in lines[0]
    assert phrase in lines[0]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


def test_unreadable_file(duav_run, tmp_path):
    out = tmp_path / "out"
    r = run(duav_run, "--config", str(tmp_path / "missing.yaml"), "--output", str(out), cwd=tmp_path)
    assert r.returncode == 2
    assert "missing.yaml" in r.stderr and "cannot read" in r.stderr
    assert not out.exists()


def test_bad_override_names_the_set(duav_run, tmp_path, source_dir):
    out = tmp_path / "out"
    r = run(duav_run, "--config", str(source_dir / "configs/sim_smc.yaml"), "--output", str(out),
            "--set", "controller.smc.k1_per_s=-2", cwd=tmp_path)
    assert r.returncode == 2
    assert "--set controller.smc.k1_per_s" in r.stderr and "out of range" in r.stderr
    assert not out.exists()


def test_bad_command_line(duav_run, tmp_path):
    r = run(duav_run, "--config", "x.yaml", "--duration", "soon", cwd=tmp_path)
    assert r.returncode == 2
    r = run(duav_run, "--frobnicate", cwd=tmp_path)
    assert r.returncode == 2
    assert not any(tmp_path.iterdir())


def test_help_and_version(duav_run, tmp_path):
    r = run(duav_run, "--help", cwd=tmp_path)
    assert r.returncode == 0 and "--config" in r.stdout
    r = run(duav_run, "--version", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.startswith("duav ")
