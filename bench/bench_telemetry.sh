#!/usr/bin/env bash
# The telemetry benchmark on a real, private LCM bus: a network namespace with multicast over lo
# (no packet can leave it), an lcm-sink subscribed to everything as a live consumer would be,
# and bench_telemetry publishing the paper scenario every tick. Needs root (ip netns). Wall times
# depend on what else the machine runs; the CPU-time columns much less (docs/performance.md).
#
#   bench/bench_telemetry.sh [BUILD_DIR] [bench_telemetry options, e.g. --repeats 5]
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$repo/build}"
[[ $# -gt 0 ]] && shift
bench="$build/bench/bench_telemetry"
[[ -x "$bench" ]] || { echo "no $bench: cmake --build $build --target bench_telemetry" >&2; exit 1; }
sink_bin=$(ls "$repo"/.venv/lib/python3*/site-packages/bin/lcm-sink | head -n1)
url='udpm://239.255.76.67:7667?ttl=0'
source "$repo/scripts/netns.sh"

ns="duav-bench-$$"
work="$(mktemp -d)"
listener_pid=""
cleanup() {
  if [[ -n "$listener_pid" ]]; then
    kill "$listener_pid" 2>/dev/null || true
    wait "$listener_pid" 2>/dev/null || true
  fi
  netns_down "$ns"
  rm -rf "$work"
}
trap cleanup EXIT
netns_up "$ns"

# A live consumer that keeps nothing, as lcm-spy would be: the publisher pays for delivery.
ip netns exec "$ns" "$sink_bin" --lcm-url="$url" >/dev/null &
listener_pid=$!
sleep 0.5
cd "$repo"
listener_cpu() { awk '{ printf "%.2f", ($14 + $15) / '"$(getconf CLK_TCK)"' }' "/proc/$listener_pid/stat"; }
cpu_before=$(listener_cpu)
ip netns exec "$ns" "$bench" --config "$repo/configs/sim_fsmfc.yaml" --lcm-url "$url" \
  --log-dir "$work" "$@"
# The listener is another process on the same (2-core) machine: what it spends receiving is
# CPU that the run's threads cannot use, and part of what the bus costs the wall time.
echo "listening lcm-sink: $(awk -v a="$cpu_before" -v b="$(listener_cpu)" 'BEGIN { printf "%.2f", b - a }') s of CPU over all runs"
