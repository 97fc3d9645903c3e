"""The column dictionary (duav/columns.csv, docs/telemetry.md "Column dictionary") against what
duav_run writes and what lcmtypes/*.lcm declare: every CSV column, in order, with a unit; its LCM
field exists, has the type the dictionary names, and says the same unit (by its name's suffix or
in its comment); and docs/telemetry.md holds the dictionary's table verbatim."""
from __future__ import annotations

import csv
import pathlib
import re
import subprocess
from typing import Dict, Tuple

import pytest

from duav import columns, lcmlog

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[3]
# A unit in a field name's suffix: the longest match wins (_mm_s2 before _mm_s before _mm).
SUFFIX_UNITS = [("_mm_s2", "mm/s^2"), ("_mm_s", "mm/s"), ("_mm", "mm"), ("_us", "us"),
                ("_s", "s")]
NUMERIC = {"int8_t", "int16_t", "int32_t", "int64_t", "float", "double", "boolean"}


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
def run_dir(duav_run, sim_config, tmp_path_factory):
    out = tmp_path_factory.mktemp("columns") / "run"
    r = subprocess.run([str(duav_run), "--config", str(sim_config), "--output", str(out),
                        "--duration", "1", "--quiet", "--set", "telemetry.publish=false"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return out


def test_the_dictionary_is_the_csv_header_in_order(run_dir):
    with open(run_dir / "timeseries.csv", newline="") as f:
        header = next(csv.reader(f))
    assert header == list(columns.COLUMNS)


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


def test_every_column_matches_its_lcm_field_and_unit():
    fields = lcm_fields()
    for col in columns.COLUMNS.values():
        assert (col.type, col.field) in fields, f"{col.name}: no {col.type}.{col.field}"
        lcm_type, comment = fields[(col.type, col.field)]
        if col.unit == "text":  # phase: the name of an enumeration value
            assert lcm_type == "int8_t" and "PHASE_" in comment, col.name
            continue
        assert lcm_type in NUMERIC, f"{col.name}: {col.type}.{col.field} is {lcm_type}"
        if suffix_unit(col.field):
            assert col.unit == suffix_unit(col.field), f"{col.name} vs {col.type}.{col.field}"
        elif lcm_type == "boolean":
            assert col.unit == "1", col.name
        else:
            for unit in col.units().values():
                word = "dimensionless" if unit == "1" else unit
                assert word in comment, (f"{col.type}.{col.field}: its comment in lcmtypes/ "
                                         f"should give the unit {word!r}: {comment!r}")


def test_the_columns_travel_on_the_channels_the_dictionary_names(run_dir):
    log = lcmlog.read_log(run_dir / "run.lcmlog")
    for col in columns.COLUMNS.values():
        assert log[col.channel].type_name == col.type, col.name
    # And lcmlog maps every numeric column (phase is state_t.mode by name).
    assert set(lcmlog.CSV_COLUMNS) == set(columns.COLUMNS) - {"phase"}


def test_docs_hold_the_dictionary_table():
    doc = (SOURCE_DIR / "docs" / "telemetry.md").read_text()
    assert columns.markdown() in doc, (
        "docs/telemetry.md's column dictionary differs from python/duav/columns.csv: paste the "
        "output of `.venv/bin/python -m duav.columns` into its \"Column dictionary\" section")
