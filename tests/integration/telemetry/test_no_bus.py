"""No bus: duav_run in a namespace without any multicast route warns once, says how to fix it,
and still writes a complete, decodable run.lcmlog and exits 0."""
from __future__ import annotations

import subprocess

import numpy as np

import checks
from duav import lcmlog
from conftest import BUS_URL


def test_unreachable_bus_still_gives_a_complete_log(routeless_namespace, duav_run, sim_config,
                                                    tmp_path):
    out = tmp_path / "run"
    duration_s = 5.0
    run = subprocess.run(routeless_namespace.cmd([
        duav_run, "--config", sim_config, "--output", out, "--duration", duration_s, "--quiet",
        "--lcm-url", BUS_URL, "--set", "telemetry.rate_hz=0", "--set", "output.csv_decimation=1"]),
        capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr

    # One bus warning (the printed F-SMFC also warns of its saturation limit cycle, issue 13).
    warnings = [line for line in run.stderr.splitlines()
                if "warning" in line.lower() and "saturated" not in line]
    assert len(warnings) == 1, run.stderr
    assert BUS_URL in warnings[0]
    assert "sudo ip route add 224.0.0.0/4 dev lo" in run.stderr
    assert "ttl=0" in run.stderr
    # LCM's own multi-line notice is pre-empted: duav says it once, in its own words.
    assert "LCM requires a valid multicast route" not in run.stderr

    log = lcmlog.read_log(out / "run.lcmlog")
    assert log.unknown == {}
    counts = checks.duav_counts(log)
    summary = log["DUAV_SUMMARY"].messages[0]
    assert summary.outcome == "completed"
    assert counts["DUAV_RUN_INFO"] == 1 and counts["DUAV_SUMMARY"] == 1
    assert counts["DUAV_STATE"] == counts["DUAV_COMMAND"] == counts["DUAV_GAINS"] == summary.ticks
    assert summary.ticks >= duration_s / 0.001
    # Simulated time base: utime = round(t_s * 1e6), one sample time apart, from t = 0.
    state = log["DUAV_STATE"]
    assert state.utime[0] == 0
    np.testing.assert_array_equal(state.utime, np.round(state.t_s * 1e6).astype(np.int64))
    np.testing.assert_array_equal(np.diff(state.utime), 1000)
    assert not log["DUAV_RUN_INFO"].messages[0].utime_is_wall_clock
    # LCM's own Python reader walks the whole file (duav writes it without LCM's writer): the
    # events are numbered 0, 1, 2, ... in order, and the last one is the summary, so nothing was
    # cut off.
    events = lcmlog.lcm.EventLog(str(out / "run.lcmlog"), "r")
    numbers = []
    last = None
    for last in events:
        numbers.append(last.eventnum)
    events.close()
    assert numbers == list(range(sum(counts.values())))
    assert last is not None and last.channel == "DUAV_SUMMARY"

    checks.assert_matches_csv(log, out / "timeseries.csv")
    checks.assert_matches_summary_json(log, out / "summary.json")
