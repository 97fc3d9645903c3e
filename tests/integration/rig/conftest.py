"""Fixtures of the rig integration tests: duav_run --hw flying duav_emulator through a real
pseudo-terminal. What they share with the firmware's HIL tests is in rigtest.py.

Paths come from the environment CTest sets (tests/rig.cmake); run by hand, set them too:
    DUAV_RUN=build/apps/duav_run DUAV_EMULATOR=build/apps/duav_emulator \
    .venv/bin/python -m pytest tests/integration/rig
"""
from __future__ import annotations

import dataclasses
import pathlib
import signal
import subprocess
import time
from typing import Dict, List, Optional

import pytest

import rigtest
from rigtest import CONFIGS, RT_PRIORITY, Run, duav_run  # noqa: F401 (duav_run: a fixture)

# What every rig test flies unless it says otherwise: 100 Hz with timeouts in wall time that a
# loaded test machine respects (a VM under load was seen to hold even a SCHED_FIFO thread off
# the CPU for 0.8 s): lost link after 1 s, device watchdog 2 s (docs/rig.md, "Tests"); a quick
# landing; no LCM bus.
BASE_SETS = [
    "run.sample_time_s=0.01",
    "hardware.esc_arming_time_s=0.6",
    "hardware.watchdog_timeout_s=2.0",
    "safety.max_stale_ticks=100",
    "landing.sink_rate_mm_s=50",  # a quicker descent than the configs' 30 mm/s, for short tests
    "landing.floor_below_hover_us=500",
    "landing.max_duration_s=20",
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
        return rigtest.read_trace(self.trace_path)


@pytest.fixture(scope="session")
def emulator_exe() -> pathlib.Path:
    return rigtest.program("DUAV_EMULATOR", "apps/duav_emulator")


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
        args += rigtest.set_args(BASE_SETS + (sets or [])) + list(flags)
        t0 = time.monotonic()
        proc, device = rigtest.spawn_device(args, "duav_emulator")
        emu = Emulator(proc, device, trace, t0)
        started.append(emu)
        return emu

    yield start
    rigtest.kill_leftovers(emu.proc for emu in started)


def run_duav(duav_run: pathlib.Path, out: pathlib.Path, *args: str, sets: Optional[List[str]] = None,
             config: pathlib.Path = CONFIGS / "hw_fsmfc.yaml", timeout: float = 180,
             popen: bool = False):
    return rigtest.run_duav(duav_run, out, *args, base_sets=BASE_SETS, config=config, sets=sets,
                            timeout=timeout, popen=popen)
