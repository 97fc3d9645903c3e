"""duav_run --hw against duav_emulator through a real pseudo-terminal: a shortened trapezoid
against the same scenario simulated, every injected fault with its documented outcome
(docs/rig.md, "Failsafes"), SIGINT mid-flight, a dry run, the identification and tuning
experiments cut short, and every hw_* config briefly."""
from __future__ import annotations

import os
import re
import signal
import time

import pytest

import rigtest
from conftest import CONFIGS, Run, run_duav
from rigtest import BRIEF, SHORT_TRAPEZOID, assert_clean_link, assert_rmse_close, check_lcm_log, first

# The RMSE of the emulated flight may differ from the simulation by this much: the rig quantises
# z to 0.78 mm (ADC, docs/rig.md), sees it one wire round trip late and estimates z' from the
# quantised samples; scheduling on a loaded machine adds stale ticks.
RMSE_REL_TOL = 0.25
RMSE_ABS_TOL_MM = 1.5


def check_failed_run(r, message):
    """What a run that ended on an exception leaves (docs/rig.md, "Failsafes"): exit 1, one
    error line naming `message`, and outputs as complete as an aborted run's: summary.json with
    outcome "error: ..." and the rig counters, the CSV, and an LCM log that decodes through its
    summary, whose outcome matches summary.json."""
    assert r.returncode == 1, r.stderr
    errors = [line for line in r.stderr.splitlines() if line.startswith("duav_run:")]
    assert len(errors) == 1 and message in errors[0], r.stderr
    summary = r.summary
    assert summary["outcome"].startswith("error: ") and message in summary["outcome"]
    assert errors[0] == "duav_run: " + summary["outcome"][len("error: "):]
    assert summary["ticks"] > 10  # it failed in flight, not at the handshake
    assert summary["counters"]["link_telemetry_received"] > 10
    # The CSV (decimated) is complete up to the failure, within one telemetry period of 0.1 s.
    t_failed_s = summary["ticks"] * summary["sample_time_s"]
    assert float(r.rows()[-1]["t_s"]) >= t_failed_s - 0.1 - 1e-9
    log = check_lcm_log(r.out)
    assert list(log["DUAV_SUMMARY"].outcome) == [summary["outcome"]]
    assert log["DUAV_STATUS"].messages[-1].phase_name == "done"
    return summary["counters"]


def test_flight_matches_simulation(duav_run, emulator, tmp_path):
    emu = emulator()
    hw = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device, sets=SHORT_TRAPEZOID)
    trace = emu.stop()
    assert hw.returncode == 0, hw.stderr
    sim = run_duav(duav_run, tmp_path / "sim", sets=SHORT_TRAPEZOID)
    # The comparison assumes the loop kept real time. A machine that held it off the CPU for
    # more than 5 periods at p99 (a loaded VM: hypervisor steal) flies a different, delayed loop;
    # that is reported, not judged.
    late_p99_us = hw.counters["rig_tick_late_p99_us"]
    if late_p99_us > 5 * 10000:
        pytest.skip(f"no real time on this machine: tick lateness p99 {late_p99_us} us "
                    f"({hw.counters['rig_missed_ticks']} of {hw.summary['ticks']} ticks missed)")
    assert_rmse_close(hw, sim, RMSE_REL_TOL, RMSE_ABS_TOL_MM)
    assert_clean_link(hw)
    # The vehicle flew: the emulator's true altitude reached the hold at 80 mm.
    assert max(r["z_true_mm"] for r in trace) > 60.0
    # ... and was flown down by the loop's descent (in the CSV) and disarmed on the ground.
    rigtest.assert_landed_then_disarmed(trace)
    assert hw.counters["landing_touchdown"] == 1
    rows = hw.rows()
    assert rows[0]["phase"] == "running" and len(rows) > 100
    assert rows[-1]["phase"] == "landing"
    check_lcm_log(hw.out)


def saturated_share(run):
    m = run.summary["metrics"]
    return m["time_saturated_s"] / m["duration_s"]


