"""duav_run --hw against duav_emulator through a real pseudo-terminal, for what needs the real
program: a shortened trapezoid against the same scenario simulated (the damped F-SMFC, and the
printed law's contrast), a pulled cable's outputs, every signal mid-flight, a second pilot, the
identification and tuning experiments cut short, a long spin wait, and the command line's
errors. Every hw_* config flies in one of them. The other faults of
docs/rig.md's table are proven in virtual time with exact counts (tests/unit/test_serial.cpp,
RigProcess.* and RigExperiment.*)."""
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


def saturated_share(run):
    m = run.summary["metrics"]
    return m["time_saturated_s"] / m["duration_s"]


# The shortened trapezoid's climb (10 mm/s), for the printed law's contrast.
PRINTED_CLIMB = ["reference.type=waypoints", "reference.points=[[0, 0], [6, 60]]",
                 "run.duration_s=6"]


def test_flight_matches_simulation_and_flies_the_damped_law(duav_run, emulator, tmp_path):
    """configs/hw_fsmfc.yaml (the suite's default) over the shortened trapezoid, through the
    emulator, against the same scenario simulated: the RMSEs agree, the link is clean, the loop
    flies the vehicle down and disarms it on the ground. It flies the damped F-SMFC
    (docs/rig.md), never the undamped printed law: saturated less than 5 % of the flight,
    simulated and through the emulator's 10-bit altimeter, where one 0.78-mm code would move the
    k_2 e_2 term by 400 us, all the headroom above hover, and the observer of eq. (1)
    (estimator.velocity: observer) keeps a code's step to 250 us of command
    (docs/controllers.md, "The damped law on a 10-bit altimeter"). The printed law on the same
    emulated rig sits on the limits from the climb on (the climb's first 6 s flown here)."""
    emu = emulator()
    hw = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device, sets=SHORT_TRAPEZOID)
    trace = emu.stop()
    assert hw.returncode == 0, hw.stderr
    assert "surface: damped" in hw.summary["config"]
    sim = run_duav(duav_run, tmp_path / "sim", sets=SHORT_TRAPEZOID)
    assert sim.returncode == 0 and saturated_share(sim) < 0.05, sim.summary["metrics"]
    assert sim.summary["warnings"] == []
    # The vehicle flew: the emulator's true altitude reached the hold at 80 mm ...
    assert max(r["z_true_mm"] for r in trace) > 60.0
    # ... and was flown down by the loop's descent (in the CSV) and disarmed on the ground.
    rigtest.assert_landed_then_disarmed(trace)
    assert hw.counters["landing_touchdown"] == 1
    rows = hw.rows()
    assert rows[0]["phase"] == "running" and len(rows) > 100
    assert rows[-1]["phase"] == "landing"
    check_lcm_log(hw.out)
    # The comparisons assume the loop kept real time. A machine that held it off the CPU for
    # more than 5 periods at p99 (a loaded VM: hypervisor steal) flies a different, delayed loop;
    # that is reported, not judged.
    late_p99_us = hw.counters["rig_tick_late_p99_us"]
    if late_p99_us > 5 * 10000:
        pytest.skip(f"no real time on this machine: tick lateness p99 {late_p99_us} us "
                    f"({hw.counters['rig_missed_ticks']} of {hw.summary['ticks']} ticks missed)")
    assert_rmse_close(hw, sim, RMSE_REL_TOL, RMSE_ABS_TOL_MM)
    assert_clean_link(hw)
    assert saturated_share(hw) < 0.05
    emu = emulator()
    printed = run_duav(duav_run, tmp_path / "printed", "--hw", emu.device,
                       sets=PRINTED_CLIMB + ["controller.fsmfc.surface=printed"])
    emu.stop()
    assert printed.returncode == 0, printed.stderr
    if printed.counters["rig_tick_late_p99_us"] > 5 * 10000:
        pytest.skip("no real time on this machine")
    print(f"saturated: damped {saturated_share(hw):.1%} emulated, {saturated_share(sim):.1%} "
          f"simulated; printed {saturated_share(printed):.1%} emulated")
    assert saturated_share(hw) < 0.5 * saturated_share(printed)
    # Either way the run says it sat on the limits (metrics.hpp, kSaturationWarningShare).
    assert printed.summary["warnings"] and "saturated" in printed.summary["warnings"][0]


