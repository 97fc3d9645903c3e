"""Fixtures of the hardware-in-the-loop tests: duav_run --hw flying the real firmware (duav.elf)
in simavr behind duav_hil's pseudo-terminal (docs/firmware.md, "Hardware in the loop").

Paths come from the environment CTest sets (tests/firmware.cmake); run by hand, set them too:
    DUAV_RUN=build/apps/duav_run DUAV_HIL=build/apps/duav_hil \
    .venv/bin/python -m pytest tests/integration/firmware
"""
from __future__ import annotations

import csv
import dataclasses
import json
import os
import pathlib
import signal
import subprocess
import time
from typing import Dict, List, Optional

import pytest

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[3]
CONFIGS = SOURCE_DIR / "configs"
CONFIG = CONFIGS / "hw_fsmfc.yaml"


def _program(env_name: str, fallback: str) -> pathlib.Path:
    path = pathlib.Path(os.environ.get(env_name) or SOURCE_DIR / "build" / fallback)
    if not path.exists():
        pytest.fail(f"{path} does not exist: build the project first or set {env_name}")
    return path


def realtime_allowed() -> bool:
    """SCHED_FIFO for the harness and the host where the machine permits it (as the rig tests
    do): a compiler-loaded machine can hold an ordinary process off the CPU for longer than a
    control tick. Without the permission the tests still run."""
    try:
        return subprocess.run(["chrt", "-f", "1", "true"], capture_output=True).returncode == 0
    except FileNotFoundError:
        return False


RT_PRIORITY = 20 if realtime_allowed() else 0

# What every HIL flight uses unless a test says otherwise: 100 Hz, a watchdog and a lost-link
# limit in wall time that a loaded (and virtualised: CPU steal of 0.2 s happens) test machine
# respects, a quick landing, no LCM bus. The harness reads the same config, so plant, noise and
# sensor calibration agree with the host by construction.
BASE_SETS = [
    "run.sample_time_s=0.01",
    "hardware.esc_arming_time_s=0.6",
    "hardware.watchdog_timeout_s=1.0",
    "safety.max_stale_ticks=50",
    "landing.pwm_ramp_us_per_s=1000",
    "telemetry.publish=false",
    f"hardware.realtime_priority={RT_PRIORITY}",
]
# The simulated ESC arms on idle pulses faster than the host's arming time, so it is ready when
# the firmware reports ARMED (a real ESC's beeps take longer; hardware.esc_arming_time_s says so).
HIL_ESC_ARMING_S = 0.5


@dataclasses.dataclass
class Hil:
    proc: subprocess.Popen
    device: str
    trace_path: pathlib.Path
    summary_path: pathlib.Path
    stderr: str = ""
    summary: Optional[dict] = None

    def stop(self) -> List[Dict[str, float]]:
        """Stops duav_hil (SIGTERM: it flushes its trace and summary) and returns the trace, one
        row per plant step (1 ms of simulated time)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        _, self.stderr = self.proc.communicate(timeout=30)
        assert self.proc.returncode == 0, self.stderr
        self.summary = json.loads(self.summary_path.read_text())
        with open(self.trace_path) as f:
            return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


@pytest.fixture(scope="session")
def duav_run() -> pathlib.Path:
    return _program("DUAV_RUN", "apps/duav_run")


@pytest.fixture(scope="session")
def duav_hil_exe() -> pathlib.Path:
    return _program("DUAV_HIL", "apps/duav_hil")


@pytest.fixture
def hil(duav_hil_exe, tmp_path):
    """hil(sets=[...]) starts duav_hil on the firmware and returns it once its pty exists."""
    started: List[Hil] = []

    def start(sets: Optional[List[str]] = None, config: pathlib.Path = CONFIG) -> Hil:
        n = len(started)
        trace, summary = tmp_path / f"hil_trace{n}.csv", tmp_path / f"hil_summary{n}.json"
        args = [str(duav_hil_exe), "--config", str(config), "--trace", str(trace),
                "--summary", str(summary), "--esc-arming-s", str(HIL_ESC_ARMING_S),
                "--realtime-priority", str(RT_PRIORITY)]
        firmware = os.environ.get("DUAV_FIRMWARE_ELF")
        if firmware:
            args += ["--firmware", firmware]
        for s in BASE_SETS + (sets or []):
            args += ["--set", s]
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        device = proc.stdout.readline().strip()
        if not device:
            pytest.fail("duav_hil printed no device: " + proc.stderr.read())
        h = Hil(proc, device, trace, summary)
        started.append(h)
        return h

    yield start
    for h in started:
        if h.proc.poll() is None:
            h.proc.kill()
            h.proc.wait()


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


def run_duav(duav_run: pathlib.Path, out: pathlib.Path, *args: str,
             sets: Optional[List[str]] = None, config: pathlib.Path = CONFIG,
             timeout: float = 180, popen: bool = False):
    cmd = [str(duav_run), "--config", str(config), "--output", str(out), "--quiet"]
    for s in BASE_SETS + (sets or []):
        cmd += ["--set", s]
    cmd += list(args)
    if popen:
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    return Run(p.returncode, p.stdout, p.stderr, out)


def first(rows, predicate):
    return next((row for row in rows if predicate(row)), None)
