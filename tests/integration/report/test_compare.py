"""duav_run --compare: the comparison table holds exactly the runs' summary.json metrics; bad
input leaves nothing behind; a comparison across different scenarios says so."""
from __future__ import annotations

import csv
import json
import math
import pathlib

import pytest

from conftest import CONFIGS, SOURCE_DIR, run, sets

METRICS = ["rmse_mm", "mae_mm", "max_abs_error_mm", "iae_mm_s", "itae_mm_s2",
           "control_effort_us2_s", "mean_abs_tau_u_us", "chattering_us", "time_saturated_s"]
LABELS = ["PID", "SMC", "F-SMFC"]


def readable(v: float) -> str:
    """The Markdown table's format, written out independently: six significant digits, no
    exponent."""
    if v == 0:
        return "0"
    decimals = max(0, 5 - math.floor(math.log10(abs(v))))
    return f"{v:.{decimals}f}"


def read_table(path: pathlib.Path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], {r[0]: r for r in rows[1:]}
    return header, body


def summaries(out: pathlib.Path):
    return [json.loads((out / f"sim_{c}" / "summary.json").read_text())
            for c in ("pid", "smc", "fsmfc")]


def test_csv_numbers_equal_summary_json_exactly(short_compare):
    header, body = read_table(short_compare / "comparison.csv")
    assert header == ["metric", "unit"] + LABELS
    assert body["controller"][2:] == ["pid", "smc", "fsmfc"]
    assert body["run_name"][2:] == ["sim_pid", "sim_smc", "sim_fsmfc"]
    assert body["config"][2:] == [str(c) for c in CONFIGS]
    assert body["outcome"][2:] == ["completed"] * 3
    for i, summary in enumerate(summaries(short_compare)):
        assert int(body["samples"][2 + i]) == summary["metrics"]["samples"] == 40000
        for m in METRICS:
            # Bit for bit: the CSV prints round-trip digits of the same doubles.
            assert float(body[m][2 + i]) == summary["metrics"][m], (LABELS[i], m)


def test_markdown_table_shows_the_same_numbers(short_compare):
    text = (short_compare / "comparison.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    assert rows[0].split("|")[3:6] == [" PID ", " SMC ", " F-SMFC "]
    table = {r.split("|")[1].strip(): [c.strip() for c in r.split("|")[3:6]] for r in rows[2:]}
    titles = {"rmse_mm": "RMSE (Table 4)", "chattering_us": "chattering (total variation of tau_u)",
              "time_saturated_s": "time saturated", "max_abs_error_mm": "max abs error"}
    for i, summary in enumerate(summaries(short_compare)):
        for key, title in titles.items():
            assert table[title][i] == readable(summary["metrics"][key]), (title, LABELS[i])
    assert "duration 40 s" in text and "seed 1" in text
    assert "Not the same scenario" not in text


def test_the_runs_are_those_duav_run_makes_alone(duav_run, short_compare, tmp_path):
    """Compare mode adds nothing of its own: a lone run with the same settings scores the same."""
    r = run([duav_run, "--config", CONFIGS[2], "--output", tmp_path / "alone", "--duration", "40",
             "--quiet", *sets()])
    assert r.returncode == 0, r.stderr
    alone = json.loads((tmp_path / "alone" / "summary.json").read_text())
    assert alone["metrics"] == summaries(short_compare)[2]["metrics"]


def test_a_missing_config_writes_nothing(duav_run, tmp_path):
    out = tmp_path / "never"
    r = run([duav_run, "--compare", CONFIGS[0], tmp_path / "missing.yaml", "--output", out,
             *sets()])
    assert r.returncode == 2
    assert "missing.yaml" in r.stderr
    assert not out.exists()


def test_a_bad_key_in_the_last_config_writes_nothing(duav_run, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((SOURCE_DIR / "configs" / "sim_smc.yaml").read_text()
                   .replace("k1_per_s: 0.126", "k1_per_s: -1"))
    out = tmp_path / "never"
    r = run([duav_run, "--compare", CONFIGS[0], CONFIGS[1], bad, "--output", out, *sets()])
    assert r.returncode == 2
    assert "bad.yaml" in r.stderr and "k1_per_s" in r.stderr
    assert not out.exists()


def test_different_scenarios_are_flagged(duav_run, tmp_path):
    other = tmp_path / "other_seed.yaml"
    other.write_text((SOURCE_DIR / "configs" / "sim_smc.yaml").read_text()
                     .replace("seed: 1 ", "seed: 2 ").replace("std_mm: 0.0", "std_mm: 0.1"))
    out = tmp_path / "cmp"
    r = run([duav_run, "--compare", CONFIGS[0], other, "--output", out, "--duration", "2",
             "--no-plots", *sets()])
    assert r.returncode == 0, r.stderr
    assert "not the same scenario: run.seed" in r.stderr
    assert "not the same scenario: noise" in r.stderr
    text = (out / "comparison.md").read_text()
    assert "**Not the same scenario**" in text
    assert not (out / "figures").exists()


def test_same_controller_twice_gets_run_names(duav_run, tmp_path):
    out = tmp_path / "cmp"
    r = run([duav_run, "--compare", CONFIGS[0], CONFIGS[0], "--output", out, "--duration", "2",
             "--no-plots", "--set", "controller.pid.derivative_filter_time_constant_s=0.05",
             *sets()])
    assert r.returncode == 0, r.stderr
    header, body = read_table(out / "comparison.csv")
    assert header[2:] == ["sim_pid", "sim_pid_2"]
    assert (out / "sim_pid" / "summary.json").exists() and (out / "sim_pid_2").is_dir()
    # --set applies to every config: both runs filter the derivative and score the same.
    assert body["rmse_mm"][2] == body["rmse_mm"][3]
    for d in ("sim_pid", "sim_pid_2"):
        summary = json.loads((out / d / "summary.json").read_text())
        assert "derivative_filter_time_constant_s: 0.05" in summary["config"]


def test_a_failing_plotter_fails_the_comparison(duav_run, tmp_path):
    broken = tmp_path / "broken_plot.py"
    broken.write_text("import sys\nsys.exit(3)\n")
    import os

    env_plot = os.environ.get("DUAV_PLOT")
    os.environ["DUAV_PLOT"] = str(broken)
    try:
        r = run([duav_run, "--compare", CONFIGS[0], "--output", tmp_path / "cmp", "--duration",
                 "1", *sets()])
    finally:
        if env_plot is None:
            del os.environ["DUAV_PLOT"]
        else:
            os.environ["DUAV_PLOT"] = env_plot
    assert r.returncode == 1
    assert "exit code 3" in r.stderr
    # The runs and the table stand.
    assert (tmp_path / "cmp" / "comparison.csv").exists()


@pytest.mark.parametrize("args", [["--compare"], ["--compare", str(CONFIGS[0]), "--config",
                                                  str(CONFIGS[1])]])
def test_usage_errors(duav_run, tmp_path, args):
    r = run([duav_run, *args, "--output", tmp_path / "x"])
    assert r.returncode == 2
    assert not (tmp_path / "x").exists()
