"""Comparisons shared by the telemetry integration tests: an LCM log against another log, against
timeseries.csv and against summary.json. Every comparison is exact: the CSV prints %.17g and
summary.json round-trips doubles, so the same double must come back bit for bit."""
from __future__ import annotations

import csv
import json
import math
import pathlib
from typing import Dict, Iterable

import numpy as np

import duav
from duav import lcmlog

DUAV_CHANNELS = ("DUAV_RUN_INFO", "DUAV_STATE", "DUAV_COMMAND", "DUAV_GAINS", "DUAV_STATUS",
                 "DUAV_SUMMARY")



def duav_counts(log: lcmlog.LcmLog) -> Dict[str, int]:
    return {c: len(log[c]) if c in log else 0 for c in DUAV_CHANNELS}


def assert_same_messages(got: lcmlog.LcmLog, want: lcmlog.LcmLog,
                         channels: Iterable[str] = DUAV_CHANNELS) -> None:
    """Same messages per channel, in the same order, byte for byte."""
    assert duav_counts(got) == duav_counts(want)
    for channel in channels:
        if channel not in want:
            continue
        a = [m.encode() for m in got[channel].messages]
        b = [m.encode() for m in want[channel].messages]
        for i, (x, y) in enumerate(zip(a, b)):
            assert x == y, f"{channel} message {i} differs"


def read_csv(path: pathlib.Path) -> Dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows, f"{path} has no rows"
    return {name: np.array([r[name] for r in rows]) for name in rows[0]}


def assert_matches_csv(log: lcmlog.LcmLog, csv_path: pathlib.Path) -> None:
    """Every CSV row is one published tick (the test runs both at every tick), value for value."""
    table = read_csv(csv_path)
    # A CSV column without an LCM counterpart would be data the live tools never see.
    columns = set(lcmlog.CSV_COLUMNS)
    assert set(table) - {"phase"} == columns, set(table) ^ columns
    rows = len(table["t_s"])
    for channel in ("DUAV_STATE", "DUAV_COMMAND", "DUAV_GAINS"):
        assert len(log[channel]) == rows, f"{channel}: {len(log[channel])} messages, {rows} rows"
    for column, (channel, name, *index) in lcmlog.CSV_COLUMNS.items():
        values = log[channel][name]
        if index:
            values = values[:, index[0]]
        expected = table[column].astype(np.float64)
        np.testing.assert_array_equal(values.astype(np.float64), expected, err_msg=column)
    status_t = duav.status_t
    names = {status_t.PHASE_IDLE: "idle", status_t.PHASE_ARMED: "armed",
             status_t.PHASE_RUNNING: "running", status_t.PHASE_LANDING: "landing",
             status_t.PHASE_FAILSAFE: "failsafe", status_t.PHASE_DONE: "done"}
    assert [names[int(m)] for m in log["DUAV_STATE"].mode] == list(table["phase"])


def _same(value: float, expected) -> bool:
    if expected is None:  # JSON null: a NaN metric
        return math.isnan(value)
    return value == expected


def assert_matches_summary_json(log: lcmlog.LcmLog, json_path: pathlib.Path) -> None:
    summary = json.loads(json_path.read_text())
    assert len(log["DUAV_SUMMARY"]) == 1
    msg = log["DUAV_SUMMARY"].messages[0]
    info = log["DUAV_RUN_INFO"].messages[0]
    assert msg.run_id == info.run_id == summary["run_id"]
    assert msg.controller == info.controller == summary["controller"]
    assert msg.outcome == summary["outcome"]
    assert msg.ticks == summary["ticks"]
    assert info.seed & (2**64 - 1) == summary["seed"]
    assert info.version == summary["version"]
    assert info.sample_time_s == summary["sample_time_s"]
    assert info.config_yaml == summary["config"]
    for name, expected in summary["metrics"].items():
        assert _same(getattr(msg, name), expected), name
    assert msg.num_segments == len(summary["segments"])
    for i, segment in enumerate(summary["segments"]):
        assert msg.segment_kind[i] == segment["kind"]
        assert msg.segment_start_s[i] == segment["start_s"]
        assert msg.segment_end_s[i] == segment["end_s"]
        for name, expected in segment.items():
            if name not in ("kind", "start_s", "end_s"):
                assert _same(getattr(msg, "segment_" + name)[i], expected), (i, name)
    assert dict(zip(msg.counter_name, msg.counter_value)) == summary["counters"]
