#!/usr/bin/env bash
# Regenerates docs/reproduction.md and docs/img/ (the paper's Table 4 beside duav's, the figures,
# and the sweeps that explain every difference). Builds duav_run into
# build/ (or $DUAV_BUILD_DIR) first, then runs the study two simulations at a time.
#
#   scripts/reproduce.sh                  regenerate (a few minutes on 2 cores)
#   scripts/reproduce.sh --check          regenerate into a scratch folder, compare with the commit
#   scripts/reproduce.sh --check --quick  the same for the showcase runs and one point per sweep
#   scripts/reproduce.sh --jobs 4 --work out/reproduce    more processes; keep the runs
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
build="${DUAV_BUILD_DIR:-build}"
python="${DUAV_PYTHON:-$here/.venv/bin/python}"
if [[ ! -x "$python" ]]; then
  echo "reproduce: $python not found: run scripts/setup.sh first (or set DUAV_PYTHON)" >&2
  exit 2
fi
if [[ -z "${DUAV_RUN:-}" ]]; then
  if [[ ! -f "$build/build.ninja" && ! -f "$build/Makefile" ]]; then
    cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  fi
  cmake --build "$build" -j "${DUAV_JOBS:-2}" --target duav_run >/dev/null
  export DUAV_RUN="$here/$build/apps/duav_run"
fi
# Same figures whatever the locale or the user's matplotlib settings.
export MPLBACKEND=Agg MPLCONFIGDIR="${MPLCONFIGDIR:-${TMPDIR:-/tmp}/duav-mplconfig}" LC_ALL=C
PYTHONPATH="$here/scripts${PYTHONPATH:+:$PYTHONPATH}" exec "$python" -m reproduction.report "$@"
