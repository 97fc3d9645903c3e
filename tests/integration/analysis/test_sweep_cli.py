"""duav_run --sweep through real processes: in-process runs on 1 and 2 threads, the emitted jobs
run as separate processes and merged, every sweep file in configs/sweeps/, bad input, and the
RMSE-distribution plot."""
import concurrent.futures
import csv
import json
import pathlib
import shlex
import subprocess
import sys

import pytest

HERE = pathlib.Path(__file__).resolve().parent
SOURCE_DIR = HERE.parents[2]
SMALL = HERE / "small_sweep.yaml"
SWEEPS = sorted((SOURCE_DIR / "configs" / "sweeps").glob("*.yaml"))
sys.path.insert(0, str(SOURCE_DIR / "scripts"))
sys.path.insert(0, str(HERE.parent))
import processes  # noqa: E402
from processes import without_wall_time  # noqa: E402


def run(cmd, **kw):
    return processes.run(cmd, timeout=600, **kw)


def test_in_process_sweep_is_identical_on_one_and_two_threads(duav_run, tmp_path):
    for threads in (1, 2):
        r = run([duav_run, "--sweep", SMALL, "--threads", threads, "--output", tmp_path / f"t{threads}"])
        assert r.returncode == 0, r.stderr
        assert "sim_pid" in r.stdout and "RMSE mean" in r.stdout
    assert (tmp_path / "t1/runs.csv").read_bytes() == (tmp_path / "t2/runs.csv").read_bytes()
    assert (tmp_path / "t1/stats.csv").read_bytes() == (tmp_path / "t2/stats.csv").read_bytes()
    rows = list(csv.DictReader(open(tmp_path / "t1/runs.csv")))
    assert len(rows) == 8
    assert all(row["outcome"] == "completed" for row in rows)
    # The runs differ (plants and seeds), so equality above is determinism, not constancy.
    assert len({row["rmse_mm"] for row in rows}) == 8


def test_merged_emitted_jobs_equal_the_in_process_sweep(duav_run, tmp_path):
    inproc = tmp_path / "inproc"
    r = run([duav_run, "--sweep", SMALL, "--output", inproc, "--quiet"])
    assert r.returncode == 0, r.stderr

    emitted = tmp_path / "emitted"
    r = run([duav_run, "--sweep", SMALL, "--emit-jobs", "--output", emitted])
    assert r.returncode == 0, r.stderr
    commands = r.stdout.splitlines()
    assert len(commands) == 8
    assert "--merge" in r.stderr  # tells the user how to merge
    # What GNU parallel would do: every line is a complete shell command.
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda c: subprocess.run(c, shell=True, capture_output=True,
                                                          text=True, timeout=300), commands))
    for c, res in zip(commands, results):
        assert res.returncode == 0, (c, res.stderr)
    jobs = sorted((emitted / "jobs").iterdir())
    assert [j.name for j in jobs] == [f"job-{i:06d}" for i in range(8)]
    assert all((j / "summary.json").exists() for j in jobs)

    r = run([duav_run, "--sweep", SMALL, "--merge", emitted / "jobs", "--output", emitted, "--quiet"])
    assert r.returncode == 0, r.stderr
    for name in ("runs.csv", "stats.csv", "stats.json"):
        assert (inproc / name).read_bytes() == (emitted / name).read_bytes(), name
    assert without_wall_time(inproc / "runs.json") == without_wall_time(emitted / "runs.json")

    # A summary that belongs to another job is refused.
    original = (jobs[1] / "summary.json").read_bytes()
    (jobs[1] / "summary.json").write_bytes((jobs[0] / "summary.json").read_bytes())
    r = run([duav_run, "--sweep", SMALL, "--merge", emitted / "jobs", "--output", tmp_path / "bad"])
    assert r.returncode == 1
    assert "not job 1 of sweep small: seed 1, expected 2" in r.stderr
    # A missing job is named.
    (jobs[1] / "summary.json").write_bytes(original)
    (jobs[3] / "summary.json").unlink()
    r = run([duav_run, "--sweep", SMALL, "--merge", emitted / "jobs", "--output", tmp_path / "bad"])
    assert r.returncode == 1
    assert "1 of 8 jobs have no summary.json (job-000003)" in r.stderr


@pytest.mark.parametrize("sweep", SWEEPS, ids=lambda p: p.name)
def test_every_sweep_file_runs_briefly(duav_run, tmp_path, sweep):
    out = tmp_path / "out"
    # Four runs cover the four controllers of the robustness sweeps (one arm each).
    r = run([duav_run, "--sweep", sweep, "--max-runs", 4, "--duration", 2, "--output", out, "--quiet"])
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(open(out / "runs.csv")))
    assert len(rows) == 4
    assert all(row["outcome"] == "completed" for row in rows)
    assert all(float(row["duration_s"]) == pytest.approx(2.0) for row in rows)
    stats = json.loads((out / "stats.json").read_text())
    assert stats["groups"]


