#!/usr/bin/env bash
# The external-controller benchmarks of docs/performance.md, on a private LCM bus (a network
# namespace with multicast over lo, ttl=0; needs root):
#   1. bench_offboard: round trip publish -> reply with examples/offboard_pid (C++) and
#      examples/offboard_pid.py (Python), in interleaved rounds, with ordinary scheduling and with
#      SCHED_FIFO (where permitted) as the rig runs;
#   2. the paper's 280-s run of configs/sim_pid.yaml at 1 kHz in lockstep with the Python and the
#      C++ example, interleaved with the built-in PID: wall time, ticks per second, and whether the
#      RMSE matches the built-in one (it must, to 1e-9 relative; it is bit for bit).
#
#   bench/bench_offboard.sh [BUILD_DIR] [PAIRS (default 3)]
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$(cd "${1:-$repo/build}" && pwd)"
pairs="${2:-3}"
for exe in bench/bench_offboard examples/offboard_pid apps/duav_run; do
  [[ -x "$build/$exe" ]] || { echo "no $build/$exe: cmake --build $build --target $(basename $exe)" >&2; exit 1; }
done
python="$repo/.venv/bin/python"
source "$repo/scripts/netns.sh"

ns="duav-bench-offboard-$$"
work="$(mktemp -d)"
cleanup() {
  netns_down "$ns"
  rm -rf "$work"
}
trap cleanup EXIT
netns_up "$ns"

# The Python client is the duav package that scripts/setup.sh installs into .venv.
cd "$repo"

clients=("C++=$build/examples/offboard_pid" "Python=$python,$repo/examples/offboard_pid.py")
echo "ordinary scheduling (SCHED_OTHER):"
ip netns exec "$ns" "$build/bench/bench_offboard" "${clients[@]}"
# As on the rig (hardware.realtime_priority): duav, the client and their LCM threads SCHED_FIFO.
if chrt -f 20 true 2>/dev/null; then
  echo; echo "SCHED_FIFO priority 20 (chrt -f 20), as on the rig:"
  ip netns exec "$ns" chrt -f 20 "$build/bench/bench_offboard" "${clients[@]}"
fi

echo
echo "lockstep: configs/sim_pid.yaml, 280 s at 1 ms (280000 ticks), $pairs interleaved runs each"
run() {  # label out-dir [--set ...]
  local label="$1" out="$2"; shift 2
  ip netns exec "$ns" "$build/apps/duav_run" --config "$repo/configs/sim_pid.yaml" --quiet \
    --output "$out" --set telemetry.publish=false --set output.csv=false "$@"
  "$python" - "$label" "$out/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[2]))
print(f"{sys.argv[1]:<10} wall {s['wall_time_s']:7.2f} s  {s['ticks'] / s['wall_time_s']:9.0f} ticks/s  "
      f"RMSE {s['metrics']['rmse_mm']!r} mm  {s['outcome']}")
PY
}
for i in $(seq "$pairs"); do
  run built-in "$work/builtin$i"
  run Python "$work/python$i" --set controller.type=external \
    --set "controller.external.command=[$python, $repo/examples/offboard_pid.py]"
  run C++ "$work/cpp$i" --set controller.type=external \
    --set "controller.external.command=[$build/examples/offboard_pid]"
done
