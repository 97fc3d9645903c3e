"""Publishes a probe on the bus until a logger's file shows it has received something: then the
logger is subscribed and the run can start without losing its first messages.

    probe_bus.py URL LOGFILE [TIMEOUT_S]     exit 0 when ready, 1 on timeout"""
import os
import sys
import time

import lcm

url, path = sys.argv[1], sys.argv[2]
timeout_s = float(sys.argv[3]) if len(sys.argv) > 3 else 10.0
bus = lcm.LCM(url)
deadline = time.monotonic() + timeout_s
while time.monotonic() < deadline:
    bus.publish("TEST_PROBE", b"probe")
    time.sleep(0.05)
    if os.path.exists(path) and os.path.getsize(path) > 0:  # lcm-logger flushes every 100 ms
        sys.exit(0)
sys.exit(1)
