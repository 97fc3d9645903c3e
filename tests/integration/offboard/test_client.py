"""duav.offboard (python/duav/offboard.py) in one process on memq://: the protocol rules it keeps
so that update() never sees them (docs/offboard.md, "Protocol")."""
from __future__ import annotations

import math

import lcm
import pytest


@pytest.fixture()
def offboard():
    import duav.offboard
    return duav.offboard


class Recorder:
    def __init__(self):
        self.updates, self.resets = [], 0

    def reset(self):
        self.resets += 1

    def update(self, inp):
        self.updates.append(inp.tick)
        return inp.z_mm * 10.0


def test_ping_resends_and_reset_are_handled_for_update(offboard):
    bus = lcm.LCM("memq://")
    controller = Recorder()
    server = offboard.Server(controller, channel="T", bus=bus)  # memq: one process, one instance
    replies = []
    bus.subscribe("T_REPLY", lambda _c, data: replies.append(offboard.controller_output_t.decode(data)))

    def send(tick, z_mm=1.5):  # publish, then deliver everything queued (input, then reply)
        msg = offboard.controller_input_t()
        msg.tick, msg.z_mm = tick, z_mm
        bus.publish("T", msg.encode())
        while bus.handle_timeout(0) > 0:
            pass

    send(-1)                       # the ping: answered, no update, no reset
    send(0)                        # tick 0: reset, then update
    send(0, z_mm=99.0)             # resent: the same reply again, no second update
    send(1, z_mm=2.0)
    assert controller.updates == [0, 1]
    assert controller.resets == 1
    assert [r.tick for r in replies] == [-1, 0, 0, 1]
    assert [r.tau_u_us for r in replies] == [0.0, 15.0, 15.0, 20.0]
    assert math.isnan(replies[1].kp) and math.isnan(replies[1].mu_k[2])


def test_a_reply_carries_its_telemetry(offboard):
    bus = lcm.LCM("memq://")
    server = offboard.Server(lambda inp: offboard.Reply(-3.5, kp=2.0, mu_k=[0.1, 0.2, 0.7]),
                             channel="U", bus=bus)
    got = []
    bus.subscribe("U_REPLY", lambda _c, data: got.append(offboard.controller_output_t.decode(data)))
    msg = offboard.controller_input_t()
    msg.tick = 4
    bus.publish("U", msg.encode())
    while bus.handle_timeout(0) > 0:
        pass
    assert len(got) == 1 and got[0].tick == 4 and got[0].tau_u_us == -3.5
    assert got[0].kp == 2.0 and list(got[0].mu_k) == [0.1, 0.2, 0.7] and math.isnan(got[0].ki)
