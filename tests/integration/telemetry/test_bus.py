"""duav_run publishing on a real LCM bus, through real processes, inside a private network
namespace: lcm-logger records the run, lcm-logplayer replays it, and everything decodes with the
generated Python types to the same messages as run.lcmlog, timeseries.csv and summary.json."""
from __future__ import annotations

import pathlib
import signal
import subprocess
import sys
import time

import numpy as np

import checks
from duav import lcmlog
from conftest import BUS_URL

HERE = pathlib.Path(__file__).resolve().parent
DURATION_S = 2.0


# A subscriber that falls behind loses datagrams: the kernel's receive buffer (LCM asks for more
# with recv_buf_size, capped by net.core.rmem_max) and LCM's per-subscription queue of 30 messages.
# At the configs' telemetry.rate_hz of 100 (300 messages/s) lcm-logger keeps up on a busy machine;
# at every 1 ms tick (3000/s) it drops some there, which is why run.lcmlog is always written.
LOGGER_URL = BUS_URL + "&recv_buf_size=4194304"


def start_logger(ns, lcm_bin: pathlib.Path, path: pathlib.Path) -> subprocess.Popen:
    # The native lcm-logger, not the wheel's Python wrapper: SIGINT must reach the program that
    # holds the unflushed messages.
    logger = subprocess.Popen(ns.cmd([lcm_bin / "lcm-logger", "-q", "-f",
                                      f"--lcm-url={LOGGER_URL}", path]),
                              stderr=subprocess.PIPE, text=True)
    ready = subprocess.run(ns.cmd([sys.executable, HERE / "probe_bus.py", BUS_URL, path]))
    if ready.returncode != 0:
        logger.kill()
        raise AssertionError(f"lcm-logger never received the probe: {logger.communicate()[1]}")
    return logger


def stop_logger(logger: subprocess.Popen) -> None:
    time.sleep(0.3)  # let the last datagrams (the summary) arrive
    logger.send_signal(signal.SIGINT)
    _, err = logger.communicate(timeout=10)
    assert logger.returncode == 0, err


def test_logger_and_logplayer_see_exactly_what_the_run_logged(
        bus_namespace, duav_run, lcm_bin, sim_config, tmp_path):
    ns = bus_namespace
    out = tmp_path / "run"
    recorded = tmp_path / "logger.lcmlog"

    logger = start_logger(ns, lcm_bin, recorded)
    try:
        # Watched live: real time at 100 Hz, every 10th 1 ms tick. output.csv_decimation counts
        # control ticks too, so 10 gives the CSV the same ticks and the three records line up
        # row for row.
        run = subprocess.run(ns.cmd([
            duav_run, "--config", sim_config, "--output", out, "--duration", DURATION_S,
            "--realtime", "--quiet", "--lcm-url", BUS_URL,
            "--set", "telemetry.rate_hz=100", "--set", "output.csv_decimation=10",
            "--set", "noise.std_mm=0.5"]), capture_output=True, text=True, timeout=120)
    finally:
        stop_logger(logger)
    assert run.returncode == 0, run.stderr
    # No bus warning; the printed F-SMFC's saturation warning (issue 13) is no business of the bus.
    bus_warnings = [line for line in run.stderr.splitlines()
                    if "warning" in line.lower() and "saturated" not in line]
    assert not bus_warnings, run.stderr

    own = lcmlog.read_log(out / "run.lcmlog")
    heard = lcmlog.read_log(recorded)
    assert heard.unknown == {"TEST_PROBE": heard.unknown.get("TEST_PROBE", 0)}

    # 1 ms ticks over DURATION_S, every 10th published: ticks 0, 10, 20, ...
    counts = checks.duav_counts(own)
    ticks = own["DUAV_SUMMARY"].messages[0].ticks
    assert ticks == round(DURATION_S / 0.001)
    assert counts["DUAV_RUN_INFO"] == 1 and counts["DUAV_SUMMARY"] == 1
    assert counts["DUAV_STATE"] == counts["DUAV_COMMAND"] == counts["DUAV_GAINS"] == ticks // 10
    np.testing.assert_array_equal(own["DUAV_STATE"].tick, np.arange(0, ticks, 10))
    np.testing.assert_array_equal(np.diff(own["DUAV_STATE"].utime), 10_000)
    assert counts["DUAV_STATUS"] >= 1

    checks.assert_same_messages(heard, own)
    checks.assert_matches_csv(heard, out / "timeseries.csv")
    checks.assert_matches_summary_json(heard, out / "summary.json")
    gains = heard["DUAV_GAINS"]
    assert set(gains.controller) == {"fsmfc"}
    # F-SMFC's scheduled k_2 stays inside eq. (25)'s bounds of Table 3.
    assert np.all((gains.k >= 12.5) & (gains.k <= 13.2))

    # Replay: lcm-logplayer publishes run.lcmlog again (paced by the simulated utime, 4x) and a
    # second logger hears the same messages.
    replayed = tmp_path / "replay.lcmlog"
    logger = start_logger(ns, lcm_bin, replayed)
    try:
        play = subprocess.run(ns.cmd([lcm_bin / "lcm-logplayer", "--speed=4",
                                      f"--lcm-url={BUS_URL}", out / "run.lcmlog"]),
                              capture_output=True, text=True, timeout=60)
    finally:
        stop_logger(logger)
    assert play.returncode == 0, play.stderr
    checks.assert_same_messages(lcmlog.read_log(replayed), own)


