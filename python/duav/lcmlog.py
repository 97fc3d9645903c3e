"""Read a duav LCM log (a run's run.lcmlog, or a file recorded by lcm-logger) into numpy arrays.

    from duav import lcmlog
    log = lcmlog.read_log("out/sim_fsmfc/run.lcmlog")
    state = log["DUAV_STATE"]
    state.t_s, state.z_mm, state["z_d_mm"]      # one numpy array per field
    log["DUAV_GAINS"].mu_k                      # fixed-size arrays become (N, 3)
    log["DUAV_SUMMARY"].messages[0].rmse_mm     # the decoded messages are kept too

Messages are matched to their type by the LCM fingerprint in their first 8 bytes, so any channel
name works (a prefixed run, a renamed channel). Events of other types are counted in
LcmLog.unknown and otherwise ignored.

The message types are the package's own (duav.state_t, ..., generated from lcmtypes/*.lcm when the
package was built).

Command line (installed as duav-log, or python -m duav.lcmlog):
    duav-log LOG                 counts, types and time span per channel
    duav-log LOG --csv CHANNEL   one channel as CSV on stdout
"""

from __future__ import annotations

import argparse
import csv
import os
import pathlib
import signal
import sys
import warnings
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

import lcm
import numpy as np

from . import MESSAGE_TYPES
from .columns import COLUMNS

# LCM primitive types and the numpy dtypes that hold them without loss.
_DTYPES = {
    "int8_t": np.int8,
    "int16_t": np.int16,
    "int32_t": np.int32,
    "int64_t": np.int64,
    "byte": np.uint8,
    "float": np.float32,
    "double": np.float64,
    "boolean": np.bool_,
    "string": np.str_,
}

# The columns of a run's timeseries.csv and where the same value travels in the LCM messages:
# column -> (channel, field) or (channel, array field, index), from the telemetry field table
# (duav/columns.csv). Besides these, the CSV has `phase`, state_t.mode by name.
CSV_COLUMNS = {c.name: (c.channel, c.field) if c.index is None else (c.channel, c.field, c.index)
               for c in COLUMNS.values() if c.type != "phase"}


def message_types() -> Dict[bytes, type]:
    """Every generated duav type, by its packed 8-byte LCM fingerprint."""
    return {cls._get_packed_fingerprint(): cls for cls in MESSAGE_TYPES.values()}


@dataclass
class ChannelData:
    """The messages of one channel: field arrays by name, also as attributes."""

    channel: str
    type_name: str
    timestamp: np.ndarray  # event timestamps, us (receive time for lcm-logger, utime for duav)
    messages: List[Any]
    fields: Dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.messages)

    def __getitem__(self, name: str) -> Any:
        return self.fields[name]

    def __getattr__(self, name: str) -> Any:
        fields = self.__dict__.get("fields", {})
        if name in fields:
            return fields[name]
        raise AttributeError(f"channel {self.__dict__.get('channel')} has no field {name!r}")


@dataclass
class LcmLog:
    path: pathlib.Path
    channels: Dict[str, ChannelData]
    unknown: Dict[str, int]  # channel -> events whose type is not a duav type

    def __getitem__(self, channel: str) -> ChannelData:
        if channel not in self.channels:
            raise KeyError(f"{self.path} has no channel {channel!r} "
                           f"(it has {sorted(self.channels)})")
        return self.channels[channel]

    def __contains__(self, channel: str) -> bool:
        return channel in self.channels

    def counts(self) -> Dict[str, int]:
        return {name: len(data) for name, data in self.channels.items()}


def _column(cls: type, messages: List[Any], index: int) -> Any:
    name = cls.__slots__[index]
    dtype = _DTYPES.get(cls.__typenames__[index])
    dims = cls.__dimensions__[index]
    values = [getattr(m, name) for m in messages]
    if dtype is None:  # a nested LCM type: keep the objects
        return values
    if dims is None or all(isinstance(d, int) for d in dims):
        # Scalars give shape (N,), fixed-size arrays (N, d0, d1, ...).
        return np.array(values, dtype=dtype)
    # Variable-length arrays: one array per message, stacked when the lengths agree.
    rows = [np.array(v, dtype=dtype) for v in values]
    if rows and all(r.shape == rows[0].shape for r in rows):
        return np.stack(rows)
    return rows