def test_hw_fsmfc_flies_the_damped_law(duav_run, emulator, tmp_path):
    """configs/hw_fsmfc.yaml flies the damped F-SMFC (docs/rig.md), never the undamped printed
    law. The shortened trapezoid is saturated less than 5 % of the flight, simulated and through
    the emulator's 10-bit altimeter: there one 0.78-mm code would move the k_2 e_2 term by
    400 us, all the headroom above hover, and the observer of eq. (1) (estimator.velocity:
    observer) keeps a code's step to 250 us of command (docs/controllers.md, "The damped law on
    a 10-bit altimeter"). The printed law on the same emulated rig sits on the limits."""
    emu = emulator()
    damped = run_duav(duav_run, tmp_path / "damped", "--hw", emu.device, sets=SHORT_TRAPEZOID)
    emu.stop()
    assert damped.returncode == 0, damped.stderr
    assert "surface: damped" in damped.summary["config"]
    sim = run_duav(duav_run, tmp_path / "sim", sets=SHORT_TRAPEZOID)
    assert sim.returncode == 0 and saturated_share(sim) < 0.05, sim.summary["metrics"]
    assert sim.summary["warnings"] == []
    emu = emulator()
    printed = run_duav(duav_run, tmp_path / "printed", "--hw", emu.device,
                       sets=SHORT_TRAPEZOID + ["controller.fsmfc.surface=printed"])
    emu.stop()
    assert printed.returncode == 0, printed.stderr
    if printed.counters["rig_tick_late_p99_us"] > 5 * 10000:
        pytest.skip("no real time on this machine")
    print(f"saturated: damped {saturated_share(damped):.1%} emulated, {saturated_share(sim):.1%} "
          f"simulated; printed {saturated_share(printed):.1%} emulated")
    assert saturated_share(damped) < 0.05
    assert saturated_share(damped) < 0.5 * saturated_share(printed)
    # Either way the run says it sat on the limits (metrics.hpp, kSaturationWarningShare).
    assert printed.summary["warnings"] and "saturated" in printed.summary["warnings"][0]


def test_dropped_frames_are_tolerated_and_counted(duav_run, emulator, tmp_path):
    emu = emulator("--drop", "0.05")
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device, sets=BRIEF)
    emu.stop()
    assert r.returncode == 0, r.stderr
    c = r.counters
    assert r.summary["outcome"] == "completed"
    assert c["link_lost_device_frames"] > 0  # gaps in the device's seq
    assert c["rig_stale_ticks"] > 0
    assert c["link_acked_commands"] < c["link_frames_sent"]


def test_light_corruption_is_tolerated_and_counted(duav_run, emulator, tmp_path):
    emu = emulator("--corrupt", "0.02")
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device, sets=BRIEF)
    emu.stop()
    assert r.returncode == 0, r.stderr
    c = r.counters
    assert c["link_crc_errors"] + c["link_cobs_errors"] + c["link_short_errors"] > 0
    assert c["rig_device_rx_error_ticks"] > 0  # the device reported what it rejected
    assert c["rig_error_storm"] == 0


def test_corruption_storm_lands_and_disarms(duav_run, emulator, tmp_path):
    emu = emulator("--corrupt", "0.3")
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device,
                 sets=BRIEF + ["hardware.handshake.attempts=30"])
    trace = emu.stop()
    c = check_failed_run(r, "protocol error storm")
    assert c["rig_error_storm"] == 1 and c["rig_link_lost"] == 0
    # safe_stop flew the descent (duav/descent.hpp, one SET_PWM per tick) and disarmed,
    # before summary.json was written; had every DISARM been lost, the watchdog took over. The
    # ESC ends at minimum either way, and the counter says which.
    assert c["rig_safe_stop_ticks"] > 0
    assert trace[-1]["device_pwm_us"] == 1000
    assert trace[-1]["device_state"] == (0 if c["rig_disarmed"] else 3)


