#!/usr/bin/env python3
"""duav-plot (duav.plot.cli) for callers that name a script: duav_run --compare runs this file with
the project's Python, which has the duav package installed (scripts/setup.sh)."""

import sys

from duav.plot.cli import main

if __name__ == "__main__":
    sys.exit(main())