def read_log(path: os.PathLike | str, prefix: str = "") -> LcmLog:
    """Decodes every duav message in an LCM log. With a prefix, only the channels that start
    with it are read, and it is removed from their names (prefix "RUN7_" gives "DUAV_STATE")."""
    path = pathlib.Path(path)
    types = message_types()
    raw: Dict[str, List[Any]] = {}
    stamps: Dict[str, List[int]] = {}
    classes: Dict[str, type] = {}
    unknown: Dict[str, int] = {}
    log = lcm.EventLog(str(path), "r")
    try:
        for event in log:
            if not event.channel.startswith(prefix):
                continue
            channel = event.channel[len(prefix):]
            cls = types.get(bytes(event.data[:8]))
            if cls is None:
                unknown[channel] = unknown.get(channel, 0) + 1
                continue
            if classes.setdefault(channel, cls) is not cls:
                raise ValueError(f"{path}: channel {event.channel} carries both "
                                 f"{classes[channel].__name__} and {cls.__name__}")
            raw.setdefault(channel, []).append(cls.decode(event.data))
            stamps.setdefault(channel, []).append(event.timestamp)
    finally:
        log.close()

    stale = sorted(c for c in unknown if c.startswith("DUAV_"))
    if stale:
        warnings.warn(f"{path}: events on {', '.join(stale)} match no duav type in "
                      f"the installed duav package ({pathlib.Path(__file__).parent}); the package and "
                      "the log come from different versions of lcmtypes/ (reinstall it: "
                      "pip install . at the repository root)",
                      stacklevel=2)

    channels = {}
    for channel, messages in raw.items():
        cls = classes[channel]
        data = ChannelData(channel=channel, type_name=cls.__name__,
                           timestamp=np.array(stamps[channel], dtype=np.int64), messages=messages)
        for i, name in enumerate(cls.__slots__):
            data.fields[name] = _column(cls, messages, i)
        channels[channel] = data
    return LcmLog(path=path, channels=channels, unknown=unknown)


def _print_overview(log: LcmLog) -> None:
    print(f"{log.path}")
    print(f"  {'channel':<24} {'type':<12} {'messages':>9} {'utime first':>14} {'utime last':>14}")
    for name in sorted(log.channels):
        data = log.channels[name]
        utime = data.fields["utime"]
        print(f"  {name:<24} {data.type_name:<12} {len(data):>9} {utime[0]:>14} {utime[-1]:>14}")
    for name, count in sorted(log.unknown.items()):
        print(f"  {name:<24} {'(not duav)':<12} {count:>9}")


def _write_csv(data: ChannelData, out) -> None:
    columns: List[str] = []
    arrays: List[np.ndarray] = []
    for name, values in data.fields.items():
        if not isinstance(values, np.ndarray):
            continue  # variable-length arrays of differing lengths do not fit a table
        if values.ndim == 1:
            columns.append(name)
            arrays.append(values)
        else:
            flat = values.reshape(len(values), -1)
            for j in range(flat.shape[1]):
                columns.append(f"{name}_{j + 1}")
                arrays.append(flat[:, j])
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(columns)
    for i in range(len(data)):
        writer.writerow([repr(float(a[i])) if a.dtype.kind == "f" else a[i] for a in arrays])


def main(argv: Optional[List[str]] = None) -> int:
    # `duav-log LOG --csv DUAV_STATE | head` should end quietly, as other filters do.
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    parser = argparse.ArgumentParser(prog="duav-log", description=__doc__.split("\n\n")[0])
    parser.add_argument("log", help="run.lcmlog or a file recorded by lcm-logger")
    parser.add_argument("--prefix", default="", help="channel prefix of the run to read")
    parser.add_argument("--csv", metavar="CHANNEL", help="print this channel as CSV")
    args = parser.parse_args(argv)
    try:
        log = read_log(args.log, prefix=args.prefix)
        if args.csv:
            _write_csv(log[args.csv], sys.stdout)
        else:
            _print_overview(log)
    except (OSError, KeyError, ValueError) as e:
        print(f"duav-log: {args.log}: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