def test_delayed_frames_show_in_latency(duav_run, emulator, tmp_path):
    emu = emulator("--delay", "0.05", "--delay-ms", "40")
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device, sets=BRIEF)
    emu.stop()
    assert r.returncode == 0, r.stderr
    c = r.counters
    assert c["link_latency_max_us"] >= 40000
    assert c["link_latency_p50_us"] < 40000
    assert c["rig_stale_ticks"] > 0


def test_stall_is_a_lost_link(duav_run, emulator, tmp_path):
    # The firmware stops for 3 s, 4 s into the flight: no telemetry for more than
    # safety.max_stale_ticks (100 ticks = 1 s) -> controlled descent, exit 1.
    emu = emulator("--stall-at", "4", "--stall-for", "3")
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device, sets=BRIEF)
    trace = emu.stop()
    assert r.returncode == 1
    assert "lost link: no telemetry for 101 ticks" in r.summary["outcome"]
    assert r.counters["rig_stale_ticks"] >= 101
    rows = r.rows()
    assert rows[-1]["phase"] == "landing"
    check_lcm_log(r.out)
    # When the firmware resumed, its watchdog (2 s) had expired: failsafe, ESC to minimum.
    assert trace[-1]["device_pwm_us"] == 1000
    assert "watchdog trips 1" in emu.stderr


def test_disconnect_fails_and_device_goes_failsafe(duav_run, emulator, tmp_path):
    emu = emulator("--disconnect-after", "3", "--linger-s", "3")
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device, sets=BRIEF)
    trace = emu.stop(wait_for_exit_s=15)  # it exits 3 s after the disconnect
    c = check_failed_run(r, "serial link lost")
    assert "the device's watchdog sets the ESC to minimum 2 s after" in r.stderr
    assert c["rig_link_lost"] == 1
    assert c["rig_disarmed"] == 0 and c["rig_safe_stop_ticks"] == 0  # nothing reached it
    # The device, still powered, trips its watchdog hardware.watchdog_timeout_s after the last
    # frame it got, at its next 1 ms timer tick.
    tripped = first(trace, lambda row: row["device_state"] == 3)
    assert tripped is not None
    assert 2.0 < tripped["t_s"] - tripped["last_rx_s"] <= 2.0 + 0.001 + 1e-6
    assert tripped["device_pwm_us"] == 1000


# The plausibility checks (docs/rig.md, "Failsafes"): each ends the flight in a blind descent at
# the floor (the sensor cannot see the ground any more) to landing.max_duration_s, here 6 s:
# from at most 60 mm that is on the ground, b x 500 us = 12.3 mm/s^2 down reaching it in 3.1 s.
BLIND = ["landing.max_duration_s=6"]


def test_frozen_sensor_is_caught_within_the_frozen_time(duav_run, emulator, tmp_path):
    # Issue 14: a laser frozen at 8 s in the climb was caught by the tracking error at 15 s,
    # 640 mm up. The frozen check: a reading within 2 mm for T although the mean command drives
    # eq. (1) at a (less 1 mm/s^2 unmodelled) that no motion survives that long: a T^2 / 8 >
    # 4 mm. At full thrust (2000 us: a = 0.024674 x 402 - 1 = 8.92 mm/s^2) T = 1.89 s, 190 ticks;
    # less thrust takes longer. Frozen 3 s into the climb to 60 mm.
    emu = emulator("--stuck-sensor-at", "3")
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device,
                 sets=BRIEF + BLIND + ["output.csv_decimation=1"])
    trace = emu.stop()
    assert r.returncode == 1, r.stderr
    assert "frozen" in r.summary["outcome"], r.summary["outcome"]
    rows = r.rows()
    running = [row for row in rows if row["phase"] == "running"]
    z = [float(row["z_measured_mm"]) for row in running]
    last_move = max(i for i in range(1, len(z)) if abs(z[i] - z[i - 1]) > 0.0)
    ticks_to_detect = len(running) - last_move
    # Counted from the reading's last change; the stretch may have begun up to the 2-mm band
    # earlier (at the climb's 10 mm/s: 20 ticks), so detection can come that much sooner.
    assert 190 - 25 <= ticks_to_detect <= 400, ticks_to_detect
    print(f"frozen sensor: detected {ticks_to_detect} ticks after the reading froze")
    start = rigtest.descent_start(trace)
    assert start is not None
    top = rigtest.assert_no_climb_after(trace, start)
    assert top < 120.0  # not the 640 mm (and the top stop) of issue 14
    assert r.counters["landing_touchdown"] == 0  # blind: to the timeout
    rigtest.assert_landed_then_disarmed(trace)


