"""An external controller (docs/offboard.md) that misbehaves on purpose, on raw LCM (not
duav.offboard, which would not let it): tau_u = -2 (z - z_d), except

  bad      tick 100: first a reply for tick 105, then the right one
           tick 200: first a status_t on the reply channel (another type), then the right one
           tick 300: tau_u NaN;  tick 400: tau_u 1e7 (out of range);  tick 500: tau_u +inf
  silent   no reply from tick SILENT_FROM on (the process stays alive)
  exit     exits with status 3 at tick SILENT_FROM

Usage: misbehaving_controller.py MODE [SILENT_FROM]; URL and channel from the environment duav
sets (DUAV_CONTROLLER_LCM_URL, DUAV_CONTROLLER_CHANNEL).
"""
import math
import os
import sys

import lcm

from duav import controller_input_t, controller_output_t, status_t

MODE = sys.argv[1]
SILENT_FROM = int(sys.argv[2]) if len(sys.argv) > 2 else 500
CHANNEL = os.environ["DUAV_CONTROLLER_CHANNEL"]
REPLY = CHANNEL + "_REPLY"
bus = lcm.LCM(os.environ["DUAV_CONTROLLER_LCM_URL"])


def reply(tick, tau_u):
    out = controller_output_t()
    out.tick = tick
    out.tau_u_us = tau_u
    nan = float("nan")
    out.sigma = out.kp = out.ki = out.kd = out.integral = out.k = out.delta = nan
    out.mu_k = [nan] * 3
    out.mu_delta = [nan] * 3
    out.tau_v_mm_s2 = nan
    bus.publish(REPLY, out.encode())


def on_input(_channel, data):
    inp = controller_input_t.decode(data)
    tau_u = -2.0 * (inp.z_mm - inp.z_d_mm)
    if inp.tick >= SILENT_FROM and MODE == "silent":
        return
    if inp.tick >= SILENT_FROM and MODE == "exit":
        os._exit(3)
    if MODE == "bad":
        if inp.tick == 100:
            reply(105, 55.0)
        elif inp.tick == 200:
            other = status_t()
            other.phase_name = other.message = "not a reply"
            bus.publish(REPLY, other.encode())
        elif inp.tick in (300, 400, 500):
            tau_u = {300: math.nan, 400: 1.0e7, 500: math.inf}[inp.tick]
    reply(inp.tick, tau_u)


bus.subscribe(CHANNEL, on_input)
while True:
    bus.handle()
