"""duav.lcmlog (and its command duav-log): a log written with the generated Python types, read back into arrays.

The log is built here message by message, so every expected array is known by construction."""
import math
import pathlib
import subprocess
import sys

import lcm
import numpy as np
import pytest

import duav
from duav import lcmlog


def _state(k: int) -> "duav.state_t":
    m = duav.state_t()
    m.utime = 1000 * k  # 1 ms ticks in simulated time
    m.tick = k
    m.t_s = 0.001 * k
    m.z_mm = 0.5 * k
    m.zdot_mm_s = math.nan if k == 1 else 10.0
    m.z_d_mm = 0.01 * k  # the first ramp of eq. (31): 10 mm/s
    m.zdot_d_mm_s = 10.0
    m.zddot_d_mm_s2 = 0.0
    m.error_mm = 0.5 * k - 0.01 * k
    m.z_measured_mm = 0.5 * k
    m.zdot_estimate_mm_s = 9.0
    m.mode = duav.status_t.PHASE_RUNNING
    m.sample_status = duav.state_t.SAMPLE_OK
    return m


def _gains(k: int) -> "duav.gains_t":
    m = duav.gains_t()
    m.utime = 1000 * k
    m.tick = k
    m.controller = "fsmfc"
    for name in ("sigma", "kp", "ki", "kd", "integral", "k", "delta", "tau_v_mm_s2"):
        setattr(m, name, math.nan)
    m.k = 12.65 + k
    m.mu_k = [1.0, 0.0, 0.5 * k]
    m.mu_delta = [0.0, 1.0, 0.0]
    return m


def _summary() -> "duav.summary_t":
    m = duav.summary_t()
    m.utime = 2000
    m.run_id, m.controller, m.outcome = "r1", "fsmfc", "completed"
    m.final_phase = duav.status_t.PHASE_DONE
    m.ticks, m.samples = 3, 3
    m.rmse_mm = 11.268998  # Table 4, F-SMFC
    m.num_segments = 2
    m.segment_kind = ["ramp", "hold"]
    m.segment_start_s, m.segment_end_s = [0.0, 30.0], [30.0, 60.0]
    m.segment_samples = [2, 1]
    for name in ("duration_s", "rmse_mm", "mae_mm", "max_abs_error_mm", "iae_mm_s", "itae_mm_s2",
                 "control_effort_us2_s", "mean_abs_tau_u_us", "chattering_us",
                 "time_saturated_s"):
        setattr(m, "segment_" + name, [1.0, 2.0])
    m.num_counters = 1
    m.counter_name, m.counter_value = ["cvode_steps"], [77]
    return m


@pytest.fixture()
def log_path(tmp_path: pathlib.Path) -> pathlib.Path:
    path = tmp_path / "run.lcmlog"
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for k in range(3):
        log.write_event(1000 * k, "DUAV_STATE", _state(k).encode())
        log.write_event(1000 * k, "DUAV_GAINS", _gains(k).encode())
        log.write_event(1000 * k, "OTHER_RUN_DUAV_STATE", _state(10 + k).encode())
    log.write_event(2000, "DUAV_SUMMARY", _summary().encode())
    log.write_event(2000, "NOT_DUAV", b"\x01\x02\x03\x04\x05\x06\x07\x08payload")
    log.close()
    return path


def test_fields_become_arrays_of_the_right_type_and_shape(log_path):
    log = lcmlog.read_log(log_path)
    assert log.counts() == {"DUAV_STATE": 3, "DUAV_GAINS": 3, "OTHER_RUN_DUAV_STATE": 3,
                            "DUAV_SUMMARY": 1}
    assert log.unknown == {"NOT_DUAV": 1}
    state = log["DUAV_STATE"]
    assert state.type_name == "state_t"
    assert state.utime.dtype == np.int64
    np.testing.assert_array_equal(state.utime, [0, 1000, 2000])
    np.testing.assert_array_equal(state.timestamp, [0, 1000, 2000])
    np.testing.assert_array_equal(state.t_s, [0.0, 0.001, 0.002])
    np.testing.assert_array_equal(state["error_mm"], [0.0, 0.49, 0.98])
    assert np.isnan(state.zdot_mm_s[1]) and state.zdot_mm_s[0] == 10.0
    assert state.mode.dtype == np.int8
    np.testing.assert_array_equal(state.mode, [duav.status_t.PHASE_RUNNING] * 3)

    gains = log["DUAV_GAINS"]
    assert gains.mu_k.shape == (3, 3)  # fixed-size double[3] per message
    np.testing.assert_array_equal(gains.mu_k[:, 2], [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(gains.k, [12.65, 13.65, 14.65])
    assert list(gains.controller) == ["fsmfc"] * 3
    assert np.all(np.isnan(gains.kp))


def test_variable_length_arrays_stack_and_messages_are_kept(log_path):
    summary = lcmlog.read_log(log_path)["DUAV_SUMMARY"]
    assert summary.segment_rmse_mm.shape == (1, 2)
    np.testing.assert_array_equal(summary.segment_samples[0], [2, 1])
    assert list(summary.segment_kind[0]) == ["ramp", "hold"]
    assert summary.messages[0].rmse_mm == pytest.approx(11.268998, abs=0)
    assert summary.counter_value[0][0] == 77


def test_prefix_selects_one_run_and_strips_it(log_path):
    log = lcmlog.read_log(log_path, prefix="OTHER_RUN_")
    assert log.counts() == {"DUAV_STATE": 3}
    np.testing.assert_array_equal(log["DUAV_STATE"].tick, [10, 11, 12])


def test_missing_channel_names_the_ones_present(log_path):
    with pytest.raises(KeyError, match="DUAV_SUMMARY"):
        lcmlog.read_log(log_path)["DUAV_COMMAND"]


def test_command_line_overview_and_csv(log_path):
    # The console script the package installs beside this Python.
    script = pathlib.Path(sys.executable).parent / "duav-log"
    overview = subprocess.run([str(script), str(log_path)], check=True,
                              capture_output=True, text=True).stdout
    assert "DUAV_STATE" in overview and "state_t" in overview
    table = subprocess.run([str(script), str(log_path), "--csv", "DUAV_GAINS"],
                           check=True, capture_output=True, text=True).stdout.splitlines()
    header = table[0].split(",")
    assert header[:3] == ["utime", "tick", "controller"]
    assert "mu_k_3" in header
    assert len(table) == 1 + 3
    row = dict(zip(header, table[2].split(",")))
    assert float(row["k"]) == 13.65 and float(row["mu_k_3"]) == 0.5
    missing = subprocess.run([str(script), str(log_path.parent / "nothing.lcmlog")],
                             capture_output=True, text=True)
    assert missing.returncode == 2 and "nothing.lcmlog" in missing.stderr
    no_channel = subprocess.run([str(script), str(log_path), "--csv", "DUAV_NOPE"],
                                capture_output=True, text=True)
    assert no_channel.returncode == 2 and "no channel 'DUAV_NOPE'" in no_channel.stderr