@pytest.mark.parametrize("offset_mm,fault", [(2000.0, "outside the sensor's range"),
                                              (100.0, "a jump")])
def test_implausible_reading_is_caught_at_once(duav_run, emulator, tmp_path, offset_mm, fault):
    # 3 s into the flight the laser reads offset_mm higher: past its range end (saturated at
    # 1000 mm) or a 100-mm jump no motion makes in a tick. Either is caught at the first such
    # reading: the CSV's last running row still has the true reading.
    emu = emulator("--laser-offset-at", "3", "--laser-offset-mm", str(offset_mm))
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device,
                 sets=BRIEF + BLIND + ["output.csv_decimation=1"])
    trace = emu.stop()
    assert r.returncode == 1, r.stderr
    assert fault in r.summary["outcome"], r.summary["outcome"]
    rows = r.rows()
    running = [row for row in rows if row["phase"] == "running"]
    landing = [row for row in rows if row["phase"] == "landing"]
    assert float(running[-1]["z_measured_mm"]) < 100.0  # every running tick read the truth
    assert float(landing[0]["z_measured_mm"]) > float(running[-1]["z_measured_mm"]) + 90.0
    start = rigtest.descent_start(trace)
    assert start is not None
    rigtest.assert_no_climb_after(trace, start)
    rigtest.assert_landed_then_disarmed(trace)


def test_esc_ignoring_commands_trips_a_limit(duav_run, emulator, tmp_path):
    emu = emulator("--esc-ignore-at", "3")
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device,
                 sets=BRIEF + BLIND + ["safety.max_tracking_error_mm=15"])
    trace = emu.stop()
    assert r.returncode == 1
    assert "tracking error" in r.summary["outcome"] or "altitude" in r.summary["outcome"]
    # The ESC kept its output while the device's pulse changed: the host cannot land such a
    # vehicle, it can only disarm and report (docs/rig.md: the kill switch is the remedy).
    late = [row for row in trace if row["t_s"] > trace[-1]["t_s"] - 0.5]
    assert len({row["esc_pwm_us"] for row in late}) == 1
    assert trace[-1]["device_state"] == 0


def test_host_pause_trips_the_device_watchdog(duav_run, emulator, tmp_path):
    emu = emulator()
    proc = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device, sets=BRIEF, popen=True)
    time.sleep(4.0)  # handshake, 0.6 s arming, a few seconds of flight
    paused_at = time.monotonic()
    proc.send_signal(signal.SIGSTOP)
    time.sleep(2.6)
    proc.send_signal(signal.SIGCONT)
    _, stderr = proc.communicate(timeout=60)
    trace = emu.stop()
    assert proc.returncode == 1
    assert "device reports failsafe" in stderr
    tripped = first(trace, lambda row: row["device_state"] == 3)
    assert tripped is not None
    t_pause = paused_at - emu.started_at
    # Tripped 2 s (hardware.watchdog_timeout_s) after the last command, which came just before
    # the pause (the emulator's clock starts within ~0.1 s of started_at). The device checks at
    # its 1 ms tick, so the trip lands in [timeout, timeout + 1 tick]; 1e-6 absorbs the decimal
    # trace's rounding.
    assert 2.0 - 1e-6 <= tripped["t_s"] - tripped["last_rx_s"] <= 2.0 + 0.001 + 1e-6
    assert abs(tripped["last_rx_s"] - t_pause) < 0.3


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT],
                         ids=lambda s: s.name)