def test_two_runs_share_a_bus_by_prefix(bus_namespace, duav_run, lcm_bin, configs_dir, tmp_path):
    ns = bus_namespace
    recorded = tmp_path / "logger.lcmlog"
    logger = start_logger(ns, lcm_bin, recorded)
    runs = []
    try:
        for prefix, controller in (("A_", "pid"), ("B_", "smc")):
            out = tmp_path / prefix
            runs.append((prefix, controller, out, subprocess.Popen(ns.cmd([
                duav_run, "--config", configs_dir / f"sim_{controller}.yaml", "--output", out,
                "--duration", 1.0, "--realtime", "--quiet", "--lcm-url", BUS_URL,
                "--set", f"telemetry.channel_prefix={prefix}",
                "--set", "telemetry.rate_hz=100"]), stderr=subprocess.PIPE, text=True)))
        for *_, proc in runs:
            _, err = proc.communicate(timeout=60)
            assert proc.returncode == 0, err
    finally:
        stop_logger(logger)
    for prefix, controller, out, _ in runs:
        heard = lcmlog.read_log(recorded, prefix=prefix)
        checks.assert_same_messages(heard, lcmlog.read_log(out / "run.lcmlog", prefix=prefix))
        assert heard["DUAV_RUN_INFO"].messages[0].controller == controller
        # telemetry.rate_hz = 100 at 1 ms ticks: every 10th tick, 10 ms apart.
        np.testing.assert_array_equal(np.diff(heard["DUAV_STATE"].utime), 10_000)


def test_a_plain_run_is_quiet_and_publishes_only_when_asked(bus_namespace, duav_run, lcm_bin,
                                                             sim_config, tmp_path):
    """telemetry.publish: auto (the configs' default). On a working bus, a plain unpaced run
    prints nothing on stderr (no "could not keep up" note), sends nothing a listener could hear,
    and still writes every message to run.lcmlog; telemetry.publish=true publishes it."""
    import os
    ns = bus_namespace
    env = {k: v for k, v in os.environ.items() if k != "LCM_DEFAULT_URL"}  # LCM's default bus
    heard_by = {}
    for name, sets in (("plain", []), ("asked", ["--set", "telemetry.publish=true"])):
        out = tmp_path / name
        recorded = tmp_path / f"{name}.lcmlog"
        logger = start_logger(ns, lcm_bin, recorded)
        try:
            # Every tick (3 messages per 1 ms tick): the rate the bus could not keep up with.
            run = subprocess.run(ns.cmd([
                duav_run, "--config", sim_config, "--output", out, "--duration", 20.0,
                "--set", "telemetry.rate_hz=0", *sets]), capture_output=True, text=True,
                timeout=120, env=env)
        finally:
            stop_logger(logger)
        assert run.returncode == 0, run.stderr
        own = lcmlog.read_log(out / "run.lcmlog")
        counts = checks.duav_counts(own)
        assert counts["DUAV_STATE"] == own["DUAV_SUMMARY"].messages[0].ticks == 20_000
        heard_by[name] = (run.stderr, checks.duav_counts(lcmlog.read_log(recorded)))
    stderr, heard = heard_by["plain"]
    assert stderr == ""
    assert sum(heard.values()) == 0, heard
    # Asked for, the run is published: its run info, the first message, reaches the idle logger
    # (of the ticks, what the bus and the logger could carry: UDP is best effort).
    _, heard = heard_by["asked"]
    assert heard["DUAV_RUN_INFO"] == 1, heard
