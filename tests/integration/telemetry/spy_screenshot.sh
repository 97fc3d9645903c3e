#!/usr/bin/env bash
# Makes docs/img/lcm-spy.png: lcm-spy (scripts/lcm-spy, with the duav types jar) under Xvfb,
# watching a --realtime duav_run, all inside a private network namespace so that the multicast
# never leaves it. Needs root (ip netns), Xvfb and ImageMagick.
#
#   tests/integration/telemetry/spy_screenshot.sh BUILD_DIR [OUTPUT.png]
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
build="$(cd "${1:?usage: $0 BUILD_DIR [OUTPUT.png]}" && pwd)"
output="${2:-$repo/docs/img/lcm-spy.png}"
url='udpm://239.255.76.67:7667?ttl=0'
source "$repo/scripts/netns.sh"
ns="duav-spy-$$"
display=":$((90 + $$ % 9))"
work="$(mktemp -d)"
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
  netns_down "$ns"
  rm -rf "$work"
}
trap cleanup EXIT

netns_up "$ns"
in_ns() { ip netns exec "$ns" "$@"; }

# Background programs are started with ip netns exec itself (it execs them), so that $! is the
# program's own pid and cleanup can stop it.
ip netns exec "$ns" Xvfb "$display" -screen 0 1280x800x24 -nolisten tcp >"$work/xvfb.log" 2>&1 &
pids+=($!)
sleep 1
DISPLAY="$display" DUAV_LCMTYPES_JAR="$build/lcmtypes/duav_lcmtypes.jar" \
  ip netns exec "$ns" "$repo/scripts/lcm-spy" --lcm-url="$url" >"$work/spy.log" 2>&1 &
pids+=($!)
# The JVM starts, scans the class path for LCM types, then subscribes.
for _ in $(seq 100); do
  grep -q "LCM types" "$work/spy.log" 2>/dev/null && break
  sleep 0.2
done
sleep 2

ip netns exec "$ns" "$build/apps/duav_run" --config "$repo/configs/sim_fsmfc.yaml" --output "$work/run" \
  --duration 60 --realtime --quiet --lcm-url "$url" --set telemetry.rate_hz=100 &
pids+=($!)
sleep 6
mkdir -p "$(dirname "$output")"
# Without a window manager every window opens at the top left, so the channel table and one
# channel's viewer are captured one after the other and put side by side.
window_geometry() {  # NAME_REGEX -> WIDTHxHEIGHT+X+Y of the first top-level window so named
  DISPLAY="$display" in_ns xwininfo -root -tree |
    awk -v re="$1" '$0 ~ re && match($0, /[0-9]+x[0-9]+\+[0-9]+\+[0-9]+/) {
      print substr($0, RSTART, RLENGTH); exit }'
}
table="$(window_geometry '"LCM Spy')"
[[ -n "$table" ]] || { echo "no lcm-spy window" >&2; DISPLAY="$display" in_ns xwininfo -root -tree >&2; exit 1; }
DISPLAY="$display" in_ns import -window root -crop "$table" +repage "$work/table.png"
# Rows are sorted by channel: COMMAND, GAINS, RUN_INFO, STATE, STATUS; open DUAV_STATE (4th).
DISPLAY="$display" in_ns java "$repo/tests/integration/telemetry/XClick.java" 80 75
sleep 6
viewer="$(window_geometry '"DUAV_STATE')"
[[ -n "$viewer" ]] || { echo "no viewer window" >&2; DISPLAY="$display" in_ns xwininfo -root -tree >&2; exit 1; }
DISPLAY="$display" in_ns import -window root -crop "$viewer" +repage "$work/viewer.png"
convert "$work/table.png" -size 8x1 xc:'#303030' "$work/viewer.png" -background '#303030' \
  +append "$output"
grep -q "Found [1-9][0-9]* LCM types" "$work/spy.log" || {
  echo "lcm-spy found no LCM types:" >&2
  cat "$work/spy.log" >&2
  exit 1
}
grep "LCM types" "$work/spy.log"
echo "wrote $output"