def test_disconnect_fails_and_device_goes_failsafe(duav_run, emulator, tmp_path):
    # The one in-flight exception flown through the real program (the others, and this one's
    # tick, are proven in virtual time: RigProcess.DisconnectIsALostLinkAtItsTick,
    # RigExperiment.ALostLinkIsRecordedAndRethrown): what the outputs and the device look like.
    emu = emulator("--disconnect-after", "1.5", "--linger-s", "3")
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


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT],
                         ids=lambda s: s.name)
def test_every_signal_lands_and_disarms(duav_run, emulator, tmp_path, sig):
    # A closed terminal (SIGHUP), Ctrl-C, kill and Ctrl-\ all end the flight the same way: the
    # controlled descent, flown and logged by the loop, DISARM only once landed.
    emu = emulator()
    proc = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device,
                    sets=BRIEF + ["output.csv_decimation=1"], popen=True)
    time.sleep(3.0)  # handshake, arming, ~2 s of the climb to 60 mm at 10 mm/s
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


# A short flight of hw_pid.yaml: 40 mm in 4 s, held 1 s.
PILOT = ["reference.type=waypoints", "reference.points=[[0, 0], [4, 40], [5, 40]]",
         "run.duration_s=5"]


def test_second_pilot_is_refused(duav_run, emulator, tmp_path):
    # One pilot per device (docs/protocol.md): a second duav_run on the flying device is refused
    # by the lock, naming the first one's pid, before it sends a byte; a HELLO written straight to
    # the device (a pilot that ignores the lock; root passes TIOCEXCL) is refused by the device.
    # The first flight goes on, lands and is disarmed on the ground. configs/hw_pid.yaml flies
    # it (hw_fsmfc and hw_smc fly in the tests above and below: every hw_* config flies).
    cfg = CONFIGS / "hw_pid.yaml"
    emu = emulator(config=cfg)
    a = run_duav(duav_run, tmp_path / "a", "--hw", emu.device, sets=PILOT, config=cfg, popen=True)
    time.sleep(3.0)  # flying
    b = run_duav(duav_run, tmp_path / "b", "--hw", emu.device, sets=PILOT, config=cfg, timeout=30)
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
    assert r.summary["controller"] == "pid"
    if hello_refused:
        # The device answered the foreign HELLO with ERROR BAD_STATE (read by the first pilot)
        # and stayed armed: the flight did not see a failsafe.
        assert r.counters["link_device_errors"] == 1
        assert r.counters["rig_failsafe_ticks"] == 0
    assert max(row["z_true_mm"] for row in trace) > 5.0  # it left the ground (12 mm measured)
    rigtest.assert_landed_then_disarmed(trace)
    assert len(rigtest.disarms(trace)) == 1  # armed once, disarmed once: nobody else did


def test_identification_experiment_flies_briefly(duav_run, emulator, tmp_path):
    # configs/experiments/identify_hw.yaml as a user first tries it against the emulator, cut to
    # 9 s: its stabiliser and fit, its lift rate (20 mm/s) to 100 mm instead of 400 (5 s), then
    # 1.5 s of its PRBS. The whole 180 s of real time belongs on the rig, not in the suite; a fit
    # from 1.5 s of excitation may fail, and must then fail cleanly, the data kept.
    import yaml
    spec = yaml.safe_load((CONFIGS / "experiments" / "identify_hw.yaml").read_text())
    spec["config"] = str(CONFIGS / "hw_fsmfc.yaml")
    spec["experiment"]["stabiliser"].update(setpoint_mm=100, lift_time_s=5)
    spec["experiment"]["excitation"]["start_s"] = 7.5
    brief = tmp_path / "identify_brief.yaml"
    brief.write_text(yaml.safe_dump(spec))
    emu = emulator()
    r = run_duav(duav_run, tmp_path / "id", f"--identify={brief}", "--hw", emu.device,
                 "--duration", "9")
    trace = emu.stop()
    assert "aborted" not in r.stderr, r.stderr
    assert r.returncode == 0 or "the data are in" in r.stderr, r.stderr
    rows = rigtest.read_trace(tmp_path / "id" / "identification.csv")
    assert len(rows) == 900  # every tick of 9 s at 100 Hz, for the fit
    lifted = first(rows, lambda row: row["t_s"] >= 7.5)
    assert 60.0 < lifted["z_mm"] < 140.0  # near the stabiliser's 100 mm when the PRBS starts
    # The experiment loop landed and disarmed the vehicle at the end, as after any run.
    assert trace[-1]["device_state"] == 0 and trace[-1]["device_pwm_us"] == 1000


