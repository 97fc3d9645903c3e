"""The column dictionary of a run's timeseries.csv (duav/columns.csv, one row per column, in the
CSV's order): where each column travels in the LCM messages and its unit.

Units are written as in the field names' suffixes (mm, mm/s, mm/s^2, us, s); `1` marks a
dimensionless number (membership degrees, 0/1 flags), `text` a name. A column whose unit depends
on the controller lists it per controller: `smc:1/s fsmfc:1/s^2`.

    python -m duav.columns              the dictionary as the Markdown table of docs/telemetry.md

The C++ writer names the same columns in csv_columns() (src/core/output/csv_sink.cpp); the test
telemetry.columns holds the two, lcmtypes/*.lcm and the docs together. The table is laid out to
become the one telemetry field table the C++ side generates its list from.
"""

from __future__ import annotations

import csv
import pathlib
import sys
from dataclasses import dataclass
from typing import Dict, List, Optional

TABLE = pathlib.Path(__file__).with_name("columns.csv")


@dataclass(frozen=True)
class Column:
    name: str
    channel: str  # LCM channel, e.g. DUAV_STATE
    type: str  # LCM type on that channel, e.g. state_t
    field: str  # field of that type
    index: Optional[int]  # element of a fixed-size array field, else None
    unit: str  # see the module docstring
    description: str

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


def _load() -> Dict[str, Column]:
    with open(TABLE, newline="") as f:
        rows = list(csv.DictReader(f))
    out: Dict[str, Column] = {}
    for row in rows:
        index = row["index"]
        out[row["column"]] = Column(row["column"], row["channel"], row["type"], row["field"],
                                    int(index) if index else None, row["unit"],
                                    row["description"])
    return out


COLUMNS: Dict[str, Column] = _load()


def markdown() -> str:
    """The dictionary as the Markdown table docs/telemetry.md holds (a test compares them)."""
    lines = ["| column | unit | LCM channel.field | meaning |", "| --- | --- | --- | --- |"]
    for c in COLUMNS.values():
        unit = c.unit_text()
        where = f"{c.channel}.{c.field}" + (f"[{c.index}]" if c.index is not None else "")
        lines.append(f"| `{c.name}` | {unit} | `{where}` | {c.description} |")
    return "\n".join(lines) + "\n"


def main(argv: Optional[List[str]] = None) -> int:
    sys.stdout.write(markdown())
    return 0


if __name__ == "__main__":
    sys.exit(main())
