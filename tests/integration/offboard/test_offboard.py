"""controller.type: external through real processes (docs/offboard.md): the Python PID of
examples/offboard_pid.py in lockstep against the built-in PID, parallel runs on private buses,
--compare and --sweep, misbehaving controllers in simulation, and a controller killed mid-flight
on the rig (duav_emulator)."""
from __future__ import annotations

import csv
import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

from conftest import BUS_URL, CONFIGS, EXAMPLES, HERE

PID_EXAMPLE = [sys.executable, str(EXAMPLES / "offboard_pid.py")]


def command_set(argv) -> str:
    return "controller.external.command=[" + ", ".join(str(a) for a in argv) + "]"


def run(ns, duav_run, out, *args, config=CONFIGS / "sim_offboard_pid.yaml",
        sets=(), timeout=300, popen=False):
    cmd = ns.cmd([duav_run, "--config", config, "--output", out, "--quiet",
                  "--set", "telemetry.publish=false", *[a for s in sets for a in ("--set", s)],
                  *args])
    env = dict(os.environ)
    if popen:
        return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)


def summary(out: pathlib.Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def rows(out: pathlib.Path):
    with open(out / "timeseries.csv") as f:
        return list(csv.DictReader(f))


def statuses(out: pathlib.Path):
    """The run's status_t messages (DUAV_STATUS) from run.lcmlog, as duav.lcmlog reads them."""
    from duav import lcmlog
    return lcmlog.read_log(out / "run.lcmlog")["DUAV_STATUS"]


def test_python_pid_reproduces_the_builtin_pid(ns, duav_run, tmp_path):
    # configs/sim_pid.yaml for its first 40 s (both ramps' corners and the hold); the whole 280 s
    # is the benchmark of docs/performance.md, with the same result.
    builtin = run(ns, duav_run, tmp_path / "builtin", "--duration", "40",
                  config=CONFIGS / "sim_pid.yaml")
    assert builtin.returncode == 0, builtin.stderr
    external = run(ns, duav_run, tmp_path / "external", "--duration", "40",
                   sets=[command_set(PID_EXAMPLE)])
    assert external.returncode == 0, external.stderr
    a, b = summary(tmp_path / "builtin"), summary(tmp_path / "external")
    assert b["controller"] == "external" and b["outcome"] == "completed"
    assert b["ticks"] == a["ticks"] == 40000
    assert a["metrics"]["rmse_mm"] > 1.0
    assert math.isclose(b["metrics"]["rmse_mm"], a["metrics"]["rmse_mm"], rel_tol=1e-9, abs_tol=0)
    for key in ("external_missed_ticks", "external_late_replies", "external_rejected_replies"):
        assert b["counters"][key] == 0
    # The example's telemetry reaches the CSV as the built-in PID's does.
    ra, rb = rows(tmp_path / "builtin"), rows(tmp_path / "external")
    assert [r["integral"] for r in rb] == [r["integral"] for r in ra]
    assert rb[0]["kp"] == ra[0]["kp"]


def test_parallel_runs_use_private_buses(ns, duav_run, tmp_path):
    # Two runs at once in one namespace, each with its own noise seed: each flies exactly its own
    # built-in twin, so that no reply of one reached the other.
    sets = lambda seed: ["noise.std_mm=0.5", f"run.seed={seed}"]
    procs = [run(ns, duav_run, tmp_path / f"ext{seed}", "--duration", "5",
                 sets=sets(seed) + [command_set(PID_EXAMPLE)], popen=True) for seed in (1, 2)]
    for p in procs:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    for seed in (1, 2):
        twin = run(ns, duav_run, tmp_path / f"pid{seed}", "--duration", "5",
                   config=CONFIGS / "sim_pid.yaml", sets=sets(seed))
        assert twin.returncode == 0, twin.stderr
        assert (summary(tmp_path / f"ext{seed}")["metrics"]["rmse_mm"]
                == summary(tmp_path / f"pid{seed}")["metrics"]["rmse_mm"])
    assert (summary(tmp_path / "ext1")["metrics"]["rmse_mm"]
            != summary(tmp_path / "ext2")["metrics"]["rmse_mm"])


def test_compare_and_sweep_run_external_controllers(ns, duav_run, tmp_path):
    env = dict(os.environ)
    out = tmp_path / "compare"
    r = subprocess.run(ns.cmd([duav_run, "--compare", CONFIGS / "sim_pid.yaml",
                               CONFIGS / "sim_offboard_pid.yaml", "--no-plots", "--quiet",
                               "--duration", "3", "--output", out, "--set", "telemetry.publish=false",
                               "--set", command_set(PID_EXAMPLE)]),
                       env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    by_controller = {summary(d)["controller"]: summary(d) for d in out.iterdir()
                     if (d / "summary.json").exists()}
    assert by_controller["external"]["metrics"]["rmse_mm"] == by_controller["pid"]["metrics"]["rmse_mm"]

    # An in-memory sweep on two threads: every run starts its own controller on its own bus.
    spec = tmp_path / "sweep.yaml"
    spec.write_text(
        "name: offboard\n"
        f"configs: [{CONFIGS / 'sim_pid.yaml'}, {CONFIGS / 'sim_offboard_pid.yaml'}]\n"
        "set:\n  - integrator.method=rk4\n  - noise.std_mm=0.5\n"
        f"  - \"{command_set(PID_EXAMPLE)}\"\n"
        "mode: grid\nseeds: [1, 2]\nparameters: []\n")
    r = subprocess.run(ns.cmd([duav_run, "--sweep", spec, "--threads", "2", "--duration", "2",
                               "--quiet", "--output", tmp_path / "sweep"]),
                       env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    runs = json.loads((tmp_path / "sweep" / "runs.json").read_text())
    runs = runs["runs"] if isinstance(runs, dict) else runs
    rmse = {(x["controller"], x["seed"]): x["metrics"]["rmse_mm"] for x in runs}
    assert len(rmse) == 4
    for seed in (1, 2):
        assert rmse[("external", seed)] == rmse[("pid", seed)]


def test_bad_replies_are_counted_and_never_applied(ns, duav_run, tmp_path):
    out = tmp_path / "bad"
    r = run(ns, duav_run, out, "--duration", "1",
            sets=[command_set([sys.executable, HERE / "misbehaving_controller.py", "bad"]),
                  "output.csv_decimation=1"])
    assert r.returncode == 0, r.stderr
    c = summary(out)["counters"]
    # Tick 100 (a reply for tick 105), 200 (a status_t), 300 (NaN), 400 (1e7), 500 (inf).
    assert c["external_rejected_replies"] == 5
    assert c["external_missed_ticks"] == 3  # 300, 400, 500: answered, rejected, held
    assert c["external_late_replies"] == 0
    # status_t carries the same counts at each phase change: none when the run starts, the
    # summary's when it ends.
    st = statuses(out)
    assert list(st.phase_name) == ["running", "done"]
    assert list(st.external_rejected_replies) == [0, 5]
    assert list(st.external_missed_ticks) == [0, 3]
    assert list(st.external_late_replies) == [0, 0]
    for tick in (100, 200, 300, 400, 500):
        assert f"tick {tick}: rejected" in r.stderr
    ts = rows(out)
    for k, row in enumerate(ts):
        requested = float(row["tau_u_requested_us"])
        assert math.isfinite(requested) and abs(requested) < 1000
        if k in (300, 400, 500):  # held: the command applied on the tick before
            assert row["tau_u_requested_us"] == ts[k - 1]["tau_u_applied_us"]
        else:
            assert requested == -2.0 * (float(row["z_measured_mm"]) - float(row["z_cmd_mm"]))


@pytest.mark.parametrize("mode, message", [
    ("silent", "no reply for tick 500"),
    ("exit", "exited with status 3"),
])
def test_a_controller_that_stops_answering_ends_a_lockstep_run(ns, duav_run, tmp_path,
                                                               mode, message):
    out = tmp_path / mode
    t0 = time.monotonic()
    r = run(ns, duav_run, out, "--duration", "2",
            sets=[command_set([sys.executable, HERE / "misbehaving_controller.py", mode, "500"]),
                  "controller.external.timeout_s=2"])
    took = time.monotonic() - t0
    assert r.returncode == 1, r.stderr
    assert message in r.stderr
    s = summary(out)
    assert s["outcome"].startswith("error: external controller") and message in s["outcome"]
    assert s["ticks"] == 500  # the outputs up to that tick are kept
    assert float(rows(out)[-1]["t_s"]) == pytest.approx(0.49)
    if mode == "exit":
        assert took < 2.0  # at once, not after timeout_s


@pytest.mark.parametrize("device_kind", ["emulator", "hil"])
def test_rig_holds_then_lands_when_the_controller_dies(ns, duav_run, device_kind,
                                                       tmp_path):
    """The Python PID flies duav_emulator, or the real firmware in simavr (duav_hil), in deadline
    timing, attached by hand on the namespace's bus; killed mid-flight, its last command is held
    for hold_ticks ticks, then the failsafe landing brings the vehicle down and disarms it: exit
    1, outcome "aborted: external controller: ...", the misses counted."""
    import rigtest
    from conftest import device

    board = device(device_kind, tmp_path)
    env = dict(os.environ, DUAV_CONTROLLER_LCM_URL=BUS_URL,
               DUAV_CONTROLLER_CHANNEL="DUAV_CONTROL")
    # At the rig's real-time priority, as docs/offboard.md asks of a controller started by hand.
    chrt = ["chrt", "-f", str(rigtest.RT_PRIORITY)] if rigtest.RT_PRIORITY > 0 else []
    controller = subprocess.Popen(ns.cmd(chrt + PID_EXAMPLE), env=env)
    out = tmp_path / "hw"
    try:
        sets = board.base_sets + rigtest.BRIEF + [
            "controller.type=external", f"controller.external.lcm_url={BUS_URL}",
            "output.csv_decimation=1"]
        proc = subprocess.Popen(
            ns.cmd([duav_run, "--config", CONFIGS / "hw_pid.yaml", "--output", out, "--quiet",
                    "--hw", board.device, *rigtest.set_args(sets)]),
            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(5.0)  # armed after 0.6 s, then climbing toward 60 mm
        controller.send_signal(signal.SIGKILL)
        controller.wait()
        _, stderr = proc.communicate(timeout=60)
        final_pwm_us = board.stop()
    finally:
        rigtest.kill_leftovers([controller, board.proc])

    assert proc.returncode == 1, stderr
    s = summary(out)
    assert s["outcome"].startswith("aborted: external controller: no valid reply for 11 "
                                   "consecutive ticks"), s["outcome"]
    c = s["counters"]
    assert c["external_missed_ticks"] >= 11 and c["external_rejected_replies"] == 0
    # The failsafe's status_t already carries the misses that caused it: the descent no longer
    # asks the controller, so they are the summary's.
    st = statuses(out)
    failsafe = list(st.phase_name).index("failsafe")
    for name in ("external_missed_ticks", "external_late_replies", "external_rejected_replies"):
        assert st[name][failsafe] == c[name], name
        assert st[name][-1] == c[name], name
    ts = rows(out)
    running = [r for r in ts if r["phase"] == "running"]
    landing = [r for r in ts if r["phase"] == "landing"]
    assert float(running[-1]["t_s"]) > 3.0 and landing
    # The 11 missed ticks held the command applied before them, which the vehicle flew on: the
    # last 10 running ticks, and the 11th, which aborted and which the descent records as its
    # first landing tick (its command never sent, docs/rig.md).
    held = running[-10:] + landing[:1]
    for before, row in zip(running[-11:], held):
        assert row["tau_u_requested_us"] == before["tau_u_applied_us"]
    assert float(held[0]["z_measured_mm"]) > 5.0  # in the air when the controller died
    # Then the descent (docs/rig.md, "Landing"): never above hover thrust while not braking a
    # fast sink, a touchdown detected, the ESC minimum, and the device disarmed.
    pwm = [float(r["tau_esc_us"]) for r in landing]
    assert pwm[-1] == pytest.approx(1000.0)
    assert c["landing_touchdown"] == 1 and c["rig_disarmed"] == 1
    assert final_pwm_us == pytest.approx(1000.0, abs=0.5)
