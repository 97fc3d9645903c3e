"""The sweep's emitted jobs through the real GNU parallel, as docs/cluster.md writes the one-liner:
interrupted (the whole pipeline killed), then resumed with --resume, then merged; the outputs
equal the in-process sweep byte for byte."""
import os
import shutil
import signal
import subprocess
import time

import pytest

from common import RUNS, assert_same_outputs, copy_sweep, in_process, run


def jobs_writing_into(out) -> list:
    """The pids of processes whose command line names `out` (a unique temporary path)."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                cmdline = f.read().split(b"\0")
            with open(f"/proc/{entry}/stat") as f:
                zombie = f.read().rsplit(")", 1)[1].split()[0] == "Z"
        except OSError:
            continue
        if not zombie and any(str(out).encode() in arg for arg in cmdline):
            pids.append(int(entry))
    return pids


def test_parallel_resumes_an_interrupted_sweep_and_merges_to_the_in_process_result(duav_run,
                                                                                    tmp_path):
    if not shutil.which("parallel"):
        pytest.skip("GNU parallel is missing: install parallel (scripts/setup.sh)")
    sweep = copy_sweep(tmp_path)
    expected = in_process(duav_run, sweep, tmp_path / "inproc")
    out = tmp_path / "out"
    joblog = out / "joblog"
    # docs/cluster.md's one-liner, word for word but for the paths.
    one_liner = (f"mkdir -p {out} && {duav_run} --sweep {sweep} --emit-jobs --output {out} "
                 f"| parallel -j 2 --joblog {joblog} --resume")
    summaries = lambda: list((out / "jobs").glob("*/summary.json"))

    # First attempt, killed (SIGKILL to the whole pipeline, the jobs running in it included) once
    # a few jobs have finished.
    first = subprocess.Popen(one_liner, shell=True, start_new_session=True,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while len(summaries()) < 4:
        assert time.monotonic() < deadline and first.poll() is None, "parallel did not start jobs"
        time.sleep(0.01)
    os.killpg(first.pid, signal.SIGKILL)
    first.wait()
    # parallel starts each job in a process group of its own, so a job of the first attempt can
    # outlive the group's SIGKILL; it still holds its job folder's lock (docs/cluster.md). The
    # interrupted machine takes its jobs with it: end those jobs too, found by this test's own
    # output path in their command line, and wait until they are gone.
    for pid in jobs_writing_into(out):
        os.kill(pid, signal.SIGKILL)
    while jobs_writing_into(out):
        time.sleep(0.01)
    # parallel logs a job a moment after its summary lands: a few may be unlogged (rerun below).
    logged = joblog.read_text().splitlines()[1:]
    assert 1 <= len(logged) <= len(summaries()) < RUNS, logged

    r = run([duav_run, "--sweep", sweep, "--merge", out / "jobs", "--output", out])
    assert r.returncode == 1 and "--resume-failed" in r.stderr, r.stderr

    # The same line again: --resume skips what the joblog has, runs the rest.
    r = run(["bash", "-c", one_liner])
    assert r.returncode == 0, r.stderr
    entries = [line.split("\t") for line in joblog.read_text().splitlines()[1:]]
    assert sorted(int(e[0]) for e in entries) == list(range(1, RUNS + 1))  # each job once
    assert all(e[6] == "0" for e in entries)  # exit values
    assert len(summaries()) == RUNS

    r = run([duav_run, "--sweep", sweep, "--merge", out / "jobs", "--output", out, "--quiet"])
    assert r.returncode == 0, r.stderr
    assert_same_outputs(expected, out)
