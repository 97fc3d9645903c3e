#!/usr/bin/env python3
"""Writes docs/cli.md from duav_run's own help: the overview (`duav_run --help`) and every mode's
page (`duav_run --help MODE`), so that the document and the program say the same. With --check it
writes nothing and fails, showing the difference, when docs/cli.md is not what the program prints
(the ctest cli.doc).

    .venv/bin/python scripts/gen_cli_doc.py build/apps/duav_run           # regenerate
    .venv/bin/python scripts/gen_cli_doc.py build/apps/duav_run --check   # compare
"""
from __future__ import annotations

import argparse
import difflib
import pathlib
import re
import subprocess
import sys
from typing import List, Tuple

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[1]
DOC = SOURCE_DIR / "docs" / "cli.md"

PREAMBLE = """\
# duav_run: the command line

This file is generated from `duav_run`'s own help by `scripts/gen_cli_doc.py build/apps/duav_run`;
the ctest `cli.doc` fails when the two drift apart. Edit the text in `apps/duav_run/` (each mode's
file holds its usage, description and examples; `help.cpp` the shared options and exit codes) and
regenerate.

Every mode has its own page: `duav_run --help MODE`, or the mode's own option followed by
`--help` (`duav_run --sweep --help`, `duav_run --hw --help`; `duav_run --config FILE --help` for
the simulation mode). An option of another mode is refused (`--threads` without `--sweep` is exit
code 2), and so is a word that is no option.

**Exit codes for signals.** A run stopped by a signal lands (on the rig: the controlled descent and
DISARM), writes its outputs (summary.json with the outcome "aborted: stop requested (signal)"), and
then exits with 128 + the signal's number: 130 for SIGINT (Ctrl-C), 143 for SIGTERM. That is the
code a shell reports for a process the signal killed, so a script, `make`, Slurm or systemd sees the
interruption as one, and can tell a user's Ctrl-C (130) from a scheduler's or a supervisor's SIGTERM
(143), where one code for both would lose that; neither is mistaken for a run that failed on its
own (1).
"""


def run_help(duav_run: str, *args: str) -> str:
    done = subprocess.run([duav_run, *args], capture_output=True, text=True, timeout=30)
    if done.returncode != 0:
        sys.exit(f"{duav_run} {' '.join(args)} exited {done.returncode}: {done.stderr}")
    return done.stdout


def modes(overview: str) -> List[Tuple[str, str]]:
    """(name, brief) of every mode listed in the overview's "Modes" section."""
    section = overview.split("\nModes", 1)[1].split("\n\n", 1)[0]
    return re.findall(r"^  (\S+) +(.*)$", section, flags=re.M)


def document(duav_run: str) -> str:
    overview = run_help(duav_run, "--help")
    parts = [PREAMBLE, "\n## Overview\n\n`duav_run --help`\n\n```text\n", overview, "```\n"]
    for name, brief in modes(overview):
        page = run_help(duav_run, "--help", name)
        parts += [f"\n## {name}: {brief}\n\n`duav_run --help {name}`\n\n```text\n", page, "```\n"]
    return "".join(parts)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("duav_run", help="the duav_run program (build/apps/duav_run)")
    parser.add_argument("--check", action="store_true",
                        help="compare with docs/cli.md instead of writing it")
    parser.add_argument("--doc", default=str(DOC), help="the file (default docs/cli.md)")
    args = parser.parse_args()
    text = document(args.duav_run)
    doc = pathlib.Path(args.doc)
    if not args.check:
        doc.write_text(text)
        return 0
    old = doc.read_text() if doc.exists() else ""
    if old == text:
        return 0
    sys.stdout.writelines(difflib.unified_diff(old.splitlines(True), text.splitlines(True),
                                               str(doc), "duav_run --help"))
    print(f"\n{doc} is not what duav_run --help prints: regenerate it with\n"
          f"  .venv/bin/python scripts/gen_cli_doc.py {args.duav_run}", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
