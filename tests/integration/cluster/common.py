"""What the cluster tests share: the 24-run sweep, its in-process reference, and the byte-for-byte
comparison of two sweep output folders (wall times aside)."""
import json
import pathlib
import shutil
import subprocess

HERE = pathlib.Path(__file__).resolve().parent
SWEEP = HERE / "sweep24.yaml"
RUNS = 24


def run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True,
                          timeout=kw.pop("timeout", 300), **kw)


def copy_sweep(tmp_path):
    """The sweep file beside its configs' relative paths, in a folder the test may edit."""
    sweep = tmp_path / "sweep24.yaml"
    text = SWEEP.read_text().replace("../../../configs/", f"{HERE.parents[2]}/configs/")
    sweep.write_text(text)
    return sweep


def in_process(duav_run, sweep, out):
    r = run([duav_run, "--sweep", sweep, "--threads", 2, "--output", out, "--quiet"])
    assert r.returncode == 0, r.stderr
    return out


def without_wall_time(path):
    doc = json.loads(path.read_text())
    for r in doc["runs"]:
        r.pop("wall_time_s")
    return doc


def assert_same_outputs(expected, actual):
    for name in ("runs.csv", "stats.csv", "stats.json"):
        assert (expected / name).read_bytes() == (actual / name).read_bytes(), name
    # sweep.json names the sweep file as given; each test has its own copy of it.
    plan = [json.loads((d / "sweep.json").read_text()) for d in (expected, actual)]
    for p in plan:
        assert pathlib.Path(p.pop("source")).name == "sweep24.yaml"
    assert plan[0] == plan[1]
    assert without_wall_time(expected / "runs.json") == without_wall_time(actual / "runs.json")
    rows = (actual / "runs.csv").read_text().splitlines()[1:]
    assert len(rows) == RUNS
    assert all(",completed,1," in row for row in rows)
