"""Fixtures of the external-controller tests (docs/offboard.md): duav_run with a controller in
another process over LCM, inside a private network namespace (udpm, ttl=0) as the telemetry
tests make it.

Paths come from the environment CTest sets (tests/offboard.cmake); run by hand, set them too:
    DUAV_RUN=build/apps/duav_run DUAV_EMULATOR=build/apps/duav_emulator \
    .venv/bin/python -m pytest tests/integration/offboard
(the duav package, with duav.offboard, comes installed in .venv by scripts/setup.sh)
"""
from __future__ import annotations

import importlib.util
import os
import pathlib
import signal
import sys
from typing import Iterator

import pytest

HERE = pathlib.Path(__file__).resolve().parent
SOURCE_DIR = HERE.parents[2]
CONFIGS = SOURCE_DIR / "configs"
EXAMPLES = SOURCE_DIR / "examples"
sys.path.insert(0, str(SOURCE_DIR / "tests" / "integration" / "rig"))  # rigtest


def _load(name: str, path: pathlib.Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


# The telemetry tests' namespace: only lo, multicast routed over it.
_telemetry = _load("telemetry_conftest", SOURCE_DIR / "tests" / "integration" / "telemetry" / "conftest.py")
BUS_URL = _telemetry.BUS_URL
# The rig tests' settings (100 Hz, quick landing, no telemetry bus) and device processes.
rig = _load("rig_conftest", SOURCE_DIR / "tests" / "integration" / "rig" / "conftest.py")
firmware = _load("firmware_conftest",
                 SOURCE_DIR / "tests" / "integration" / "firmware" / "conftest.py")


# The telemetry tests' build paths and duav_run fixture.
_existing = _telemetry._existing
duav_run = _telemetry.duav_run


class Device:
    """duav_emulator or duav_hil behind its pseudo-terminal, with its suite's base settings."""

    def __init__(self, kind: str, exe: pathlib.Path, tmp_path: pathlib.Path):
        import rigtest
        self.kind = kind
        self.trace = tmp_path / f"{kind}_trace.csv"
        self.summary = tmp_path / f"{kind}_summary.json"
        if kind == "emulator":
            self.base_sets = rig.BASE_SETS
            args = [str(exe), "--config", str(CONFIGS / "hw_pid.yaml"), "--trace", str(self.trace),
                    "--esc-arming-s", str(rig.EMULATOR_ESC_ARMING_S)]
        else:
            self.base_sets = firmware.BASE_SETS
            args = [str(exe), "--config", str(CONFIGS / "hw_pid.yaml"), "--trace", str(self.trace),
                    "--summary", str(self.summary), "--esc-arming-s", str(firmware.HIL_ESC_ARMING_S)]
            if os.environ.get("DUAV_FIRMWARE_ELF"):
                args += ["--firmware", os.environ["DUAV_FIRMWARE_ELF"]]
        args += ["--realtime-priority", str(rigtest.RT_PRIORITY)] + rigtest.set_args(self.base_sets)
        self.proc, self.device = rigtest.spawn_device(args, exe.name)

    def stop(self) -> float:
        """Stops the device (SIGTERM: it writes its trace) and returns the PWM its last trace row
        shows at the ESC."""
        import rigtest
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        self.proc.communicate(timeout=30)
        last = rigtest.read_trace(self.trace)[-1]
        return last["device_pwm_us"] if self.kind == "emulator" else last["pulse_us"]


def device(kind: str, tmp_path: pathlib.Path) -> Device:
    """The device `kind` started; duav_hil, which needs the AVR toolchain, is skipped where
    CMake did not build it (tests/offboard.cmake then sets no DUAV_HIL)."""
    env_name = {"emulator": "DUAV_EMULATOR", "hil": "DUAV_HIL"}[kind]
    default = SOURCE_DIR / "build" / "apps" / f"duav_{kind}"
    if kind == "hil" and not os.environ.get(env_name) and not default.exists():
        pytest.skip("duav_hil is not built (no AVR toolchain: docs/firmware.md)")
    return Device(kind, _existing(env_name, default), tmp_path)


@pytest.fixture()
def ns() -> Iterator:
    with _telemetry.network_namespace(multicast_route=True) as namespace:
        yield namespace
