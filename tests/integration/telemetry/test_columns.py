"""The telemetry field table (duav/columns.csv, docs/telemetry.md "Telemetry fields") against
everything that names the fields: the header duav_run writes, lcmtypes/*.lcm (every field of the
three tick messages is in the table or is one of their own), the Python names of duav.lcmlog and
duav.plot (read from a run's run.lcmlog and its timeseries.csv: the same names and the same
values), files written before the names were unified, and the table in the docs."""
from __future__ import annotations

import csv
import io
import pathlib
import re
import subprocess
from typing import Dict, Tuple

import numpy as np
import pytest

from duav import columns, lcmlog
from duav.plot import runs
from duav.plot.columns import parse_columns

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[3]
# A timeseries.csv and run.lcmlog of 20 ticks (configs/sim_fsmfc.yaml, csv_decimation 1,
# rate_hz 0) written by duav_run before the column names were unified (z_meas_mm, e_mm,
# tau_u_us, ...).
FORMAT_V0 = pathlib.Path(__file__).resolve().parent / "format_v0"
# A unit in a field name's suffix: the longest match wins (_mm_s2 before _mm_s before _mm).
SUFFIX_UNITS = [("_mm_s2", "mm/s^2"), ("_mm_s", "mm/s"), ("_mm", "mm"), ("_us", "us"),
                ("_s", "s")]
# The fields of the tick messages that are not telemetry fields: set by lcm_sinks.cpp itself (the
# header of every message, the enumerations that are not CSV columns, the controller's name from
# the run info). A field added to state_t, command_t or gains_t belongs in the table or here.
MESSAGE_ONLY = {"state_t": {"utime", "tick", "sample_status"},
                "command_t": {"utime", "tick", "status"},
                "gains_t": {"utime", "tick", "controller"}}


def suffix_unit(name: str) -> str:
    return next((unit for suffix, unit in SUFFIX_UNITS if name.endswith(suffix)), "")


def lcm_fields() -> Dict[Tuple[str, str], Tuple[str, str]]:
    """(struct, field) -> (LCM type, the comment above it) from lcmtypes/*.lcm."""
    fields = {}
    for path in sorted((SOURCE_DIR / "lcmtypes").glob("*.lcm")):
        struct, comment = "", []
        for line in path.read_text().splitlines():
            line = line.strip()
            if line.startswith("//"):
                comment.append(line[2:].strip())
                continue
            m = re.match(r"struct\s+(\w+)", line)
            if m:
                struct, comment = m.group(1), []
                continue
            m = re.match(r"(\w+)\s+(\w+)\s*(\[[^\]]*\])?\s*;", line)
            if m and struct:
                fields[(struct, m.group(2))] = (m.group(1), " ".join(comment))
            comment = []
    return fields


