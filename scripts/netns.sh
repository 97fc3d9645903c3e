# Sourced, not run: a private network namespace for an LCM bus (docs/telemetry.md, "A private
# bus"). Its loopback is up with multicast routed over it, so that udpm:// with ttl=0 works inside
# and no packet can leave it. Needs root (ip netns).
#   source "$repo/scripts/netns.sh"
#   netns_up NAME       create it (fails if NAME exists)
#   ip netns exec NAME CMD...   run CMD inside it (it execs CMD: $! of a background one is CMD's pid)
#   netns_down NAME     delete it; quiet when it is gone already (for an EXIT trap)
netns_up() {
  ip netns add "$1"
  ip netns exec "$1" ip link set lo up
  ip netns exec "$1" ip link set lo multicast on
  ip netns exec "$1" ip route add 224.0.0.0/4 dev lo
}
netns_down() {
  ip netns del "$1" 2>/dev/null || true
}
