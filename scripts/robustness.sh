#!/usr/bin/env bash
# Regenerates docs/robustness.md and its figures (docs/img/robustness_*.png): every controller
# of the paper under +-20 % b, +-20 % c, unknown friction, sensing noise (with the raw and with a
# filtered velocity estimate) and all of them at once, 200 draws each
# (configs/sweeps/robustness_*.yaml), at a 10 ms control period with the fixed-step RK4
# integrator. About 3600 simulated runs: a few minutes on 2 cores.
#
#   scripts/robustness.sh            # builds duav_run if needed, into $DUAV_BUILD_DIR (build/)
#   scripts/robustness.sh --check    # the same into a scratch folder; fails unless the page it
#                                    # writes equals the committed docs/robustness.md
#
# The raw sweep outputs (runs.csv, stats.json per scenario) stay in $DUAV_ROBUSTNESS_OUT
# (default out/robustness).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
check=0
case "${1:-}" in
  "") ;;
  --check) check=1 ;;
  *) echo "usage: scripts/robustness.sh [--check]" >&2; exit 2 ;;
esac
build="${DUAV_BUILD_DIR:-build}"
out="${DUAV_ROBUSTNESS_OUT:-out/robustness}"
doc=docs/robustness.md
img=docs/img
if ((check)); then
  scratch="$(mktemp -d "${TMPDIR:-/tmp}/duav-robustness-check.XXXXXX")"
  trap 'rm -rf "$scratch"' EXIT
  out="$scratch/runs"
  doc="$scratch/robustness.md"
  img="$scratch/img"
fi
python="${DUAV_PYTHON:-$here/.venv/bin/python}"
if [[ ! -x "$build/apps/duav_run" ]]; then
  DUAV_BUILD_DIR="$build" bash scripts/build.sh
fi
for scenario in nominal b c friction noise noise_filtered combined; do
  "$build/apps/duav_run" --sweep "configs/sweeps/robustness_$scenario.yaml" \
    --output "$out/$scenario" --quiet
  echo "robustness: $scenario done" >&2
done
"$python" scripts/robustness_report.py "$out" --doc "$doc" --img "$img"
if ((check)); then
  # The page holds every number of the study; the figures are drawn from the same numbers.
  if diff -u docs/robustness.md "$doc"; then
    echo "robustness --check: the committed docs/robustness.md matches"
  else
    echo "robustness --check: docs/robustness.md differs from a fresh run (above)" >&2
    exit 1
  fi
fi
