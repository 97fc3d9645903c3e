"""Bad input to duav_run: one clear error line naming file, key and line; exit code 2; no files.

Also the inputs of issue 14 that used to get through: impossible durations, duplicate keys,
--set with a huge index, an empty value or a path as the run name, and a directory as --config."""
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


# ---- issue 14: inputs that used to get through (items 6, 7 and 9) ------------------------------

def assert_refused(r, tmp_path, *phrases, keep=("bad.yaml",)):
    """Exit 2, one error line holding every phrase, and nothing written."""
    assert r.returncode == 2, r.stderr
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    assert len(lines) == 1, r.stderr
    for phrase in phrases:
        assert phrase in lines[0], lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(keep)


@pytest.mark.parametrize("duration,phrase", [
    ("inf", "must be a positive finite number of seconds, got inf"),
    ("1e17", "1e+17 s is 1e+19 control ticks of 0.01 s; a run holds at most 1e+09 ticks"),
    ("1e-9", "1e-09 s is shorter than one control tick (run.sample_time_s = 0.01 s)"),
])
def test_impossible_duration_on_the_command_line(duav_run, tmp_path, duration, phrase):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(GOOD)
    r = run(duav_run, "--config", str(cfg), "--output", str(tmp_path / "out"),
            "--duration", duration, cwd=tmp_path)
    assert_refused(r, tmp_path, "duav_run: --duration: " + phrase)


def test_impossible_duration_in_the_config(duav_run, tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(GOOD.replace("duration_s: 5", "duration_s: 1e300"))
    r = run(duav_run, "--config", str(cfg), "--output", str(tmp_path / "out"), cwd=tmp_path)
    assert_refused(r, tmp_path, f"{cfg}:2: key 'run.duration_s': 1e+300 s is 1e+302 control ticks")


def test_duplicate_key_names_both_lines(duav_run, tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("name: t\nrun:\n  duration_s: 5\n  sample_time_s: 0.01\n  sample_time_s: 0.5\n"
                   "reference: {type: hold, z_mm: 100}\ncontroller: {type: pid}\n")
    r = run(duav_run, "--config", str(cfg), "--output", str(tmp_path / "out"), cwd=tmp_path)
    assert_refused(r, tmp_path, f"{cfg}:5: key 'run.sample_time_s': duplicate key: given on line "
                                "4 and again on line 5")


def test_duplicate_section_names_both_lines(duav_run, tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(GOOD + "run:\n  seed: 3\n")
    r = run(duav_run, "--config", str(cfg), "--output", str(tmp_path / "out"), cwd=tmp_path)
    assert_refused(r, tmp_path, f"{cfg}:6: key 'run': duplicate key: given on line 2 and again "
                                "on line 6")


@pytest.mark.parametrize("assignment,key,phrase", [
    ("disturbance.99999999999999999999.x=3", "disturbance.99999999999999999999.x",
     "index 99999999999999999999 is past the end of the list, which has 1 entry"),
    ("noise.std_mm=", "noise.std_mm", "has no value"),
    ("name=../../x", "name", "'../../x' must be one folder name, without '/'"),
    ("name=..", "name", "must not be '..'"),
    ("run.duration_s.x=3", "run.duration_s.x", "'run.duration_s' is a single value"),
])
def test_bad_set(duav_run, tmp_path, assignment, key, phrase):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(GOOD + "disturbance: [{type: constant, amplitude_mm_s2: 0.1}]\n")
    # No --output: name=../../x would have written outside out/ (tmp_path/out).
    r = run(duav_run, "--config", str(cfg), "--set", assignment, cwd=tmp_path)
    assert_refused(r, tmp_path, f"{cfg} (--set ", f"key '{key}'", phrase)


def test_directory_as_config(duav_run, tmp_path):
    (tmp_path / "configs").mkdir()
    r = run(duav_run, "--config", "configs", "--output", str(tmp_path / "out"), cwd=tmp_path)
    assert_refused(r, tmp_path, "duav_run: configs: is a directory, not a config file",
                   keep=("configs",))
