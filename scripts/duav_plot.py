#!/usr/bin/env python3
"""The paper's figures (Figs. 6-7, 9-16, 18-26) from duav runs: see scripts/duavplot/cli.py or
run `.venv/bin/python scripts/duav_plot.py --help`."""

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from duavplot.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
