"""What integration tests share besides their fixtures (conftest.py): running a program with its
output captured as text, and a sweep's runs.json without the one field two runs of the same plan
cannot share. Imported by path (sys.path), as the tests import scripts/."""
import json
import subprocess


def run(cmd, timeout=300, **kw):
    """Runs cmd (any path-like arguments) to its end, output captured as text."""
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout,
                          **kw)


def without_wall_time(path):
    """runs.json of a sweep output folder, each run's wall_time_s left out."""
    doc = json.loads(path.read_text())
    for r in doc["runs"]:
        r.pop("wall_time_s")
    return doc
