#!/bin/bash
# The 280-s paper run on the CVODE and ARKODE plants against the plain-Python RK4 loop
# (bench/python_rk4_loop.py), N interleaved pairs, the order alternating; prints each run's CPU
# seconds and the load (docs/performance.md, "Plant and integrators").
#   bench/bench_plant_vs_python.sh [build] [pairs]
set -euo pipefail
build=${1:-build}
pairs=${2:-5}
here=$(cd "$(dirname "$0")/.." && pwd)
python=${DUAV_PYTHON:-$here/.venv/bin/python}
plant() {
  "$build/bench/bench_plant" --controllers pid --lag none --no-baselines --only cvode,arkode \
    --repeats 1 | awk '$2 == "cvode" || $2 == "arkode" { print $2 " cpu " $5 " s" }'
}
py() { "$python" "$here/bench/python_rk4_loop.py" --repeats 1; }
for ((k = 1; k <= pairs; ++k)); do
  if ((k % 2)); then py; plant; else plant; py; fi
done
uptime
