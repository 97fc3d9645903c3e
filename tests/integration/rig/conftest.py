"""Fixtures of the rig integration tests: duav_run --hw flying duav_emulator through a real
pseudo-terminal.

Paths come from the environment CTest sets (tests/rig.cmake); run by hand, set them too:
    DUAV_RUN=build/apps/duav_run DUAV_EMULATOR=build/apps/duav_emulator \
    .venv/bin/python -m pytest tests/integration/rig
"""
from __future__ import annotations

import csv
import dataclasses
import json
import os
import pathlib
import signal
import subprocess
import sys
import time
from typing import Dict, List, Optional

import pytest

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[3]
CONFIGS = SOURCE_DIR / "configs"
sys.path.insert(0, str(SOURCE_DIR / "scripts"))


def _program(env_name: str, fallback: str) -> pathlib.Path:
    path = pathlib.Path(os.environ.get(env_name) or SOURCE_DIR / "build" / fallback)
    if not path.exists():
        pytest.fail(f"{path} does not exist: build the project first or set {env_name}")
    return path


def realtime_allowed() -> bool:
    """SCHED_FIFO for both processes where the machine permits it: on a machine shared with
    compilers an ordinary process can be held off the CPU for a quarter of a second, which a
    100 Hz loop cannot tell from a lost link. Without the permission the tests still run."""
    try:
        return subprocess.run(["chrt", "-f", "1", "true"], capture_output=True).returncode == 0
    except FileNotFoundError:
        return False


RT_PRIORITY = 20 if realtime_allowed() else 0

# What every rig test flies unless it says otherwise: 100 Hz with timeouts in wall time that a
# loaded test machine respects (a VM under load was seen to hold even a SCHED_FIFO thread off
# the CPU for 0.8 s): lost link after 1 s, device watchdog 2 s (docs/rig.md, "Tests"); a quick
# landing; no LCM bus.
BASE_SETS = [
    "run.sample_time_s=0.01",
    "hardware.esc_arming_time_s=0.6",
    "hardware.watchdog_timeout_s=2.0",
    "safety.max_stale_ticks=100",
    "landing.pwm_ramp_us_per_s=1000",
    "telemetry.publish=false",
    f"hardware.realtime_priority={RT_PRIORITY}",
]
EMULATOR_ESC_ARMING_S = 0.5  # below hardware.esc_arming_time_s: the ESC is ready when armed


@dataclasses.dataclass
class Emulator:
    proc: subprocess.Popen
    device: str
    trace_path: pathlib.Path
    started_at: float  # time.monotonic() when the emulator started (its trace's t = 0)
    stderr: str = ""

    def stop(self, wait_for_exit_s: float = 0.0) -> List[Dict[str, float]]:
        """Stops the emulator (after letting it exit by itself for wait_for_exit_s) and returns
        its trace (one row per 1 ms ADC sample)."""
        try:
            self.proc.wait(timeout=wait_for_exit_s) if wait_for_exit_s > 0 else None
        except subprocess.TimeoutExpired:
            pass
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        _, self.stderr = self.proc.communicate(timeout=30)
        with open(self.trace_path) as f:
            return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


@pytest.fixture(scope="session")
def duav_run() -> pathlib.Path:
    return _program("DUAV_RUN", "apps/duav_run")


@pytest.fixture(scope="session")
def emulator_exe() -> pathlib.Path:
    return _program("DUAV_EMULATOR", "apps/duav_emulator")


@pytest.fixture
def emulator(emulator_exe, tmp_path):
    """emulator(*flags, config=...) starts duav_emulator and returns it once its pty exists."""
    started: List[Emulator] = []

    def start(*flags: str, config: pathlib.Path = CONFIGS / "hw_fsmfc.yaml",
              sets: Optional[List[str]] = None) -> Emulator:
        trace = tmp_path / f"trace{len(started)}.csv"
        args = [str(emulator_exe), "--config", str(config), "--trace", str(trace),
                "--esc-arming-s", str(EMULATOR_ESC_ARMING_S),
                "--realtime-priority", str(RT_PRIORITY)]
        for s in BASE_SETS + (sets or []):
            args += ["--set", s]
        proc = subprocess.Popen(args + list(flags), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        t0 = time.monotonic()
        device = proc.stdout.readline().strip()
        if not device:
            pytest.fail("duav_emulator printed no device: " + proc.stderr.read())
        emu = Emulator(proc, device, trace, t0)
        started.append(emu)
        return emu

    yield start
    for emu in started:
        if emu.proc.poll() is None:
            emu.proc.kill()
            emu.proc.wait()


@dataclasses.dataclass
class Run:
    returncode: int
    stdout: str
    stderr: str
    out: pathlib.Path

    @property
    def summary(self) -> dict:
        return json.loads((self.out / "summary.json").read_text())

    @property
    def counters(self) -> Dict[str, int]:
        return self.summary["counters"]

    def rows(self) -> List[Dict[str, str]]:
        with open(self.out / "timeseries.csv") as f:
            return list(csv.DictReader(f))


def run_duav(duav_run: pathlib.Path, out: pathlib.Path, *args: str, sets: Optional[List[str]] = None,
             config: pathlib.Path = CONFIGS / "hw_fsmfc.yaml", timeout: float = 180,
             popen: bool = False):
    cmd = [str(duav_run), "--config", str(config), "--output", str(out), "--quiet"]
    for s in BASE_SETS + (sets or []):
        cmd += ["--set", s]
    cmd += list(args)
    if popen:
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    return Run(r.returncode, r.stdout, r.stderr, out)
