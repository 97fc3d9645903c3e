"""What the rig tests (duav_run --hw against duav_emulator, this folder) and the hardware-in-the-loop
tests (against the firmware in duav_hil, tests/integration/firmware) share: the programs, the
real-time priority, the device process behind a pseudo-terminal, a duav_run --hw run and its
outputs, and the scenarios both fly."""
from __future__ import annotations

import csv
import dataclasses
import json
import os
import pathlib
import subprocess
import sys
from typing import Callable, Dict, Iterable, List, Optional

import pytest

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[3]
CONFIGS = SOURCE_DIR / "configs"

# A shortened eq. (31): up at 10 mm/s, hold, down at -20/3 mm/s (the slopes of eq. 31).
SHORT_TRAPEZOID = [
    "reference.type=waypoints",
    "reference.points=[[0, 0], [8, 80], [14, 80], [26, 0]]",
    "run.duration_s=28",
]
# Faults and pauses need a few seconds of flight only.
BRIEF = ["reference.type=waypoints", "reference.points=[[0, 0], [6, 60], [12, 60]]",
         "run.duration_s=12"]
# Every rig effect of docs/model.md on the hw_* plant (the thrust map through eq. (1)'s b and c
# with a curvature, a 100-ms motor lag, drag, a ground effect within the ESC's authority: +2.9
# mm/s^2 at z = 0), and a short hop to fly them: what the simulated rigs are shown to fly like the
# simulation (test_rig_effects.py, tests/integration/firmware/test_hil_effects.py).
EFFECTS = [
    "plant.effects.thrust_map={model: quadratic, curvature_mm_s2_per_us2: 2.0e-5}",
    "plant.effects.motor_lag={time_constant_s: 0.1}",
    "plant.effects.drag={linear_per_s: 0.05, quadratic_per_mm: 1.0e-4}",
    "plant.effects.ground_effect={rotor_height_at_z0_mm: 3000}",
]
HOP = ["reference.type=waypoints", "reference.points=[[0, 0], [4, 40], [8, 40]]",
       "run.duration_s=8", "disturbance=[]"]
# From here on HOP holds 40 mm: the mean command there is near the PWM the plant hovers at, which
# the effects move (the ground effect's extra thrust and the curvature: 1381 us against eq. (1)'s
# 1558 us simulated, both still settling). HOP flies without eq. (29)'s disturbance: the device
# starts before the run, so its 0.5 sin(t) would have another phase, which moves this mean by
# 64 us over the phases (simulated). What is left between a rig and the simulation is the
# loop's timing on a loaded machine while the hold still settles, static friction (8.5 us of b
# either side of hover, with the integral winding while the vehicle sticks), the ADC's 0.78 mm
# and the link's delay: measured 1355-1386 us in simavr and 1374-1378 us on the emulator
# against 1381 us simulated.
HOP_HOLD_FROM_S = 5.0
HOP_HOLD_PWM_TOL_US = 50.0
HOP_EQ1_HOLD_AWAY_US = 100.0  # eq. (1) alone holds this far from the effects at least


def mean_command_us(run: Run, from_s: float) -> float:
    """The mean commanded PWM (tau_ESC) of a run's CSV rows in flight from from_s on."""
    rows = [r for r in run.rows() if r["phase"] == "running" and float(r["t_s"]) >= from_s]
    assert len(rows) >= 10
    return sum(float(r["tau_esc_us"]) for r in rows) / len(rows)


def assert_flies_the_effects(hw: Run, sim: Run, eq1: Run) -> tuple[float, float, float]:
    """A HOP flown with EFFECTS holds at the command the simulation with EFFECTS holds at, and
    eq. (1) alone holds elsewhere. Returns the three mean commands."""
    hold = [mean_command_us(r, HOP_HOLD_FROM_S) for r in (hw, sim, eq1)]
    assert abs(hold[0] - hold[1]) <= HOP_HOLD_PWM_TOL_US, hold
    assert abs(hold[2] - hold[1]) > HOP_EQ1_HOLD_AWAY_US, hold
    return hold[0], hold[1], hold[2]


