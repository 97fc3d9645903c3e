"""The types jar in lcm-spy's class discovery: lcm.spy.LCMTypeDatabase finds every duav type by
its fingerprint, and decodes the events of a log to the values that were encoded."""
from __future__ import annotations

import collections
import math
import pathlib
import shutil
import subprocess

import lcm
import pytest

import duav
from duav import lcmlog

HERE = pathlib.Path(__file__).resolve().parent
TYPE_NAMES = ("state_t", "command_t", "gains_t", "status_t", "run_info_t", "summary_t",
              "controller_input_t", "controller_output_t")


def run_jar_check(lcm_jar, types_jar, log_path):
    java = shutil.which("java")
    if java is None:
        pytest.fail("no java on PATH, but the types jar was built: install a JRE to run lcm-spy")
    done = subprocess.run([java, "-cp", f"{lcm_jar}:{types_jar}", HERE / "JarCheck.java",
                           log_path], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    types, events = {}, []
    for line in done.stdout.splitlines():
        words = line.split(" ")
        if words[0] == "TYPE":
            types[words[1]] = words[2]
        elif words[0] == "EVENT":
            fields = dict(w.split("=", 1) for w in words[3:])
            events.append((words[1], words[2], fields))
    return types, events


def test_every_type_is_discovered_with_its_fingerprint(lcm_jar, types_jar, tmp_path):
    path = tmp_path / "empty.lcmlog"
    lcm.EventLog(str(path), "w", overwrite=True).close()
    types, events = run_jar_check(lcm_jar, types_jar, path)
    assert events == []
    # The Java classes carry the same fingerprints as the Python ones (both from lcm-gen's hash
    # of the .lcm definitions).
    assert types == {f"duav.{name}": getattr(duav, name)._get_packed_fingerprint().hex()
                     for name in TYPE_NAMES}


def test_spy_decodes_a_python_encoded_message_of_every_type(lcm_jar, types_jar, tmp_path):
    state = duav.state_t()
    state.utime, state.tick, state.t_s, state.z_d_mm, state.error_mm = 1234000, 1234, 1.234, 12.34, -0.5
    state.z_mm = math.nan
    command = duav.command_t()
    command.utime, command.tau_esc_us, command.saturated = 1234000, 2000.0, True
    gains = duav.gains_t()
    gains.utime, gains.controller, gains.mu_k = 1234000, "fsmfc", [0.25, 0.75, 0.0]
    status = duav.status_t()
    status.utime, status.phase, status.phase_name = 5, duav.status_t.PHASE_LANDING, "landing"
    info = duav.run_info_t()
    info.run_id, info.seed, info.config_yaml = "r-1", -16, "a: 1\nb: 2\n"
    summary = duav.summary_t()
    summary.rmse_mm, summary.num_segments, summary.segment_kind = 12.72049, 1, ["ramp"]
    for name in ("segment_start_s", "segment_end_s", "segment_duration_s", "segment_rmse_mm",
                 "segment_mae_mm", "segment_max_abs_error_mm", "segment_iae_mm_s",
                 "segment_itae_mm_s2", "segment_control_effort_us2_s",
                 "segment_mean_abs_tau_u_us", "segment_chattering_us",
                 "segment_time_saturated_s"):
        setattr(summary, name, [30.0])
    summary.segment_samples = [30000]
    control = duav.controller_input_t()  # controller.type: external (docs/offboard.md)
    control.tick, control.z_d_mm = 7, 12.5
    reply = duav.controller_output_t()
    reply.tick, reply.tau_u_us, reply.mu_k = 7, -3.5, [math.nan] * 3
    path = tmp_path / "types.lcmlog"
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for channel, msg in (("DUAV_STATE", state), ("DUAV_COMMAND", command), ("DUAV_GAINS", gains),
                         ("DUAV_STATUS", status), ("DUAV_RUN_INFO", info),
                         ("DUAV_SUMMARY", summary), ("DUAV_CONTROL", control),
                         ("DUAV_CONTROL_REPLY", reply)):
        log.write_event(0, channel, msg.encode())
    log.close()

    _, events = run_jar_check(lcm_jar, types_jar, path)
    by_channel = {channel: (cls, fields) for channel, cls, fields in events}
    assert {c: cls for c, (cls, _) in by_channel.items()} == {
        "DUAV_STATE": "duav.state_t", "DUAV_COMMAND": "duav.command_t",
        "DUAV_GAINS": "duav.gains_t", "DUAV_STATUS": "duav.status_t",
        "DUAV_RUN_INFO": "duav.run_info_t", "DUAV_SUMMARY": "duav.summary_t",
        "DUAV_CONTROL": "duav.controller_input_t", "DUAV_CONTROL_REPLY": "duav.controller_output_t"}
    s = by_channel["DUAV_STATE"][1]
    assert (s["utime"], s["tick"], s["t_s"], s["z_d_mm"], s["error_mm"], s["z_mm"]) == (
        "1234000", "1234", "1.234", "12.34", "-0.5", "NaN")
    assert by_channel["DUAV_COMMAND"][1]["saturated"] == "true"
    assert by_channel["DUAV_GAINS"][1]["mu_k"] == "[0.25,0.75,0.0]"
    assert by_channel["DUAV_STATUS"][1]["phase"] == "3"
    assert by_channel["DUAV_RUN_INFO"][1]["seed"] == "-16"
    assert by_channel["DUAV_RUN_INFO"][1]["config_yaml"] == "a:\\s1\\nb:\\s2\\n"
    assert by_channel["DUAV_SUMMARY"][1]["rmse_mm"] == "12.72049"
    assert by_channel["DUAV_SUMMARY"][1]["segment_kind"] == "[ramp]"
    assert by_channel["DUAV_CONTROL"][1]["z_d_mm"] == "12.5"
    assert by_channel["DUAV_CONTROL_REPLY"][1]["tau_u_us"] == "-3.5"


def test_spy_decodes_every_event_duav_run_writes(lcm_jar, types_jar, duav_run, sim_config,
                                                 tmp_path):
    out = tmp_path / "run"
    # publish: false, so this needs no bus: only run.lcmlog, as duav_run wrote it (C++ encoder).
    subprocess.run([duav_run, "--config", sim_config, "--output", out, "--duration", "0.5",
                    "--quiet", "--set", "telemetry.publish=false",
                    "--set", "telemetry.rate_hz=0"], check=True, timeout=120)
    _, events = run_jar_check(lcm_jar, types_jar, out / "run.lcmlog")
    counts = collections.Counter((channel, cls) for channel, cls, _ in events)
    expected = lcmlog.read_log(out / "run.lcmlog")
    assert counts == collections.Counter(
        {(c, "duav." + data.type_name): len(data) for c, data in expected.channels.items()})
    java_utime = [int(f["utime"]) for c, _, f in events if c == "DUAV_STATE"]
    assert java_utime == list(expected["DUAV_STATE"].utime)
