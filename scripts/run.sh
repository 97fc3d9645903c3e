#!/usr/bin/env bash
# The main job on a fresh machine: install what duav needs, build it, and fly the paper's
# F-SMFC scenario in simulation. Extra arguments go to duav_run.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/setup.sh
bash scripts/build.sh
exec ./build/apps/duav_run --config configs/sim_fsmfc.yaml "$@"
