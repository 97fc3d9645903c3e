"""Output folders are owned by one run (issue 14, items 5 and 8, and the --hw bullet of 9):
a second run into a folder in use is refused; a new run first clears what an earlier one left
(a simulation's record removed, a flight's record moved to previous/<run id>/), so that
summary.json, timeseries.csv and run.lcmlog always come from one run; a failed run leaves a
summary.json that says so; an output path that cannot be used is exit 2 with nothing written."""
import csv
import json
import pathlib
import subprocess
import time

QUIET = ["--quiet", "--set", "telemetry.publish=false"]


def run(duav_run, *args, cwd):
    return subprocess.run([str(duav_run), *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120)


def files(folder: pathlib.Path):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def assert_one_run(folder: pathlib.Path, seed: int, decimation: int):
    """summary.json, the CSV and the log are one run's: the seed, the run id, the row count."""
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["seed"] == seed
    assert f"seed: {seed}" in summary["config"]
    assert summary["run_id"].endswith(f"-s{seed}")
    # The log carries the run id (run start and summary messages).
    assert (folder / "run.lcmlog").read_bytes().count(summary["run_id"].encode()) >= 2
    with open(folder / "timeseries.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    assert all(len(r) == len(header) for r in body)
    times = [float(r[0]) for r in body]
    assert times == sorted(set(times))
    assert len(body) == -(-summary["ticks"] // decimation)
    return summary


def test_second_run_into_a_folder_in_use_is_refused(duav_run, tmp_path, source_dir):
    cfg = str(source_dir / "configs/sim_pid.yaml")  # output.csv_decimation: 10
    out = tmp_path / "out"
    # The first run is paced to the wall clock so that it holds the folder for 3 s.
    first = subprocess.Popen([str(duav_run), "--config", cfg, "--output", str(out), "--seed", "7",
                              "--duration", "3", "--realtime", *QUIET],
                             cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    try:
        lock = out / ".duav.lock"
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            if lock.exists() and lock.read_text().strip() == f"pid {first.pid}":
                break
            time.sleep(0.02)
        assert lock.read_text().strip() == f"pid {first.pid}"
        before = files(out)
        second = run(duav_run, "--config", cfg, "--output", str(out), "--seed", "8",
                     "--duration", "1", *QUIET, cwd=tmp_path)
        assert first.poll() is None, "the first run ended before the second was tried"
        assert second.returncode == 2, second.stderr
        assert second.stderr.strip() == (f"duav_run: {out}: is in use by another run "
                                         f"(pid {first.pid}); wait for it to end or give another "
                                         f"--output")
        assert files(out) == before
    finally:
        _, err = first.communicate(timeout=60)
    assert first.returncode == 0, err
    assert files(out) == [".duav.lock", "run.lcmlog", "summary.json", "timeseries.csv"]
    summary = assert_one_run(out, seed=7, decimation=10)
    assert summary["outcome"] == "completed" and summary["ticks"] == 3000
    assert summary["process"] == "simulation"
    # Once the first has ended, the folder is free again.
    third = run(duav_run, "--config", cfg, "--output", str(out), "--seed", "9", "--duration", "1",
                *QUIET, cwd=tmp_path)
    assert third.returncode == 0, third.stderr
    assert_one_run(out, seed=9, decimation=10)


def test_rerun_removes_what_a_simulation_left(duav_run, tmp_path, source_dir):
    cfg = str(source_dir / "configs/sim_pid.yaml")
    out = tmp_path / "out"
    assert run(duav_run, "--config", cfg, "--output", str(out), "--seed", "3", "--duration", "2",
               *QUIET, cwd=tmp_path).returncode == 0
    # Without a CSV this time: the earlier run's CSV must not stay beside the new summary.
    r = run(duav_run, "--config", cfg, "--output", str(out), "--seed", "4", "--duration", "1",
            "--set", "output.csv=false", *QUIET, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""  # nothing moved aside: a simulation is reproduced from its summary
    assert files(out) == [".duav.lock", "run.lcmlog", "summary.json"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 4 and summary["ticks"] == 1000
    assert (out / "run.lcmlog").read_bytes().count(summary["run_id"].encode()) >= 2


def fake_flight(folder: pathlib.Path, run_id: str):
    """A rig flight's record as duav_run leaves it (the bytes do not matter, their survival does)."""
    folder.mkdir(parents=True)
    record = {"summary.json": json.dumps({"run_id": run_id, "process": "rig", "ticks": 15000,
                                          "outcome": "completed", "seed": 1}),
              "timeseries.csv": "t_s,phase\n0,running\n",
              "run.lcmlog": "\x00LCM flight bytes"}
    for name, text in record.items():
        (folder / name).write_text(text)
    return record


def test_failed_hw_run_moves_the_flight_aside_and_says_it_failed(duav_run, tmp_path, source_dir):
    cfg = str(source_dir / "configs/hw_fsmfc.yaml")
    flight_id = "hw_fsmfc-20260101T120000Z-s1"
    # The default folder out/<name>, as a user who flew and then mistyped the device meets it.
    out = tmp_path / "out" / "hw_fsmfc"
    record = fake_flight(out, flight_id)
    device = tmp_path / "no-such-tty"
    r = run(duav_run, "--hw", str(device), "--config", cfg, "--quiet", cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    assert f"cannot open {device}" in r.stderr
    kept = out / "previous" / flight_id
    for name, text in record.items():
        assert (kept / name).read_text() == text
    # The new summary.json is the failed run's, and says so.
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"].startswith("error: cannot open")
    assert summary["process"] == "rig" and summary["ticks"] == 0
    assert summary["run_id"] != flight_id
    # A second failed attempt removes the first failure's empty record (no tick) and leaves
    # the flight where it is.
    r = run(duav_run, "--hw", str(device), "--config", cfg, "--quiet", cwd=tmp_path)
    assert r.returncode == 1
    assert sorted(p.name for p in (out / "previous").iterdir()) == [flight_id]
    assert json.loads((out / "summary.json").read_text())["outcome"].startswith("error:")


def test_record_without_summary_is_moved_not_deleted(duav_run, tmp_path, source_dir):
    """What a killed run leaves (a CSV and a log, no summary.json) cannot be told from a flight."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "timeseries.csv").write_text("t_s\n0\n")
    (out / "run.lcmlog").write_text("log")
    r = run(duav_run, "--config", str(source_dir / "configs/sim_pid.yaml"), "--output", str(out),
            "--duration", "1", "--set", "telemetry.publish=false", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    moved = list((out / "previous").iterdir())
    assert len(moved) == 1 and moved[0].name.startswith("unfinished-")
    assert (moved[0] / "timeseries.csv").read_text() == "t_s\n0\n"
    assert (moved[0] / "run.lcmlog").read_text() == "log"
    assert f"was moved to {moved[0]}" in r.stderr
    json.loads((out / "summary.json").read_text())


def test_output_path_that_cannot_be_used_is_bad_input(duav_run, tmp_path, source_dir):
    cfg = str(source_dir / "configs/sim_pid.yaml")
    (tmp_path / "a_file").write_text("x")
    for out in ("a_file", "a_file/sub"):
        r = run(duav_run, "--config", cfg, "--output", out, *QUIET, cwd=tmp_path)
        assert r.returncode == 2, r.stderr
        assert r.stderr.startswith(f"duav_run: {out}: cannot create the output folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
    assert (tmp_path / "a_file").read_text() == "x"


def test_every_mode_refuses_an_unusable_output_path_before_running(duav_run, tmp_path,
                                                                   source_dir):
    (tmp_path / "a_file").write_text("x")
    sweep = str(source_dir / "configs/sweeps/sample_time.yaml")
    for args in (["--compare", str(source_dir / "configs/sim_pid.yaml"), "--no-plots"],
                 ["--sweep", sweep, "--max-runs", "3"],
                 ["--tune-zn", "--config", str(source_dir / "configs/sim_pid.yaml")]):
        r = run(duav_run, *args, "--output", "a_file/x", "--quiet", cwd=tmp_path)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr == "duav_run: a_file/x: cannot create the output folder: Not a directory\n"
    # And a sweep's --duration is checked against its runs' sample time before any runs.
    r = run(duav_run, "--sweep", sweep, "--duration", "1e17", "--output", "sw", cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.startswith("duav_run: --duration: 1e+17 s is ")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
