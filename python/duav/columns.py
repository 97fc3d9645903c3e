"""The telemetry field table (duav/columns.csv): one row per column of a run's timeseries.csv, in
the CSV's order, with its unit, its type, the TickRecord member it is read from and the LCM
message field that carries the same value. It is the one list of telemetry fields:

- the C++ CSV writer and LCM sinks iterate DUAV_TELEMETRY_FIELDS, generated from it when CMake
  configures (`python columns.py --cpp OUT`, cmake/telemetry_fields.cmake);
- duav.lcmlog and duav.plot name the log's fields with it, duav-plot labels its axes with it;
- docs/telemetry.md holds its Markdown table (`python -m duav.columns`; the test telemetry.columns
  compares them, and the table against a real run's CSV header, run.lcmlog and lcmtypes/*.lcm).

The columns of the table:
  name         the CSV column, and the name duav.lcmlog and duav-plot use; equal to the LCM field
               except where the wire format keeps another (phase is state_t.mode) or an array
               element is flattened (mu_k_1 is gains_t.mu_k[0])
  unit         as in the names' suffixes (mm, mm/s, mm/s^2, us, s); `1` marks a dimensionless
               number (membership degrees, 0/1 flags), `text` a name. A unit that depends on the
               controller is listed per controller: `smc:1/s fsmfc:1/s^2`
  type         double, boolean (0/1 in the CSV), or phase (RunPhase: its name in the CSV, status_t.
               PHASE_* as int8_t in LCM)
  record       the duav::TickRecord member the value comes from (C++, e.g. meas.z_mm)
  message      the LCM type that carries it: state_t, command_t or gains_t
  field        that type's field, with an index for a fixed-size array (mu_k[0])
  formerly     the column's name in timeseries.csv files written before the names were unified
               (read_csv in duav.plot.runs still reads those)
  description  what the value is

Adding a field: one row here, plus the code that computes the value (and, when it is new to the
LCM messages, its field in lcmtypes/*.lcm).

    python -m duav.columns              the table as the Markdown of docs/telemetry.md
    python columns.py --cpp OUT         the C++ X-macro (needs only this file and the table)
"""

from __future__ import annotations

import argparse
import csv
import pathlib
import re
import sys
from dataclasses import dataclass
from typing import Dict, List, Optional

TABLE = pathlib.Path(__file__).with_name("columns.csv")

# The LCM type each tick message is published as, and its channel (include/duav/lcm_sinks.hpp).
CHANNELS = {"state_t": "DUAV_STATE", "command_t": "DUAV_COMMAND", "gains_t": "DUAV_GAINS"}
# A table type -> the C++ type of its TickRecord member, and the LCM type of its message field.
CPP_TYPES = {"double": "double", "boolean": "bool", "phase": "RunPhase"}
LCM_TYPES = {"double": "double", "boolean": "boolean", "phase": "int8_t"}

_HEADER = ["name", "unit", "type", "record", "message", "field", "formerly", "description"]
_IDENTIFIER = r"[a-z_][a-z0-9_]*"
_RECORD = re.compile(rf"^{_IDENTIFIER}(\.{_IDENTIFIER})*(\[[0-9]+\])?$")
_FIELD = re.compile(rf"^({_IDENTIFIER})(?:\[([0-9]+)\])?$")


@dataclass(frozen=True)
class Column:
    name: str
    unit: str  # see the module docstring
    type: str  # double, boolean or phase
    record: str  # TickRecord member, C++
    message: str  # LCM type, e.g. state_t
    field: str  # field of that type, without the index
    index: Optional[int]  # element of a fixed-size array field, else None
    formerly: str  # the name in older timeseries.csv files, or ""
    description: str

    @property
    def channel(self) -> str:
        """The LCM channel the value travels on, e.g. DUAV_STATE."""
        return CHANNELS[self.message]

    @property
    def lcm_field(self) -> str:
        """The field as C++ and the docs write it: `mu_k[0]`, `z_mm`."""
        return self.field + (f"[{self.index}]" if self.index is not None else "")

    def units(self) -> Dict[str, str]:
        """{"": unit} for one unit, else {controller: unit}."""
        if ":" not in self.unit:
            return {"": self.unit}
        return dict(part.split(":", 1) for part in self.unit.split())

    def unit_for(self, controller: str = "") -> str:
        """The unit for runs of this controller; where the unit depends on the controller and this
        one is not listed (k of a PID run, NaN throughout), every controller's unit."""
        units = self.units()
        return units.get("", units.get(controller) or self.unit_text())

    def unit_text(self) -> str:
        """The unit as the docs write it: `dimensionless`, `mm/s`, `SMC: 1/s, F-SMFC: 1/s^2`."""
        names = {"smc": "SMC", "fsmfc": "F-SMFC", "pid": "PID"}
        units = self.units()
        if "" in units:
            return {"1": "dimensionless"}.get(self.unit, self.unit)
        return ", ".join(f"{names.get(k, k)}: {v}" for k, v in units.items())


