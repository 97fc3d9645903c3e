"""Any columns of any runs against time (duav-plot RUN... --columns z_mm,z_d_mm,tau_u_applied_us).

Columns that share a unit (the telemetry field table, duav/columns.csv) share an axes, with the unit on it; each further
unit gets its own axes below, all on one time axis. Every run draws every column: runs in colour,
columns by line style, so two runs of the same controller stay apart.
"""

from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
from matplotlib.figure import Figure

from .. import columns as dictionary
from .runs import Run

_STYLES = ["-", "--", ":", "-."]
_COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
           "tab:pink", "tab:olive", "tab:cyan", "tab:gray"]
_UNIT_NAMES = {"1": "dimensionless"}


def parse_columns(text: str) -> List[str]:
    """"z_mm,z_d_mm" -> ["z_mm", "z_d_mm"]; every name must be a numeric column."""
    names = [c.strip() for c in text.split(",") if c.strip()]
    if not names:
        raise ValueError("--columns needs at least one column name")
    for name in names:
        col = dictionary.COLUMNS.get(name)
        if col is None and name in dictionary.RENAMED:
            raise ValueError(f"column {name!r} is now called {dictionary.RENAMED[name]!r} "
                             "(docs/telemetry.md, \"Telemetry fields\")")
        if col is None:
            raise ValueError(f"no column {name!r}; the columns are "
                             + ", ".join(dictionary.COLUMNS))
        if col.type == "phase":
            raise ValueError(f"column {name!r} is text ({col.description}), not a number to plot")
    return names


def _unit(run: Run, column: str) -> str:
    unit = dictionary.COLUMNS[column].unit_for(run.controller)
    return _UNIT_NAMES.get(unit, unit)


def plot_columns(runs: Sequence[Run], names: Sequence[str],
                 span: Optional[Tuple[float, float]] = None, width_in: float = 9.0) -> Figure:
    if not runs:
        raise ValueError("no runs to plot")
    # One axes per unit, in the order the units first appear.
    groups: Dict[str, List[Tuple[Run, str]]] = {}
    for name in names:
        for run in runs:
            if name not in run:
                raise ValueError(f"{run.source} has no column {name!r}")
            groups.setdefault(_unit(run, name), []).append((run, name))
    labels = [run.label for run in runs]
    # Two PID runs: say which folder each came from; one run's log and CSV: which file.
    for where in (lambda r: r.source.parent.name,
                  lambda r: f"{r.source.parent.name}/{r.source.name}"):
        if len(set(labels)) == len(labels):
            break
        labels = [f"{run.label} ({where(run)})" for run in runs]
    fig = Figure(figsize=(width_in, 1.0 + 3.0 * len(groups)), layout="constrained")
    axes = fig.subplots(len(groups), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (unit, members) in zip(axes, groups.items()):
        for run, name in members:
            t = np.asarray(run["t_s"])
            y = np.asarray(run[name], dtype=float)
            m = np.ones(t.shape, dtype=bool) if span is None else (t >= span[0]) & (t <= span[1])
            i = list(runs).index(run)
            color = _COLORS[i % len(_COLORS)]
            style = _STYLES[list(names).index(name) % len(_STYLES)]
            label = name if len(runs) == 1 else f"{labels[i]}: {name}"
            ax.plot(t[m], y[m], color=color, ls=style, lw=1.0, label=label)
        shown = list(dict.fromkeys(name for _, name in members))
        ax.set_ylabel(f"{', '.join(shown)} [{unit}]")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("t [s]")
    if span is not None:
        axes[-1].set_xlim(*span)
    fig.suptitle(", ".join(labels))
    return fig