def test_max_runs_covers_every_controller(duav_run, tmp_path):
    """--max-runs 8 of robustness_b's 800 runs: 2 of each arm (PID, SMC, the printed and the
    damped F-SMFC), the draws 0 and 100 of each arm's 200 (seeds 1 and 101), and it says so; no
    arm's row is empty."""
    sweep = SOURCE_DIR / "configs/sweeps/robustness_b.yaml"
    out = tmp_path / "out"
    r = run([duav_run, "--sweep", sweep, "--max-runs", 8, "--duration", 1, "--output", out])
    assert r.returncode == 0, r.stderr
    assert ("--max-runs 8 samples 8 of the 800 runs: 2 of each of the 4 arms (sim_pid, sim_smc, "
            "sim_fsmfc, sim_fsmfc_damped), runs 0, 100 of each arm's 200") in r.stderr
    rows = list(csv.DictReader(open(out / "runs.csv")))
    assert [(row["arm"], row["seed"]) for row in rows] == [
        ("sim_pid", "1"), ("sim_pid", "101"), ("sim_smc", "1"), ("sim_smc", "101"),
        ("sim_fsmfc", "1"), ("sim_fsmfc", "101"), ("sim_fsmfc_damped", "1"),
        ("sim_fsmfc_damped", "101")]
    assert [row["job"] for row in rows] == [f"job-{i:06d}" for i in range(8)]
    stats = {g["group"]: g for g in json.loads((out / "stats.json").read_text())["groups"]}
    for arm in ("sim_pid", "sim_smc", "sim_fsmfc", "sim_fsmfc_damped"):
        assert stats[arm]["runs"] == 2 and stats[arm]["completed"] == 2, stats[arm]
    assert "nan" not in r.stdout
    assert json.loads((out / "sweep.json").read_text())["sample"].startswith("8 of the 800 runs")
    # The emitted jobs are the same sample.
    r = run([duav_run, "--sweep", sweep, "--max-runs", 8, "--emit-jobs", "--output", tmp_path / "e"])
    assert r.returncode == 0, r.stderr
    commands = r.stdout.splitlines()
    assert len(commands) == 8 and "run.seed=101" in commands[1] and "sim_smc.yaml" in commands[2]
    r = run([duav_run, "--sweep", sweep, "--max-runs", 3])
    assert r.returncode == 2 and "cannot cover the 4 configs" in r.stderr


def test_bad_input(duav_run, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"configs: [{SOURCE_DIR}/configs/sim_pid.yaml]\nparameters:\n"
                   "  - {key: plant.b_mm_s2_per_us, values: [0.02, -1]}\n")
    r = run([duav_run, "--sweep", bad, "--output", tmp_path / "o"])
    assert r.returncode == 2
    assert "plant.b_mm_s2_per_us = -1" in r.stderr
    assert not (tmp_path / "o").exists()
    bad.write_text("configs: [nowhere.yaml]\nbogus: 3\n")
    r = run([duav_run, "--sweep", bad])
    assert r.returncode == 2
    assert "bad.yaml:2: key 'bogus': unknown key" in r.stderr
    r = run([duav_run, "--sweep", SMALL, "--seed", 3])
    assert r.returncode == 2 and "--seed does not apply" in r.stderr
    r = run([duav_run, "--sweep", SMALL, "--threads", 0])
    assert r.returncode == 2


def test_rmse_distribution_plot(duav_run, tmp_path):
    out = tmp_path / "out"
    r = run([duav_run, "--sweep", SMALL, "--output", out, "--quiet"])
    assert r.returncode == 0, r.stderr
    import plot_sweep

    runs = plot_sweep.load_runs(out)
    fig = plot_sweep.make_figure(runs, "rmse_mm")
    # One panel per controller group, each with its runs' RMSE values.
    assert len(fig.axes) == 2
    for ax, arm in zip(fig.axes, ("sim_pid", "sim_fsmfc")):
        assert arm in ax.get_title()
        heights = sum(p.get_height() for p in ax.patches)
        assert heights == 4  # four runs per controller
    png = tmp_path / "rmse.png"
    r = run([sys.executable, SOURCE_DIR / "scripts/plot_sweep.py", out, "--output", png])
    assert r.returncode == 0, r.stderr
    assert png.stat().st_size > 10000
