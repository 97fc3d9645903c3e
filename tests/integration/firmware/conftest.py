"""Fixtures of the hardware-in-the-loop tests: duav_run --hw flying the real firmware (duav.elf)
in simavr behind duav_hil's pseudo-terminal (docs/firmware.md, "Hardware in the loop"). What
they share with the rig's emulator tests is in tests/integration/rig/rigtest.py.

Paths come from the environment CTest sets (tests/firmware.cmake); run by hand, set them too:
    DUAV_RUN=build/apps/duav_run DUAV_HIL=build/apps/duav_hil \
    .venv/bin/python -m pytest tests/integration/firmware
"""
from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import signal
import subprocess
import sys
from typing import Dict, List, Optional

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "rig"))
import rigtest  # noqa: E402
from rigtest import CONFIGS, RT_PRIORITY, Run, duav_run, first  # noqa: E402,F401

CONFIG = CONFIGS / "hw_fsmfc.yaml"

# What every HIL flight uses unless a test says otherwise: 100 Hz, a watchdog and a lost-link
# limit in wall time that a loaded (and virtualised: CPU steal of 0.2 s happens) test machine
# respects, a quick landing, no LCM bus. The harness reads the same config, so plant, noise and
# sensor calibration agree with the host by construction.
BASE_SETS = [
    "run.sample_time_s=0.01",
    "hardware.esc_arming_time_s=0.6",
    "hardware.watchdog_timeout_s=1.0",
    "safety.max_stale_ticks=50",
    "landing.sink_rate_mm_s=50",  # a quicker descent than the configs' 30 mm/s, for short tests
    "landing.floor_below_hover_us=500",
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
        return rigtest.read_trace(self.trace_path)


@pytest.fixture(scope="session")
def duav_hil_exe() -> pathlib.Path:
    return rigtest.program("DUAV_HIL", "apps/duav_hil")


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
        args += rigtest.set_args(BASE_SETS + (sets or []))
        proc, device = rigtest.spawn_device(args, "duav_hil")
        h = Hil(proc, device, trace, summary)
        started.append(h)
        return h

    yield start
    rigtest.kill_leftovers(h.proc for h in started)


def run_duav(duav_run: pathlib.Path, out: pathlib.Path, *args: str,
             sets: Optional[List[str]] = None, config: pathlib.Path = CONFIG,
             timeout: float = 180, popen: bool = False):
    return rigtest.run_duav(duav_run, out, *args, base_sets=BASE_SETS, config=config, sets=sets,
                            timeout=timeout, popen=popen)
