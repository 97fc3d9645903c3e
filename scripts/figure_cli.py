"""What the figure scripts of the analysis modes share (plot_identification.py for `duav_run
--identify`, plot_step_response.py for `--tune-zn`): reading a mode's output folder, a CSV of
samples and a JSON summary, and the command line `SCRIPT OUT_DIR [--output FILE.png]`."""
import argparse
import json
import pathlib

import numpy as np


def load(out_dir, csv_name, json_name):
    """(the CSV as a NumPy record array by column name, the JSON summary as a dict)."""
    out_dir = pathlib.Path(out_dir)
    data = np.genfromtxt(out_dir / csv_name, delimiter=",", names=True)
    summary = json.loads((out_dir / json_name).read_text())
    return data, summary


def main(doc, load_folder, make_figure, default_png):
    """Parses OUT_DIR [--output FILE.png], draws make_figure(*load_folder(OUT_DIR)) and saves it
    (by default as OUT_DIR/default_png); prints the file written."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("out_dir")
    parser.add_argument("--output", help=f"figure file (default OUT_DIR/{default_png})")
    args = parser.parse_args()
    fig = make_figure(*load_folder(args.out_dir))
    output = args.output or str(pathlib.Path(args.out_dir) / default_png)
    fig.savefig(output, dpi=110)
    print(output)
