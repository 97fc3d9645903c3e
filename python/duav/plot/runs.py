"""One duav run as numpy arrays, read from its run.lcmlog (through duav.lcmlog) or its
timeseries.csv, with its effective config and summary.json.

Columns carry the names of the telemetry field table (duav/columns.csv), which are those of
timeseries.csv and of the LCM fields, whichever file they came from, so the figures do not care; a
timeseries.csv written before the names were unified (z_meas_mm, tau_u_us, ...) is read under
the current names. The LCM log is preferred: it holds every
published tick (telemetry.rate_hz), while the CSV's rows are every output.csv_decimation-th
control tick, independently of it.
"""

from __future__ import annotations

import csv
import json
import pathlib
from dataclasses import dataclass, field
from typing import Any, Dict, Optional

import numpy as np
import yaml

from .. import columns, lcmlog

CONTROLLER_NAMES = {"pid": "PID", "smc": "SMC", "fsmfc": "F-SMFC"}

_PHASES = {0: "idle", 1: "armed", 2: "running", 3: "landing", 4: "failsafe", 5: "done"}


@dataclass
class Run:
    """One run: `data` maps timeseries.csv column names to arrays (phase as strings)."""

    label: str
    controller: str  # "pid", "smc" or "fsmfc"
    source: pathlib.Path
    data: Dict[str, np.ndarray]
    config: Dict[str, Any] = field(default_factory=dict)
    summary: Optional[Dict[str, Any]] = None

    def __getitem__(self, column: str) -> np.ndarray:
        return self.data[column]

    def __contains__(self, column: str) -> bool:
        return column in self.data

    @property
    def name(self) -> str:
        return str((self.config.get("name") or self.source.parent.name))


def read_csv(path: pathlib.Path) -> Dict[str, np.ndarray]:
    """timeseries.csv as arrays; `phase` stays text, every other column is float. Columns under a
    former name (columns.RENAMED: e_mm, tau_u_us, ...) get their current one."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = list(reader)
    data: Dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        column = [row[j] for row in rows]
        name = columns.RENAMED.get(name, name)
        data[name] = np.array(column) if name == "phase" else np.array(column, dtype=float)
    return data


def read_lcmlog(path: pathlib.Path) -> tuple[Dict[str, np.ndarray], Dict[str, Any]]:
    """A run.lcmlog as timeseries.csv columns, plus what DUAV_RUN_INFO says about the run."""
    log = lcmlog.read_log(path)
    state = log["DUAV_STATE"]
    ticks = state.tick
    data: Dict[str, np.ndarray] = {}
    for column, (channel, name, *element) in lcmlog.CSV_COLUMNS.items():
        if channel not in log:
            continue
        source = log[channel]
        values = np.asarray(source[name], dtype=float)
        if element:
            values = values[:, element[0]]
        if channel != "DUAV_STATE":
            # Align on the tick index: every channel is published on the same ticks, but a
            # recording made by lcm-logger may have dropped some.
            index = np.searchsorted(source.tick, ticks)
            index = np.clip(index, 0, len(values) - 1)
            aligned = values[index]
            aligned[source.tick[index] != ticks] = np.nan
            values = aligned
        data[column] = values
    data["phase"] = np.array([_PHASES.get(int(m), str(m)) for m in state.mode])
    info: Dict[str, Any] = {}
    if "DUAV_RUN_INFO" in log and len(log["DUAV_RUN_INFO"]):
        msg = log["DUAV_RUN_INFO"].messages[0]
        info = {"controller": msg.controller, "config_yaml": msg.config_yaml,
                "sample_time_s": msg.sample_time_s}
    return data, info


def load_run(path: "str | pathlib.Path", label: Optional[str] = None,
             prefer: str = "lcmlog") -> Run:
    """A run from its output folder (run.lcmlog preferred, else timeseries.csv) or from one of
    those files. `prefer="csv"` reads the CSV even when a log is there."""
    path = pathlib.Path(path)
    folder = path if path.is_dir() else path.parent
    summary_path = folder / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else None

    if path.is_dir():
        log, table = path / "run.lcmlog", path / "timeseries.csv"
        candidates = [log, table] if prefer == "lcmlog" else [table, log]
        source = next((p for p in candidates if p.is_file()), None)
        if source is None:
            raise FileNotFoundError(f"{path} holds neither run.lcmlog nor timeseries.csv")
    else:
        source = path
    info: Dict[str, Any] = {}
    if source.suffix == ".csv":
        data = read_csv(source)
    else:
        data, info = read_lcmlog(source)

    config_text = (summary or {}).get("config") or info.get("config_yaml") or ""
    config = yaml.safe_load(config_text) if config_text else {}
    controller = ((summary or {}).get("controller") or info.get("controller")
                  or (config.get("controller", {}) or {}).get("type") or "")
    if label is None:
        label = CONTROLLER_NAMES.get(controller, config.get("name", folder.name))
        surface = (((config or {}).get("controller", {}) or {}).get("fsmfc", {}) or {}).get(
            "surface", "printed")
        if controller == "fsmfc" and surface != "printed":
            label += f" {surface}"  # beside the printed law in one figure (docs/controllers.md)
    return Run(label=label, controller=controller, source=source, data=data, config=config or {},
               summary=summary)