def test_every_signal_lands_and_disarms(duav_run, emulator, tmp_path, sig):
    # A closed terminal (SIGHUP), Ctrl-C, kill and Ctrl-\ all end the flight the same way: the
    # controlled descent, flown and logged by the loop, DISARM only once landed.
    emu = emulator()
    proc = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device,
                    sets=BRIEF + ["output.csv_decimation=1"], popen=True)
    time.sleep(5.0)  # handshake, arming, ~3 s of the climb to 60 mm
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=60)
    trace = emu.stop()
    assert proc.returncode == 128 + sig, stderr  # after the landing (docs/cli.md)
    r = Run(proc.returncode, "", stderr, tmp_path / "hw")
    summary = r.summary
    assert "stop requested" in summary["outcome"]
    assert summary["counters"]["landing_touchdown"] == 1
    rows = r.rows()
    landing = [row for row in rows if row["phase"] == "landing"]
    assert len(landing) == summary["counters"]["landing_ticks"]  # every tick of it, in the CSV
    assert float(landing[0]["z_measured_mm"]) > 10.0  # it started in the air ...
    assert float(landing[-1]["z_measured_mm"]) <= 5.0  # ... and ended on the ground
    assert float(landing[-1]["tau_esc_us"]) == pytest.approx(1000.0)
    log = check_lcm_log(r.out)
    assert log["DUAV_STATUS"].messages[-1].phase_name == "done"
    start = rigtest.descent_start(trace)
    assert start is not None
    rigtest.assert_no_climb_after(trace, start)
    rigtest.assert_landed_then_disarmed(trace)


def test_second_pilot_is_refused(duav_run, emulator, tmp_path):
    # One pilot per device (docs/protocol.md): a second duav_run on the flying device is refused
    # by the lock, naming the first one's pid, before it sends a byte; a HELLO written straight to
    # the device (a pilot that ignores the lock; root passes TIOCEXCL) is refused by the device.
    # The first flight goes on, lands and is disarmed on the ground.
    emu = emulator()
    a = run_duav(duav_run, tmp_path / "a", "--hw", emu.device, sets=BRIEF, popen=True)
    time.sleep(5.0)  # flying
    b = run_duav(duav_run, tmp_path / "b", "--hw", emu.device, sets=BRIEF, timeout=30)
    assert b.returncode == 1, b.stderr
    assert re.search(rf"in use by another pilot \(duav_run pid {a.pid}\b", b.stderr), b.stderr
    hello_refused = False
    try:
        fd = os.open(emu.device, os.O_WRONLY | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError:  # TIOCEXCL keeps a second opener out without CAP_SYS_ADMIN
        fd = None
    if fd is not None:
        os.write(fd, rigtest.hello_frame(seq=7, nonce=0xC0FFEE))
        os.close(fd)
        hello_refused = True
    _, stderr = a.communicate(timeout=60)
    trace = emu.stop()
    assert a.returncode == 0, stderr
    r = Run(a.returncode, "", stderr, tmp_path / "a")
    assert r.summary["outcome"] == "completed"
    if hello_refused:
        # The device answered the foreign HELLO with ERROR BAD_STATE (read by the first pilot)
        # and stayed armed: the flight did not see a failsafe.
        assert r.counters["link_device_errors"] == 1
        assert r.counters["rig_failsafe_ticks"] == 0
    assert max(row["z_true_mm"] for row in trace) > 40.0
    rigtest.assert_landed_then_disarmed(trace)
    assert len(rigtest.disarms(trace)) == 1  # armed once, disarmed once: nobody else did


def test_lost_link_lands_without_a_climb(duav_run, emulator, tmp_path):
    # Issue 14: with frames dropped, a lost link used to start the descent from the last (even a
    # saturated) command and disarm in the air. Now the descent starts at its floor whatever the
    # last command was, and DISARM comes only once the ground is seen.
    emu = emulator("--drop", "0.3")
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device,
                 sets=BRIEF + ["safety.max_stale_ticks=6", "hardware.error_storm.max_errors=100000"])
    trace = emu.stop()
    assert r.returncode == 1, r.stderr
    assert "lost link: no telemetry for 7 ticks" in r.summary["outcome"]
    assert r.counters["landing_touchdown"] == 1
    start = rigtest.descent_start(trace)
    if start is not None:  # the link was lost in the air (not yet lifted off: nothing to climb)
        rigtest.assert_no_climb_after(trace, start)
    rigtest.assert_landed_then_disarmed(trace)