@pytest.fixture(scope="module")
def run_dirs(duav_run, tmp_path_factory):
    """A PID and an F-SMFC run, every tick in both files so that they hold the same rows. Their
    settings make every column differ from every other in one of them
    (test_every_column_is_told_apart): sensing noise large enough that the measured z is not the
    true z and |e| reaches every membership set, a prefilter (z_cmd is not z_d), a sine reference
    (z_d'' is not 0), a rate limit that acts, and delta_2's sets moved off k_2's."""
    settings = ["telemetry.publish=false", "output.csv_decimation=1", "telemetry.rate_hz=0",
                "noise.std_mm=8", "plant.lag.placement=reference", "reference.type=sine",
                "reference.offset_mm=0", "reference.amplitude_mm=20",
                "reference.frequency_rad_s=10", "actuator.max_rate_us_per_s=20000",
                "controller.fsmfc.delta2_membership=[[0, 3, 10], [4, 10, 16], [12, 22, 50]]"]
    dirs = []
    for controller in ("pid", "fsmfc"):
        out = tmp_path_factory.mktemp("columns") / controller
        r = subprocess.run([str(duav_run), "--config",
                            str(SOURCE_DIR / "configs" / f"sim_{controller}.yaml"),
                            "--output", str(out), "--duration", "0.2", "--quiet",
                            *[arg for s in settings for arg in ("--set", s)]],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        dirs.append(out)
    return dirs


@pytest.fixture(scope="module")
def run_dir(run_dirs):
    return run_dirs[-1]


def test_the_table_is_the_csv_header_in_order(run_dir):
    with open(run_dir / "timeseries.csv", newline="") as f:
        header = next(csv.reader(f))
    assert header == list(columns.COLUMNS)


def test_one_naming_scheme():
    # A column is named as its LCM field, but where the wire format names it otherwise (phase,
    # sent as state_t.mode) or it is an element of an array field (mu_k_1 is mu_k[0]).
    for c in columns.COLUMNS.values():
        if c.index is not None:
            assert c.name == f"{c.field}_{c.index + 1}", c.name
        elif c.type != "phase":
            assert c.name == c.field, f"{c.name} travels as {c.message}.{c.field}"
    assert [c.name for c in columns.COLUMNS.values() if c.type == "phase"] == ["phase"]


def test_every_column_has_a_unit_or_is_dimensionless():
    allowed = re.compile(r"^(1|text|s|mm|mm/s|mm/s\^2|us|us/mm|us/\(mm s\)|us s/mm|mm s|1/s|"
                         r"1/s\^2)$")
    for col in columns.COLUMNS.values():
        units = col.units()
        assert units, col.name
        for controller, unit in units.items():
            assert allowed.match(unit), f"{col.name}: unit {unit!r}"
            assert controller in ("", "pid", "smc", "fsmfc"), col.name
        # A column named with a unit suffix carries that unit.
        if suffix_unit(col.name):
            assert col.unit == suffix_unit(col.name), col.name
        assert (col.unit == "text") == (col.type == "phase"), col.name


def test_every_column_matches_its_lcm_field_type_and_unit():
    fields = lcm_fields()
    for col in columns.COLUMNS.values():
        assert (col.message, col.field) in fields, f"{col.name}: no {col.message}.{col.field}"
        lcm_type, comment = fields[(col.message, col.field)]
        assert lcm_type == columns.LCM_TYPES[col.type], (
            f"{col.name} is {col.type} in the table, {col.message}.{col.field} is {lcm_type}")
        if col.type == "phase":  # the name of an enumeration value
            assert "PHASE_" in comment, col.name
        elif suffix_unit(col.field):
            assert col.unit == suffix_unit(col.field), f"{col.name} vs {col.message}.{col.field}"
        elif col.type == "double":
            for unit in col.units().values():
                word = "dimensionless" if unit == "1" else unit
                assert word in comment, (f"{col.message}.{col.field}: its comment in lcmtypes/ "
                                         f"should give the unit {word!r}: {comment!r}")


def test_every_field_of_the_tick_messages_is_in_the_table():
    in_table = {(c.message, c.field) for c in columns.COLUMNS.values()}
    for (struct, field) in lcm_fields():
        if struct in MESSAGE_ONLY:
            assert (struct, field) in in_table or field in MESSAGE_ONLY[struct], (
                f"{struct}.{field} is in lcmtypes/ but not in the telemetry field table "
                "(python/duav/columns.csv)")


def test_log_and_csv_give_the_same_names_and_values(run_dirs):
    for run_dir in run_dirs:
        from_log = runs.load_run(run_dir, prefer="lcmlog")
        from_csv = runs.load_run(run_dir, prefer="csv")
        assert from_log.source.name == "run.lcmlog" and from_csv.source.name == "timeseries.csv"
        assert list(from_csv.data) == list(columns.COLUMNS)
        assert set(from_log.data) == set(columns.COLUMNS)
        assert len(from_csv["t_s"]) == 200
        for name in columns.COLUMNS:
            a, b = from_log[name], from_csv[name]
            if name == "phase":
                assert list(a) == list(b)
            else:  # the CSV's shortest round-trip text gives the same doubles back
                np.testing.assert_array_equal(np.asarray(a, dtype=float), b, err_msg=name)
    assert set(lcmlog.CSV_COLUMNS) == set(columns.COLUMNS) - {"phase"}


def test_every_column_is_told_apart(run_dirs):
    # What makes the comparison above able to fail: two columns whose sources were swapped, in
    # the CSV writer or in the LCM mapping, would differ between the files in at least one run.
    data = [runs.load_run(d, prefer="csv").data for d in run_dirs]
    names = [n for n in columns.COLUMNS if n != "phase"]
    alike = [(a, b) for i, a in enumerate(names) for b in names[i + 1:]
             if all(np.array_equal(d[a], d[b], equal_nan=True) for d in data)]
    assert alike == []


def test_duav_log_csv_uses_the_table_names(run_dir):
    log = lcmlog.read_log(run_dir / "run.lcmlog")
    for message, channel in columns.CHANNELS.items():
        assert log[channel].type_name == message
        out = io.StringIO()
        lcmlog._write_csv(log[channel], out)
        header = out.getvalue().splitlines()[0].split(",")
        wanted = [c.name for c in columns.COLUMNS.values()
                  if c.message == message and c.type != "phase"]
        assert set(wanted) <= set(header), set(wanted) - set(header)


def test_files_of_the_former_format_read_under_the_current_names():
    from_csv = runs.load_run(FORMAT_V0 / "timeseries.csv")
    from_log = runs.load_run(FORMAT_V0 / "run.lcmlog")
    assert list(from_csv.data) == list(columns.COLUMNS)
    assert set(from_log.data) == set(columns.COLUMNS)
    assert len(from_csv["t_s"]) == 20
    for name in columns.COLUMNS:
        if name != "phase":
            np.testing.assert_array_equal(np.asarray(from_log[name], dtype=float),
                                          from_csv[name], err_msg=name)
    # Every former name is in that file's header, and was renamed on reading.
    with open(FORMAT_V0 / "timeseries.csv", newline="") as f:
        header = next(csv.reader(f))
    assert set(columns.RENAMED) <= set(header)
    assert sorted(columns.RENAMED) == ["e_ctrl_mm", "e_mm", "tau_u_req_us", "tau_u_us",
                                       "z_meas_mm", "zdot_est_mm_s"]


def test_duav_plot_names_a_former_column_by_its_current_name():
    assert parse_columns("z_mm,tau_u_applied_us") == ["z_mm", "tau_u_applied_us"]
    with pytest.raises(ValueError, match="'tau_u_us' is now called 'tau_u_applied_us'"):
        parse_columns("z_mm,tau_u_us")


def test_docs_hold_the_table():
    doc = (SOURCE_DIR / "docs" / "telemetry.md").read_text()
    assert columns.markdown() in doc, (
        "docs/telemetry.md's telemetry field table differs from python/duav/columns.csv: paste "
        "the output of `.venv/bin/python -m duav.columns` into its \"Telemetry fields\" section")


def test_a_malformed_table_is_refused_with_its_line(tmp_path):
    text = columns.TABLE.read_text().replace(",double,meas.z_mm,", ",float,meas.z_mm,")
    bad = tmp_path / "columns.csv"
    bad.write_text(text)
    line = next(i for i, row in enumerate(text.splitlines(), 1) if ",float," in row)
    with pytest.raises(ValueError, match=rf"columns.csv:{line}: type 'float'"):
        columns.load(bad)
