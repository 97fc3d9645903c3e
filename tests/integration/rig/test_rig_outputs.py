"""A rig run's record survives what follows it into the same output folder (issue 14, items 5,
8 and 9's --hw bullet): duav_run --hw against duav_emulator writes "process": "rig", and the next
run into that folder, a simulation or a --hw run whose device cannot be opened, moves the record
to previous/<run id>/ unchanged before writing its own."""
import json

from conftest import run_duav


def test_the_next_run_moves_a_rig_record_aside(duav_run, emulator, tmp_path):
    out = tmp_path / "hw"
    emu = emulator()
    # --dry-run: the whole loop against the device, telemetry every tick, never armed (2 s).
    flown = run_duav(duav_run, out, "--hw", emu.device, "--dry-run",
                     sets=["reference.type=waypoints", "reference.points=[[0, 0], [2, 20]]",
                           "run.duration_s=2"])
    emu.stop()
    assert flown.returncode == 0, flown.stderr
    record = {name: (out / name).read_bytes() for name in ("summary.json", "timeseries.csv",
                                                          "run.lcmlog")}
    summary = json.loads(record["summary.json"])
    assert summary["process"] == "rig" and summary["ticks"] == 200
    kept = out / "previous" / summary["run_id"]

    # The same config simulated into the same folder (docs/rig.md's quick start does this).
    sim = run_duav(duav_run, out, "--duration", "1")
    assert sim.returncode == 0, sim.stderr
    assert {name: (kept / name).read_bytes() for name in record} == record
    assert json.loads((out / "summary.json").read_text())["process"] == "simulation"

    # Back to the folder, now with a device that is not there: the simulation's record is
    # removed, the failure recorded, the rig record untouched.
    failed = run_duav(duav_run, out, "--hw", str(tmp_path / "no-such-tty"))
    assert failed.returncode == 1
    assert failed.summary["outcome"].startswith("error: cannot open")
    assert sorted(p.name for p in (out / "previous").iterdir()) == [summary["run_id"]]
    assert {name: (kept / name).read_bytes() for name in record} == record
