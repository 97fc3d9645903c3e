"""What the cluster tests share: the 24-run sweep, its in-process reference, and the byte-for-byte
comparison of two sweep output folders (wall times aside)."""
import json
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
from processes import run, without_wall_time  # noqa: E402,F401  (run: the tests import it from here)

SWEEP = HERE / "sweep24.yaml"
RUNS = 24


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
