"""Fixtures of the figures/report tests (issue 4): duav_run, short compare runs, and scripts/ on
sys.path for the reproduction study (scripts/reproduction/, a tool of this repository, not of the
installed duav package; the plots themselves are duav.plot from .venv).

Paths come from the environment CTest sets (tests/report.cmake); run by hand, set them too:
    DUAV_RUN=build/apps/duav_run .venv/bin/python -m pytest tests/integration/report
"""
from __future__ import annotations

import os
import pathlib
import subprocess
import sys
from typing import List

import pytest

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[3]
sys.path.insert(0, str(SOURCE_DIR / "scripts"))
os.environ.setdefault("MPLBACKEND", "Agg")

CONFIGS = [SOURCE_DIR / "configs" / f"sim_{c}.yaml" for c in ("pid", "smc", "fsmfc")]
# Every run here: no bus.
QUIET_SETS = ["telemetry.publish=false"]


def sets(*assignments: str) -> List[str]:
    out: List[str] = []
    for a in QUIET_SETS + list(assignments):
        out += ["--set", a]
    return out


@pytest.fixture(scope="session")
def duav_run() -> pathlib.Path:
    path = pathlib.Path(os.environ.get("DUAV_RUN") or SOURCE_DIR / "build" / "apps" / "duav_run")
    if not path.exists():
        pytest.fail(f"{path} does not exist: build the project first or set DUAV_RUN")
    return path


def run(cmd: List[str], timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.setdefault("DUAV_PLOT", str(SOURCE_DIR / "scripts" / "duav_plot.py"))
    env.setdefault("DUAV_PYTHON", sys.executable)
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout,
                          env=env)


@pytest.fixture(scope="session")
def short_compare(duav_run, tmp_path_factory) -> pathlib.Path:
    """duav_run --compare on the three paper configs, 40 s of eq. (31) (first ramp, first corner,
    start of the first hold). The configs' CSV (one row per 10 control ticks) and log (100 Hz)
    both hold every 10-ms tick."""
    out = tmp_path_factory.mktemp("compare") / "cmp"
    r = run([duav_run, "--compare", *CONFIGS, "--output", out, "--duration", "40", *sets()])
    assert r.returncode == 0, r.stderr
    return out