def test_garbage_on_the_line_is_no_error_storm(duav_run, emulator, tmp_path):
    # 1.6 kB/s of random bytes toward the host between frames: the decoder rejects and
    # resynchronises, no telemetry is lost, so the flight completes (issue 14, item 9).
    emu = emulator("--garbage-bps", "1600")
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device, sets=BRIEF)
    trace = emu.stop()
    assert r.returncode == 0, r.stderr
    c = r.counters
    assert r.summary["outcome"] == "completed"
    assert c["link_rejected_frames"] > 100  # the noise arrived and was rejected ...
    assert c["link_lost_device_frames"] == 0  # ... and cost no frame
    assert c["rig_error_storm"] == 0
    rigtest.assert_landed_then_disarmed(trace)


def test_dry_run_never_arms(duav_run, emulator, tmp_path):
    emu = emulator()
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device, "--dry-run",
                 sets=["reference.type=waypoints", "reference.points=[[0, 0], [2, 20]]",
                       "run.duration_s=2"])
    trace = emu.stop()
    assert r.returncode == 0, r.stderr
    assert all(row["device_state"] == 0 and row["device_pwm_us"] == 1000 for row in trace)
    assert r.summary["outcome"] == "completed"


def test_identification_experiment_flies_briefly(duav_run, emulator, tmp_path):
    # configs/experiments/identify_hw.yaml as a user first tries it (its header: against the
    # emulator), cut to 30 s: the stabiliser's lift to 400 mm (20 s), then 5 s of its PRBS. The
    # whole 180 s of real time belongs on the rig, not in the suite; a fit from 5 s of
    # excitation may fail, and must then fail cleanly, the data kept.
    spec = CONFIGS / "experiments" / "identify_hw.yaml"
    emu = emulator()
    r = run_duav(duav_run, tmp_path / "id", f"--identify={spec}", "--hw", emu.device,
                 "--duration", "30")
    trace = emu.stop()
    assert "aborted" not in r.stderr, r.stderr
    assert r.returncode == 0 or "the data are in" in r.stderr, r.stderr
    rows = rigtest.read_trace(tmp_path / "id" / "identification.csv")
    assert len(rows) == 3000  # every tick of 30 s at 100 Hz, for the fit
    lifted = first(rows, lambda row: row["t_s"] >= 25.0)
    assert 350.0 < lifted["z_mm"] < 450.0  # at the stabiliser's 400 mm when the PRBS starts
    # The experiment loop landed and disarmed the vehicle at the end, as after any run.
    assert trace[-1]["device_state"] == 0 and trace[-1]["device_pwm_us"] == 1000


