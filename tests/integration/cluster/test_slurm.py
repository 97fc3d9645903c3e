"""The sweep as a Slurm job array on a real single-node Slurm (conftest.py): the merged outputs
equal the in-process sweep byte for byte, a merge of another plan's jobs is refused, and a killed
array task is completed by the resubmission --merge names."""
import json
import re
import time

import pytest

from common import RUNS, assert_same_outputs, copy_sweep, in_process, run


@pytest.fixture(scope="module")
def expected(duav_run, tmp_path_factory):
    """The in-process sweep both tests compare with (it is the same plan: the sweep file's
    folder does not enter it)."""
    tmp = tmp_path_factory.mktemp("inproc")
    return in_process(duav_run, copy_sweep(tmp), tmp / "inproc")


def emit(duav_run, sweep, out, chunk):
    r = run([duav_run, "--sweep", sweep, "--emit-slurm", "--chunk-size", chunk, "--output", out])
    assert r.returncode == 0, r.stderr
    return out / "slurm"


def submit(slurm, scripts, *args):
    r = slurm.run("bash", scripts / "submit.sh", *args)
    m = re.search(r"submitted array job (\d+) and merge job (\d+)", r.stdout)
    assert m, r.stdout
    return m.group(1), m.group(2)


def test_job_array_and_merge_equal_the_in_process_sweep(slurm, duav_run, expected, tmp_path):
    sweep = copy_sweep(tmp_path)
    out = tmp_path / "cluster"
    scripts = emit(duav_run, sweep, out, 8)
    plan = json.loads((scripts / "plan.json").read_text())
    assert plan["runs"] == RUNS and plan["tasks"] == 3 and plan["chunk_size"] == 8
    assert plan["sweep_sha256"] in (scripts / "array.sbatch").read_text()
    assert plan["plan_sha256"] in (scripts / "merge.sbatch").read_text()

    array, merge = submit(slurm, scripts)
    assert slurm.wait_done(merge) == {merge: "COMPLETED"}
    assert slurm.wait_done(array) == {"0": "COMPLETED", "1": "COMPLETED", "2": "COMPLETED"}
    assert_same_outputs(expected, out)
    assert sorted(p.name for p in (out / "jobs").iterdir()) == [f"job-{i:06d}" for i in range(RUNS)]

    # The same array again skips every run: each has a valid summary.
    before = {p: p.stat().st_mtime_ns for p in (out / "jobs").glob("*/summary.json")}
    array2, merge2 = submit(slurm, scripts)
    assert slurm.wait_done(merge2) == {merge2: "COMPLETED"}
    log = (scripts / "logs" / f"task-{array2}_1.out").read_text()
    assert "8 runs have a valid summary and are skipped, 0 to run" in log, log
    assert {p: p.stat().st_mtime_ns for p in (out / "jobs").glob("*/summary.json")} == before
    assert_same_outputs(expected, out)

    # Jobs of another plan are refused: the sweep file edited after the jobs ran (another noise
    # level changes no seed and no swept value) ...
    sweep.write_text(sweep.read_text() + "set: [noise.std_mm=0.5]\n")
    r = slurm.run("bash", scripts / "merge.sbatch", check=False)
    assert r.returncode == 2 and "now gives another plan" in r.stderr, r.stderr
    r = run([duav_run, "--sweep", sweep, "--merge", out / "jobs", "--output", out])
    assert r.returncode == 1
    assert "slurm/plan.json was written for another plan" in r.stderr, r.stderr
    # ... also where no plan.json is at hand: every summary's config differs from its job's.
    r = run([duav_run, "--sweep", sweep, "--merge", out / "jobs", "--output", tmp_path / "other"])
    assert r.returncode == 1
    assert f"{RUNS} of {RUNS} summaries do not belong to this plan" in r.stderr, r.stderr
    assert "std_mm: 0" in r.stderr and "another plan" in r.stderr, r.stderr
    assert not (tmp_path / "other").exists()


def test_killed_task_is_named_by_merge_and_completed_by_the_resubmission(slurm, duav_run, expected,
                                                                         tmp_path):
    sweep = copy_sweep(tmp_path)
    out = tmp_path / "cluster"
    scripts = emit(duav_run, sweep, out, 12)  # tasks 0 and 1, 12 runs each
    array, merge = submit(slurm, scripts)

    # Kill task 1 once it has written its first summary, with 11 runs (about 1 s) to go.
    task1 = [out / "jobs" / f"job-{i:06d}" / "summary.json" for i in range(12, 24)]
    deadline = time.monotonic() + 120
    while not any(p.exists() for p in task1):
        assert time.monotonic() < deadline, slurm.logs()
        time.sleep(0.01)
    slurm.run("scancel", f"{array}_1")
    states = slurm.wait_done(array)
    assert states == {"0": "COMPLETED", "1": "CANCELLED"}, states
    # The merge depended on every task succeeding (afterok): it is cancelled, not left waiting.
    assert slurm.wait_done(merge) == {merge: "CANCELLED"}
    done = [p for p in task1 if p.exists()]
    assert 1 <= len(done) < 12, len(done)
    # scancel's SIGTERM: the task landed its runs, kept the finished ones and said so.
    log = (scripts / "logs" / f"task-{array}_1.out").read_text()
    assert f"chunk 1 interrupted: {len(done)} of 12 runs written; run it again" in log, log
    assert not (out / "runs.csv").exists()

    # --merge (the merge script, run by hand) names what is missing and how to resubmit it.
    r = slurm.run("bash", scripts / "merge.sbatch", check=False)
    assert r.returncode == 1
    assert f"{12 - len(done)} of 24 jobs have no summary.json" in r.stderr, r.stderr
    assert "they belong to array task(s) 1;" in r.stderr, r.stderr
    command = r.stderr.strip().splitlines()[-1].strip()
    assert command == f"bash {scripts}/submit.sh --tasks 1", command

    # That command, as printed: task 1 again (skipping the runs it finished) and a new merge.
    r = slurm.run(*command.split())
    m = re.search(r"submitted array job (\d+) and merge job (\d+)", r.stdout)
    array2, merge2 = m.groups()
    assert slurm.wait_done(merge2) == {merge2: "COMPLETED"}
    assert slurm.wait_done(array2) == {"1": "COMPLETED"}
    log = (scripts / "logs" / f"task-{array2}_1.out").read_text()
    assert f"{len(done)} runs have a valid summary and are skipped, {12 - len(done)} to run" in log
    assert_same_outputs(expected, out)