def assert_refuses_like_duav_run(device_exe: pathlib.Path, duav_run: pathlib.Path,
                                 config: pathlib.Path, tmp_path: pathlib.Path, insert: str,
                                 key: str) -> None:
    """A config with `insert` (YAML lines) under its plant: section makes the device program
    (duav_emulator, duav_hil) exit 2 naming the file, the last inserted line (the bad key's) and
    `key`, with the very message duav_run gives: both read the config through one loader."""
    text = config.read_text()
    anchor = "plant:                     # eq. (1)-(3)\n"
    assert anchor in text
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace(anchor, anchor + insert))
    line = text[:text.index(anchor)].count("\n") + 1 + insert.count("\n")
    where = f"{bad}:{line}: key '{key}'"
    messages = []
    for exe in (device_exe, duav_run):
        r = subprocess.run([str(exe), "--config", str(bad)], capture_output=True, text=True,
                           timeout=30)
        assert r.returncode == 2, r.stderr
        assert where in r.stderr, r.stderr
        messages.append(r.stderr.strip().split(": ", 1)[1])
    assert messages[0] == messages[1]


def program(env_name: str, fallback: str) -> pathlib.Path:
    path = pathlib.Path(os.environ.get(env_name) or SOURCE_DIR / "build" / fallback)
    if not path.exists():
        pytest.fail(f"{path} does not exist: build the project first or set {env_name}")
    return path


def realtime_allowed() -> bool:
    """SCHED_FIFO for the device process and the host where the machine permits it: on a machine
    shared with compilers an ordinary process can be held off the CPU for a quarter of a second,
    which a 100 Hz loop cannot tell from a lost link. Without the permission the tests still
    run."""
    try:
        return subprocess.run(["chrt", "-f", "1", "true"], capture_output=True).returncode == 0
    except FileNotFoundError:
        return False


RT_PRIORITY = 20 if realtime_allowed() else 0


@pytest.fixture(scope="session")
def duav_run() -> pathlib.Path:
    return program("DUAV_RUN", "apps/duav_run")


def set_args(sets: Iterable[str]) -> List[str]:
    args: List[str] = []
    for s in sets:
        args += ["--set", s]
    return args


def spawn_device(args: List[str], name: str) -> tuple[subprocess.Popen, str]:
    """Starts a device behind a pseudo-terminal (duav_emulator, duav_hil) and returns it with
    the terminal's path, which it prints on its first stdout line once the terminal exists."""
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    device = proc.stdout.readline().strip()
    if not device:
        pytest.fail(f"{name} printed no device: " + proc.stderr.read())
    return proc, device


def kill_leftovers(procs: Iterable[subprocess.Popen]) -> None:
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def read_trace(path: pathlib.Path) -> List[Dict[str, float]]:
    with open(path) as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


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


def run_duav(duav_run: pathlib.Path, out: pathlib.Path, *args: str, base_sets: List[str],
             config: pathlib.Path, sets: Optional[List[str]] = None, timeout: float = 180,
             popen: bool = False):
    """duav_run --quiet with the suite's base settings, then `sets`; returns a Run, or the
    process itself with popen=True (to signal it mid-run)."""
    cmd = [str(duav_run), "--config", str(config), "--output", str(out), "--quiet"]
    cmd += set_args(base_sets + (sets or [])) + list(args)
    if popen:
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    return Run(r.returncode, r.stdout, r.stderr, out)


# The hw_* configs' plant (eq. 1) and the suite's descent (BASE_SETS): what the trace checks
# below hold the true state to.
B_MM_S2_PER_US = 0.024674
HOVER_PWM_US = 1580.0 + 0.442705 / B_MM_S2_PER_US  # tau_ESC0 + (-c / b)
FLOOR_BELOW_HOVER_US = 500.0  # landing.floor_below_hover_us of BASE_SETS
# Never disarmed above this true altitude: landing.touchdown_altitude_mm (5 mm, measured) plus a
# code of the ADC (0.78 mm) plus the ADC's sample and the link's delay at a sink of 50 mm/s.
LANDED_MM = 7.0


def disarms(trace: List[Dict[str, float]]) -> List[Dict[str, float]]:
    """The trace rows where the device stopped following commands: ARMED (2) to DISARMED (0) or
    FAILSAFE (3)."""
    return [row for prev, row in zip(trace, trace[1:])
            if prev["device_state"] == 2 and row["device_state"] != 2]


