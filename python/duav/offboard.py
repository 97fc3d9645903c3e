"""Write a duav controller in Python (controller.type: external, docs/offboard.md).

duav publishes a ``controller_input_t`` on a channel every control tick and waits for a
``controller_output_t`` answering that tick. This module does the LCM part: give it a function
``update(inp) -> tau_u`` (or a class with ``update`` and optionally ``reset``) and call ``run``::

    from duav.offboard import serve

    def update(inp):                      # inp: duav.controller_input_t
        return -2.0 * (inp.z_mm - inp.z_d_mm)

    serve(update)

When duav starts the controller (``controller.external.command``) it passes the URL and channel
in ``DUAV_CONTROLLER_LCM_URL`` and ``DUAV_CONTROLLER_CHANNEL``; started by hand, give them (or
use the defaults, LCM's default URL and ``DUAV_CONTROL``).

The rules of the protocol are kept here so that ``update`` never sees them: the ping (tick -1)
is answered without calling ``update``; a tick already answered (duav resends while it waits) is
answered again with the same reply; ``reset`` is called at tick 0. ``update`` may return a float
(tau_u, us) or a ``Reply`` carrying telemetry fields as in gains_t.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Union

import lcm

from duav.controller_input_t import controller_input_t
from duav.controller_output_t import controller_output_t

DEFAULT_CHANNEL = "DUAV_CONTROL"
NAN = float("nan")

__all__ = ["Reply", "Server", "serve", "controller_input_t", "controller_output_t"]


@dataclass
class Reply:
    """tau_u with optional telemetry (as gains_t; NaN = not given)."""
    tau_u_us: float
    sigma: float = NAN
    kp: float = NAN
    ki: float = NAN
    kd: float = NAN
    integral: float = NAN
    k: float = NAN
    delta: float = NAN
    mu_k: List[float] = field(default_factory=lambda: [NAN] * 3)
    mu_delta: List[float] = field(default_factory=lambda: [NAN] * 3)
    tau_v_mm_s2: float = NAN


def _encode(tick: int, reply: Union[float, Reply]) -> bytes:
    if not isinstance(reply, Reply):
        reply = Reply(float(reply))
    msg = controller_output_t()
    msg.utime = int(time.monotonic() * 1e6)
    msg.tick = tick
    msg.tau_u_us = float(reply.tau_u_us)
    msg.sigma, msg.kp, msg.ki, msg.kd = reply.sigma, reply.kp, reply.ki, reply.kd
    msg.integral, msg.k, msg.delta = reply.integral, reply.k, reply.delta
    msg.mu_k, msg.mu_delta = list(reply.mu_k), list(reply.mu_delta)
    msg.tau_v_mm_s2 = reply.tau_v_mm_s2
    return msg.encode()


class Server:
    """Answers duav's controller_input_t with update(inp). controller: a callable, or an object
    with update(inp) and optionally reset(). bus: an lcm.LCM of the caller's (e.g. memq:// in a
    test) instead of one at lcm_url."""

    def __init__(self, controller, lcm_url: Optional[str] = None,
                 channel: Optional[str] = None, bus: Optional[lcm.LCM] = None):
        if callable(controller) and not hasattr(controller, "update"):
            self._update: Callable = controller
            self._reset: Optional[Callable] = None
        else:
            self._update = controller.update
            self._reset = getattr(controller, "reset", None)
        url = lcm_url or os.environ.get("DUAV_CONTROLLER_LCM_URL") or None
        self.channel = channel or os.environ.get("DUAV_CONTROLLER_CHANNEL") or DEFAULT_CHANNEL
        self.reply_channel = self.channel + "_REPLY"
        self._lcm = bus if bus is not None else (lcm.LCM(url) if url else lcm.LCM())
        self._last_tick: Optional[int] = None
        self._last_reply = b""
        self.ticks = 0  # update() calls so far
        self._lcm.subscribe(self.channel, self._on_input)

    def _on_input(self, _channel: str, data: bytes) -> None:
        inp = controller_input_t.decode(data)
        if inp.tick < 0:  # the ping: contact only, no state changes
            self._lcm.publish(self.reply_channel, _encode(inp.tick, 0.0))
            return
        if inp.tick != self._last_tick:
            if inp.tick == 0 and self._reset is not None:
                self._reset()
            self._last_reply = _encode(inp.tick, self._update(inp))
            self._last_tick = inp.tick
            self.ticks += 1
        self._lcm.publish(self.reply_channel, self._last_reply)

    def handle(self, timeout_s: Optional[float] = None) -> bool:
        """Handles one message (waiting up to timeout_s; None = forever). False on timeout."""
        if timeout_s is None:
            self._lcm.handle()
            return True
        return self._lcm.handle_timeout(max(0, int(math.ceil(timeout_s * 1000)))) > 0

    def run(self) -> None:
        """Serves until the process is stopped (duav sends SIGTERM after the run)."""
        while True:
            self._lcm.handle()


def serve(controller, lcm_url: Optional[str] = None, channel: Optional[str] = None) -> None:
    """Server(controller, lcm_url, channel).run()."""
    Server(controller, lcm_url, channel).run()