def test_tune_zn_step_test_flies_briefly(duav_run, emulator, tmp_path):
    # duav_run --tune-zn --hw (the reaction-curve test of Table 1 on the rig) as a user first
    # tries it against the emulator, shortened to 14 s: the stabiliser lifts the vehicle to 100 mm
    # in 6 s, the 40-us step comes at 10 s. The stabilised vehicle needs tens of seconds to settle
    # (configs/experiments/tune_zn_sim.yaml takes 250 s), so this record cannot be fitted: the
    # run must end in the fit's documented refusal, with every tick kept and the vehicle landed.
    spec = tmp_path / "tune_zn_brief.yaml"
    spec.write_text(
        "step_test:\n"
        "  duration_s: 14\n"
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
    assert len(rows) == 1400  # every tick of 14 s at 100 Hz
    before_step = first(rows, lambda row: row["t_s"] >= 9.5)
    assert 80.0 < before_step["z_mm"] < 120.0  # held at the stabiliser's 100 mm
    # The step enters tau_u at 10 s, on top of the stabiliser's command, which moves little in
    # one tick.
    k = next(i for i, row in enumerate(rows) if row["t_s"] >= 10.0 - 1e-9)
    assert rows[k]["tau_u_us"] - rows[k - 1]["tau_u_us"] == pytest.approx(40.0, abs=3.0)
    end = rows[-1]
    # The step lifted it: 40 mm when settled; the stabiliser's loop (b kp = 0.0247 s^-2,
    # b kd = 0.37 s^-1: poles at -0.087 and -0.283 s^-1) has risen 12 % of that, 5 mm, 4 s on.
    assert end["z_mm"] > before_step["z_mm"] + 3.0
    assert trace[-1]["device_state"] == 0 and trace[-1]["device_pwm_us"] == 1000


def test_spin_wait_of_most_of_a_period_flies(duav_run, emulator, tmp_path):
    # hardware.spin_wait_us (docs/rig.md, "Timing"): the hw_* configs spin 300 us of each tick,
    # so every flight in this file spins; here the spin takes 8 of the 10 ms, leaving the link
    # 2 ms of ppoll per tick, and all that arrives while spinning is read after the deadline.
    # configs/hw_smc.yaml flies it.
    cfg = CONFIGS / "hw_smc.yaml"
    emu = emulator(config=cfg)
    r = run_duav(duav_run, tmp_path / "hw", "--hw", emu.device, config=cfg,
                 sets=["reference.type=waypoints", "reference.points=[[0, 0], [3, 30]]",
                       "run.duration_s=3", "hardware.spin_wait_us=8000"])
    trace = emu.stop()
    assert r.returncode == 0, r.stderr
    assert r.summary["outcome"] == "completed"
    assert r.summary["controller"] == "smc"
    assert_clean_link(r)
    assert max(row["z_true_mm"] for row in trace) > 10.0  # it climbed towards 30 mm
    assert trace[-1]["device_state"] == 0 and trace[-1]["device_pwm_us"] == 1000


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
    # The hardware: section is validated in a simulation too (no --hw): file, line and key.
    bad = tmp_path / "bad_hardware.yaml"
    lines = (CONFIGS / "hw_fsmfc.yaml").read_text().splitlines(keepends=True)
    at = next(i for i, text in enumerate(lines) if text.startswith("hardware:")) + 1
    bad.write_text("".join(lines[:at] + ["  bogus_key: 1\n"] + lines[at:]))
    line = at + 1  # 1-based: the line after "hardware:"
    r = run_duav(duav_run, tmp_path / "f", "--duration", "1", config=bad)
    assert r.returncode == 2, r.stderr
    assert f"{bad}:{line}: key 'hardware.bogus_key'" in r.stderr, r.stderr
    assert not (tmp_path / "f" / "summary.json").exists()  # no partial output