def load(path: pathlib.Path = TABLE) -> Dict[str, Column]:
    """The table, checked: a malformed row raises ValueError naming the file, line and column."""
    out: Dict[str, Column] = {}
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames != _HEADER:
            raise ValueError(f"{path}:1: the header must be {','.join(_HEADER)}")
        for row in reader:
            where = f"{path}:{reader.line_num}"

            def check(ok: bool, key: str, what: str) -> None:
                if not ok:
                    raise ValueError(f"{where}: {key} {row.get(key)!r}: {what}")

            name = row["name"]
            check(re.fullmatch(_IDENTIFIER, name or "") is not None, "name", "not an identifier")
            check(name not in out, "name", "named twice")
            check(row["type"] in CPP_TYPES, "type", f"one of {', '.join(CPP_TYPES)}")
            check(_RECORD.match(row["record"] or "") is not None, "record",
                  "not a TickRecord member such as meas.z_mm or gains.mu_k[0]")
            check(row["message"] in CHANNELS, "message", f"one of {', '.join(CHANNELS)}")
            field = _FIELD.match(row["field"] or "")
            check(field is not None, "field", "not an LCM field such as z_mm or mu_k[0]")
            formerly = row["formerly"] or ""
            check(formerly == "" or re.fullmatch(_IDENTIFIER, formerly) is not None, "formerly",
                  "not an identifier")
            check(bool(row["unit"]) and bool(row["description"]), "unit",
                  "every column has a unit and a description")
            index = field.group(2)
            out[name] = Column(name, row["unit"], row["type"], row["record"], row["message"],
                               field.group(1), int(index) if index else None, formerly,
                               row["description"])
    formerly = [c.formerly for c in out.values() if c.formerly]
    clashes = sorted(set(formerly) & set(out) | {n for n in formerly if formerly.count(n) > 1})
    if clashes:
        raise ValueError(f"{path}: former names that name another column: {', '.join(clashes)}")
    return out


COLUMNS: Dict[str, Column] = load()
# Former column name -> its name now (timeseries.csv files written before the names were unified).
RENAMED: Dict[str, str] = {c.formerly: c.name for c in COLUMNS.values() if c.formerly}


def markdown() -> str:
    """The table as the Markdown docs/telemetry.md holds (a test compares them)."""
    lines = ["| column | unit | type | from TickRecord | LCM channel.field | meaning |",
             "| --- | --- | --- | --- | --- | --- |"]
    for c in COLUMNS.values():
        meaning = c.description + (f" (formerly `{c.formerly}`)" if c.formerly else "")
        lines.append(f"| `{c.name}` | {c.unit_text()} | {c.type} | `{c.record}` | "
                     f"`{c.channel}.{c.lcm_field}` | {meaning} |")
    return "\n".join(lines) + "\n"


def cpp() -> str:
    """The table as the C++ X-macro the CSV writer and the LCM sinks expand."""
    lines = [
        "// Generated from python/duav/columns.csv by python/duav/columns.py when CMake configures:",
        "// edit the table, not this file. One X(name, cpp_type, record, message, field) per",
        "// timeseries.csv column, in its order: the value is TickRecord::record, of type cpp_type;",
        "// it travels in the LCM message `message` as its member `field`.",
        "#pragma once",
        "#define DUAV_TELEMETRY_FIELDS(X) \\",
    ]
    rows = [f"  X({c.name}, {CPP_TYPES[c.type]}, {c.record}, {c.message}, {c.lcm_field})"
            for c in COLUMNS.values()]
    lines.append(" \\\n".join(rows))
    return "\n".join(lines) + "\n"


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="duav.columns", description=__doc__.split("\n\n")[0])
    parser.add_argument("--cpp", metavar="OUT", type=pathlib.Path,
                        help="write the C++ X-macro to OUT (left alone when it is unchanged)")
    args = parser.parse_args(argv)
    if args.cpp is None:
        sys.stdout.write(markdown())
        return 0
    text = cpp()
    # Unchanged text keeps the file's time stamp, so a reconfigure does not rebuild its users.
    if not args.cpp.is_file() or args.cpp.read_text() != text:
        args.cpp.parent.mkdir(parents=True, exist_ok=True)
        args.cpp.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
