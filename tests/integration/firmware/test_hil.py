"""duav_run --hw against the real firmware (duav.elf) in simavr, through duav_hil's
pseudo-terminal: a shortened trapezoid flown against the same scenario simulated, the device
watchdog tripping when the host stops, and a dry run followed by a flight on the same board.

What the harness measures is what the firmware really did at its pins: the ESC pulse width on
OC1A (PB5) at cycle resolution, the bytes on UART0, the ADC inputs it was given."""
from __future__ import annotations

import os
import re
import signal
import time

import rigtest
from conftest import Run, run_duav
from rigtest import BRIEF, SHORT_TRAPEZOID, assert_clean_link, assert_rmse_close, first

# How far the HIL flight's RMSE may be from the simulated one. The host sees z through the
# firmware's 10-bit ADC (0.78 mm a code), one link round trip late (~2 ms at 1 Mbaud, firmware
# included); the ESC gets a new width at the next PWM frame after the load point (up to 4.9 ms);
# the plant follows the measured pulse as a 1 ms zero-order hold instead of the 10 ms of the
# simulation; and the disturbance of eq. (29) has another phase, because the harness's plant
# starts with the board, seconds before the experiment. On the test machine the flight's RMSE is
# within 5 % of the simulation's; the margin covers stale ticks when the machine is loaded.
RMSE_REL_TOL = 0.20
RMSE_ABS_TOL_MM = 1.0

PWM_MIN_US = 1000.0  # actuator.pwm_min_us of hw_fsmfc.yaml: what ARM sends as pwm_min_us
EDGE_US = 5 / 16  # simavr puts a timer edge at the end of the instruction in progress


def test_flight_matches_simulation(duav_run, hil, tmp_path):
    board = hil()
    hw = run_duav(duav_run, tmp_path / "hw", "--hw", board.device, sets=SHORT_TRAPEZOID)
    trace = board.stop()
    sim = run_duav(duav_run, tmp_path / "sim", sets=SHORT_TRAPEZOID)
    rmse_hw, rmse_sim = assert_rmse_close(hw, sim, RMSE_REL_TOL, RMSE_ABS_TOL_MM)
    print(f"RMSE: firmware in simavr {rmse_hw:.3f} mm, simulation {rmse_sim:.3f} mm")
    # hw_fsmfc.yaml flies the damped F-SMFC (docs/rig.md): simulated, the flight is saturated
    # less than 5 % of the time, and so it is through the firmware's 10-bit ADC: the observer of
    # eq. (1) keeps one code's step to 250 us of command (docs/controllers.md, "The damped law
    # on a 10-bit altimeter").
    assert "surface: damped" in hw.summary["config"]
    m_sim, m_hw = sim.summary["metrics"], hw.summary["metrics"]
    assert m_sim["time_saturated_s"] < 0.05 * m_sim["duration_s"]
    print(f"saturated: firmware in simavr {m_hw['time_saturated_s'] / m_hw['duration_s']:.1%}, "
          f"simulation {m_sim['time_saturated_s'] / m_sim['duration_s']:.1%}")
    assert m_hw["time_saturated_s"] < 0.05 * m_hw["duration_s"]
    assert_clean_link(hw)  # every byte the firmware sent arrived intact
    assert hw.counters["rig_device_rx_error_ticks"] == 0  # ... and every byte the host sent

    h = board.summary
    # The firmware never put a pulse outside the ESC's range on the pin, and the ESC armed once
    # on its idle pulses.
    assert h["out_of_range_pulses"] == 0
    assert h["min_pulse_us"] >= PWM_MIN_US - EDGE_US and h["max_pulse_us"] <= 2000 + EDGE_US
    assert h["esc_armings"] == 1 and h["esc_signal_losses"] == 0
    # The vehicle flew: its true altitude reached the 80 mm hold ...
    assert max(r["z_mm"] for r in trace) > 60.0
    # ... and the host landed it and disarmed: the firmware ends at the minimum pulse.
    assert abs(trace[-1]["pulse_us"] - PWM_MIN_US) <= EDGE_US