def test_tune_zn_step_test_flies_briefly(duav_run, emulator, tmp_path):
    # duav_run --tune-zn --hw (the reaction-curve test of Table 1 on the rig) as a user first
    # tries it against the emulator, shortened to 18 s: the stabiliser lifts the vehicle to 100 mm
    # in 6 s, the 40-us step comes at 10 s. The stabilised vehicle needs tens of seconds to settle
    # (configs/experiments/tune_zn_sim.yaml takes 250 s), so this record cannot be fitted: the
    # run must end in the fit's documented refusal, with every tick kept and the vehicle landed.
    spec = tmp_path / "tune_zn_brief.yaml"
    spec.write_text(
        "step_test:\n"
        "  duration_s: 18\n"
        "  step_time_s: 10\n"
        "  step_us: 40\n"
        "  stabiliser: {setpoint_mm: 100, lift_time_s: 6, kp_us_per_mm: 1.0,\n"
        "               kd_us_s_per_mm: 15, velocity_filter_time_constant_s: 0.5}\n"
        "fit: {slope_half_window_s: 0.5, baseline_window_s: 2, settle_window_s: 2}\n")
    cfg = CONFIGS / "hw_pid.yaml"
    emu = emulator(config=cfg)
    out = tmp_path / "zn"
    r = run_duav(duav_run, out, f"--tune-zn={spec}", "--hw", emu.device, config=cfg)
    trace = emu.stop()
    assert r.returncode == 1, r.stderr
    assert "aborted" not in r.stderr, r.stderr
    assert "has not settled" in r.stderr and "the step test's data are in" in r.stderr, r.stderr
    rows = rigtest.read_trace(out / "step_test.csv")
    assert len(rows) == 1800  # every tick of 18 s at 100 Hz
    before_step = first(rows, lambda row: row["t_s"] >= 9.5)
    assert 80.0 < before_step["z_mm"] < 120.0  # held at the stabiliser's 100 mm
    # The step enters tau_u at 10 s, on top of the stabiliser's command, which moves little in
    # one tick.
    k = next(i for i, row in enumerate(rows) if row["t_s"] >= 10.0 - 1e-9)
    assert rows[k]["tau_u_us"] - rows[k - 1]["tau_u_us"] == pytest.approx(40.0, abs=3.0)
    end = rows[-1]
    assert end["z_mm"] > before_step["z_mm"] + 10.0  # the step lifted it (40 mm when settled)
    assert trace[-1]["device_state"] == 0 and trace[-1]["device_pwm_us"] == 1000


def test_spin_wait_of_most_of_a_period_flies(duav_run, emulator, tmp_path):
    # hardware.spin_wait_us (docs/rig.md, "Timing"): the hw_* configs spin 300 us of each tick,
    # so every flight in this file spins; here the spin takes 8 of the 10 ms, leaving the link
    # 2 ms of ppoll per tick, and all that arrives while spinning is read after the deadline.
    emu = emulator()
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device,
                 sets=["reference.type=waypoints", "reference.points=[[0, 0], [3, 30]]",
                       "run.duration_s=3", "hardware.spin_wait_us=8000"])
    trace = emu.stop()
    assert r.returncode == 0, r.stderr
    assert r.summary["outcome"] == "completed"
    assert_clean_link(r)
    assert max(row["z_true_mm"] for row in trace) > 10.0  # it climbed towards 30 mm
    assert trace[-1]["device_state"] == 0 and trace[-1]["device_pwm_us"] == 1000


@pytest.mark.parametrize("name", ["hw_pid", "hw_smc", "hw_fsmfc"])
def test_every_hw_config_flies_briefly(duav_run, emulator, tmp_path, name):
    cfg = CONFIGS / f"{name}.yaml"
    emu = emulator(config=cfg)
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device, "--duration", "2", config=cfg)
    emu.stop()
    assert r.returncode == 0, r.stderr
    assert r.summary["controller"] == name[3:]
    assert r.counters["link_telemetry_received"] > 100


def test_cli_errors(duav_run, tmp_path):
    r = run_duav(duav_run, tmp_path / "a", "--hw", "/dev/null", sets=BRIEF)
    assert r.returncode == 1 and "not a serial device" in r.stderr
    r = run_duav(duav_run, tmp_path / "b", "--hw", "/dev/null", sets=["safety.max_stale_ticks=0"])
    assert r.returncode == 2 and "safety.max_stale_ticks" in r.stderr
    r = run_duav(duav_run, tmp_path / "c", "--hw", "/dev/null", "--baud", "12345")
    assert r.returncode == 2 and "unsupported baud rate" in r.stderr
    # A spin wait of the whole 10-ms period would never sleep; a negative one means nothing.
    r = run_duav(duav_run, tmp_path / "d", "--hw", "/dev/null", sets=["hardware.spin_wait_us=10000"])
    assert r.returncode == 2 and "hardware.spin_wait_us" in r.stderr and "sample period" in r.stderr
    r = run_duav(duav_run, tmp_path / "e", "--hw", "/dev/null", sets=["hardware.spin_wait_us=-1"])
    assert r.returncode == 2 and "hardware.spin_wait_us" in r.stderr, r.stderr
