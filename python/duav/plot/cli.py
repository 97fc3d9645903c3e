"""duav-plot: the paper's figures, or any columns, from one or more duav runs.

    duav-plot out/compare/sim_pid out/compare/sim_smc out/compare/sim_fsmfc -o out/compare/figures
    duav-plot out/sim_pid out/sim_fsmfc --columns z_mm,z_d_mm,tau_u_applied_us -o out/plots
    duav-plot out/sim_fsmfc/timeseries.csv --columns k,delta --span 20:60

Each RUN is a run's output folder (its run.lcmlog is read, else its timeseries.csv) or one of
those files. Without --columns: writes <stem>.png (and <stem>.pdf with --pdf) for every paper
figure that applies and says on stderr which panels it left out because the runs are too short
for them. With --columns: one figure, columns.png, the named timeseries.csv columns of every RUN
against time, one axes per unit (the units: docs/telemetry.md, "Telemetry fields").
Both write manifest.json: per figure its axes, lines and the SHA-256 of the data it shows (also
stored in each PNG as the text chunk "duav-data-sha256").
Exit codes: 0 written, 2 bad input (an unreadable run, an unknown column or figure).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
from typing import Dict, List, Optional, Sequence, Tuple

from .columns import parse_columns, plot_columns
from .figures import DEFAULT_WINDOWS, PlotOptions, fingerprint, make_figures
from .runs import Run, load_run

PNG_KEY = "duav-data-sha256"


def _window(text: str) -> Tuple[str, Tuple[float, float]]:
    try:
        name, span = text.split("=", 1)
        t0, t1 = (float(v) for v in span.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=T0:T1 (e.g. A=25:45), got {text!r}")
    if not t1 > t0:
        raise argparse.ArgumentTypeError(f"window {text!r}: T1 must exceed T0")
    return name, (t0, t1)


def _span(text: str) -> Tuple[float, float]:
    return _window("w=" + text)[1]


def describe(fig) -> Dict[str, object]:
    """What the tests and manifest.json record about a figure."""
    return {"axes": len(fig.axes), "lines": [len(ax.get_lines()) for ax in fig.axes],
            "data_sha256": fingerprint(fig)}


def save_figures(figures: Dict[str, object], out_dir: pathlib.Path, pdf: bool = False,
                 dpi: int = 110) -> Dict[str, Dict[str, object]]:
    """Writes every figure as PNG (and PDF) and returns the manifest."""
    out_dir.mkdir(parents=True, exist_ok=True)
    manifest: Dict[str, Dict[str, object]] = {}
    for stem, fig in figures.items():
        info = describe(fig)
        png = out_dir / f"{stem}.png"
        fig.savefig(png, dpi=dpi, metadata={PNG_KEY: str(info["data_sha256"])})
        info["file"] = png.name
        if pdf:
            fig.savefig(out_dir / f"{stem}.pdf",
                        metadata={"Subject": f"{PNG_KEY} {info['data_sha256']}"})
        manifest[stem] = info
    (out_dir / "manifest.json").write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return manifest


def load_runs(paths: Sequence[str], labels: Sequence[str], prefer: str) -> List[Run]:
    if labels and len(labels) != len(paths):
        raise SystemExit(f"duav-plot: {len(labels)} --label for {len(paths)} runs")
    return [load_run(p, label=(labels[i] if labels else None), prefer=prefer)
            for i, p in enumerate(paths)]


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="duav-plot", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog=__doc__.split("\n\n", 1)[1])
    parser.add_argument("runs", nargs="+", metavar="RUN", help="run folder, run.lcmlog or .csv")
    parser.add_argument("--output", "-o", default="figures", metavar="DIR",
                        help="folder for the figures (default ./figures)")
    parser.add_argument("--columns", metavar="COL,COL,...", type=str,
                        help="plot these timeseries.csv columns against time instead of the "
                             "paper's figures (e.g. z_mm,z_d_mm,tau_u_applied_us)")
    parser.add_argument("--span", type=_span, metavar="T0:T1",
                        help="with --columns: only this time span, s")
    parser.add_argument("--label", action="append", default=[],
                        help="legend label per RUN, in order (default PID/SMC/F-SMFC)")
    parser.add_argument("--window", action="append", type=_window, default=[],
                        metavar="NAME=T0:T1",
                        help="corner detail windows (repeatable; default "
                             + ", ".join(f"{k}={a:g}:{b:g}"
                                         for k, (a, b) in DEFAULT_WINDOWS.items())
                             + ")")
    parser.add_argument("--control-window", type=_span, metavar="T0:T1",
                        help="zoom of the control-signal figure (default 100:102)")
    parser.add_argument("--csv", action="store_true", help="read timeseries.csv, not run.lcmlog")
    parser.add_argument("--pdf", action="store_true", help="write PDF as well as PNG")
    parser.add_argument("--dpi", type=int, default=110, metavar="N")
    parser.add_argument("--only", action="append", default=[], metavar="STEM",
                        help="write only these figures (e.g. tracking)")
    parser.add_argument("--quiet", "-q", action="store_true")
    args = parser.parse_args(argv)

    opts = PlotOptions()
    if args.window:
        opts.windows = dict(args.window)
    if args.control_window:
        opts.control_window = args.control_window
    try:
        runs = load_runs(args.runs, args.label, "csv" if args.csv else "lcmlog")
        notes: List[str] = []
        if args.columns is not None:
            figures = {"columns": plot_columns(runs, parse_columns(args.columns), span=args.span)}
        else:
            figures = make_figures(runs, opts)
            notes = figures.notes
    except (OSError, KeyError, ValueError, RuntimeError) as e:
        print(f"duav-plot: {e}", file=sys.stderr)
        return 2
    if args.only:
        unknown = sorted(set(args.only) - set(figures))
        if unknown:
            print(f"duav-plot: no figure {', '.join(unknown)} for these runs "
                  f"(have {', '.join(figures)})", file=sys.stderr)
            return 2
        figures = {k: v for k, v in figures.items() if k in args.only}
    for note in notes:
        print(f"duav-plot: {note}", file=sys.stderr)
    manifest = save_figures(figures, pathlib.Path(args.output), pdf=args.pdf, dpi=args.dpi)
    if not args.quiet:
        for stem, info in manifest.items():
            print(f"  {args.output}/{info['file']}  ({info['axes']} axes)")
    return 0