def test_host_pause_trips_the_firmware_watchdog(duav_run, hil, tmp_path):
    watchdog_s = 0.5
    sets = BRIEF + [f"hardware.watchdog_timeout_s={watchdog_s}"]
    board = hil(sets=sets)
    proc = run_duav(duav_run, tmp_path / "hw", "--hw", board.device, sets=sets, popen=True)
    time.sleep(5.0)  # handshake, 0.6 s arming, a few seconds of climbing
    proc.send_signal(signal.SIGSTOP)
    time.sleep(1.5)
    proc.send_signal(signal.SIGCONT)
    _, stderr = proc.communicate(timeout=60)
    trace = board.stop()

    # The host learns it from the telemetry's failsafe flag and ends the run.
    assert proc.returncode == 1, stderr
    assert "device reports failsafe" in stderr
    c = Run(proc.returncode, "", stderr, tmp_path / "hw").counters
    assert c["rig_watchdog_trips"] >= 1 and c["rig_failsafe_ticks"] >= 1

    # On the pin: the first minimum pulse after the flight's throttle once the host has gone
    # silent (no byte for 0.1 s, ten of its 10-ms ticks: the pause). In flight the damped F-SMFC
    # may itself command the minimum for a tick (docs/controllers.md, "What it costs"), which is
    # not the watchdog. The trace row comes at most one plant step (1 ms) after that pulse ended.
    flying = first(trace, lambda r: r["pulse_us"] > 1300)
    assert flying is not None, "the firmware never left the minimum"
    tripped = first(trace, lambda r: r["t_s"] > flying["t_s"] and r["t_s"] - r["last_rx_s"] > 0.1
                    and r["pulse_us"] <= PWM_MIN_US + EDGE_US)
    assert tripped is not None, "the ESC never went back to minimum"
    delay_s = tripped["t_s"] - tripped["last_rx_s"]
    print(f"watchdog {watchdog_s} s: last host byte to the end of the first minimum pulse "
          f"{delay_s * 1e3:.2f} ms")
    # Trip when more than watchdog_s passed after the last command reached the firmware (0.12 ms
    # after its last byte), judged on the 1 ms tick; the minimum is loaded at the next load
    # point (<= 2.5 ms), applied at the next frame (0.49 ms), measured at the end of its 1 ms
    # pulse, logged at the next plant step (<= 1 ms).
    assert watchdog_s + 0.001 <= delay_s <= watchdog_s + 0.00012 + 0.001 + 0.0025 + 0.00049 + 0.001 + 0.001 + 0.0005
    # Latched: the ESC stays at minimum although the host's commands resumed after the pause.
    assert all(r["pulse_us"] <= PWM_MIN_US + EDGE_US for r in trace if r["t_s"] >= tripped["t_s"])


def test_dry_run_then_flight_on_the_same_board(duav_run, hil, tmp_path):
    board = hil()
    dry = run_duav(duav_run, tmp_path / "dry", "--hw", board.device, "--dry-run",
                   sets=["reference.type=waypoints", "reference.points=[[0, 0], [2, 20]]",
                         "run.duration_s=2"])
    assert dry.returncode == 0, dry.stderr
    assert dry.summary["outcome"] == "completed"
    time.sleep(0.3)
    flight = run_duav(duav_run, tmp_path / "hw", "--hw", board.device, sets=BRIEF)
    trace = board.stop()
    assert flight.returncode == 0, flight.stderr
    assert flight.summary["outcome"] == "completed"
    # Two sessions on one board: the terminal was opened twice, and between and after the
    # sessions the firmware's idle telemetry went nowhere (no host listening).
    assert board.summary["host_opens"] == 2
    # The gap between the sessions: the first stretch of 0.25 s without a byte from the host.
    gap = first(trace, lambda r: r["last_rx_s"] > 0 and r["t_s"] - r["last_rx_s"] > 0.25)
    assert gap is not None
    # The dry run never armed: the pulse stayed at minimum throughout it; the flight then did.
    assert all(abs(r["pulse_us"] - PWM_MIN_US) <= EDGE_US for r in trace
               if 0.01 < r["t_s"] <= gap["t_s"])
    assert max(r["z_mm"] for r in trace if r["t_s"] <= gap["t_s"]) == 0.0
    assert max(r["z_mm"] for r in trace) > 40.0


def test_hello_refused_while_armed(duav_run, hil, tmp_path):
    # One pilot per device (docs/protocol.md) on the real firmware: a second duav_run is refused
    # by the lock before it opens the port (opening resets an Arduino); a HELLO written straight
    # to the flying board is answered by the firmware with ERROR BAD_STATE, and the flight goes
    # on, lands and is disarmed.
    board = hil()
    a = run_duav(duav_run, tmp_path / "a", "--hw", board.device, sets=BRIEF, popen=True)
    time.sleep(5.0)
    b = run_duav(duav_run, tmp_path / "b", "--hw", board.device, sets=BRIEF, timeout=30)
    assert b.returncode == 1, b.stderr
    assert re.search(rf"in use by another pilot \(duav_run pid {a.pid}\b", b.stderr), b.stderr
    try:
        fd = os.open(board.device, os.O_WRONLY | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError:
        fd = None  # TIOCEXCL keeps a second opener out without CAP_SYS_ADMIN
    if fd is not None:
        os.write(fd, rigtest.hello_frame(seq=7, nonce=0xC0FFEE))
        os.close(fd)
    _, stderr = a.communicate(timeout=60)
    trace = board.stop()
    assert a.returncode == 0, stderr
    c = Run(a.returncode, "", stderr, tmp_path / "a").counters
    if fd is not None:
        assert c["link_device_errors"] == 1  # the firmware's ERROR, read by the flying pilot
    assert c["rig_failsafe_ticks"] == 0 and c["landing_touchdown"] == 1
    assert max(r["z_mm"] for r in trace) > 40.0
    # Landed before the pin went back to the minimum for good.
    last_flying = max(i for i, r in enumerate(trace) if r["pulse_us"] > PWM_MIN_US + EDGE_US)
    assert trace[last_flying]["z_mm"] <= rigtest.LANDED_MM