def assert_landed_then_disarmed(trace: List[Dict[str, float]]) -> None:
    """The device was disarmed, every time, with the vehicle on the ground (LANDED_MM)."""
    ends = disarms(trace)
    assert ends, "the device was never disarmed"
    for row in ends:
        assert row["z_true_mm"] <= LANDED_MM, f"disarmed in the air: {row}"
    assert trace[-1]["device_state"] == 0 and trace[-1]["device_pwm_us"] == 1000


def descent_start(trace: List[Dict[str, float]]) -> Optional[Dict[str, float]]:
    """The first row of the descent in the air: the device's PWM at the descent's floor
    (hover - 500 us, 1098 us on the wire) for 50 consecutive 1-ms rows while armed and airborne.
    A descent that starts while the vehicle climbs or hovers holds the floor for seconds; a
    controller's command (sliding-mode chatter passes 1098 us too) does not stay there."""
    floor = round(HOVER_PWM_US - FLOOR_BELOW_HOVER_US)
    run = 0
    for i, r in enumerate(trace):
        on_floor = r["device_state"] == 2 and r["device_pwm_us"] == floor
        run = run + 1 if on_floor else 0
        if run == 50:
            start = trace[i - 49]
            return start if start["z_true_mm"] > LANDED_MM else None
    return None


def assert_no_climb_after(trace: List[Dict[str, float]], row: Dict[str, float]) -> float:
    """From `row` on, the vehicle rises only as far as its upward speed then carries it against
    the floor's deceleration, v^2 / (2 b floor) (+ 0.5 mm): the descent never climbs. Returns
    the highest altitude after `row`."""
    v = max(0.0, row["zdot_true_mm_s"])
    coast = v * v / (2.0 * B_MM_S2_PER_US * FLOOR_BELOW_HOVER_US)
    top = max(r["z_true_mm"] for r in trace if r["t_s"] >= row["t_s"])
    assert top <= row["z_true_mm"] + coast + 0.5, (row, top, coast)
    return top


def hello_frame(seq: int, nonce: int, version: int = 2) -> bytes:
    """A HELLO as docs/protocol.md frames it: 0x00 | COBS(version, type, seq, nonce, CRC) | 0x00,
    with the CRC-16/CCITT-FALSE of binascii.crc_hqx(data, 0xFFFF)."""
    import binascii
    import struct
    payload = struct.pack("<BBHI", version, 0x01, seq, nonce)
    payload += struct.pack("<H", binascii.crc_hqx(payload, 0xFFFF))
    out, block = bytearray(), bytearray()
    for b in payload:  # COBS (payloads < 254 bytes)
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(b)
    out += bytes([len(block) + 1]) + block
    return b"\x00" + bytes(out) + b"\x00"


def first(rows: Iterable[dict], predicate: Callable[[dict], bool]) -> Optional[dict]:
    return next((row for row in rows if predicate(row)), None)


def assert_rmse_close(hw: Run, sim: Run, rel_tol: float, abs_tol_mm: float) -> tuple[float, float]:
    """A completed flight against the same scenario simulated: RMSE within rel_tol of the
    simulated one plus abs_tol_mm. Returns both RMSEs."""
    assert hw.returncode == 0, hw.stderr
    assert sim.returncode == 0, sim.stderr
    assert hw.summary["outcome"] == "completed"
    rmse_hw, rmse_sim = hw.summary["metrics"]["rmse_mm"], sim.summary["metrics"]["rmse_mm"]
    assert rmse_sim > 1.0  # a real tracking error to compare against, not a trivial zero
    assert abs(rmse_hw - rmse_sim) <= rel_tol * rmse_sim + abs_tol_mm, (rmse_hw, rmse_sim)
    return rmse_hw, rmse_sim


def assert_clean_link(hw: Run) -> None:
    """Every frame arrived, no failsafe, and (nearly) every command was answered."""
    c = hw.counters
    assert c["link_rejected_frames"] == 0
    assert c["rig_watchdog_trips"] == 0
    assert c["rig_failsafe_ticks"] == 0
    assert c["link_acked_commands"] >= 0.9 * hw.summary["ticks"]


def check_lcm_log(out: pathlib.Path):
    """run.lcmlog decodes (duav.lcmlog) and holds the flight's state messages."""
    from duav import lcmlog
    log = lcmlog.read_log(out / "run.lcmlog")
    assert len(log["DUAV_STATE"].messages) > 10
    return log
