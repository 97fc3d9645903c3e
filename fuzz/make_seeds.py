#!/usr/bin/env python3
"""Writes a seed corpus of valid frames (one per message type, plus a few multi-frame streams)
for fuzz/fuzz_decoder. The CRC is binascii.crc_hqx with init 0xFFFF, i.e. CRC-16/CCITT-FALSE,
an implementation independent of src/protocol."""
import binascii
import pathlib
import struct
import sys

VERSION = 1


def cobs(data: bytes) -> bytes:
    out, block = bytearray(), bytearray()
    for b in data:
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(b)
            if len(block) == 254:
                out += b"\xff" + block
                block = bytearray()
    out += bytes([len(block) + 1]) + block
    return bytes(out)


def frame(msg_type: int, seq: int, body: bytes) -> bytes:
    payload = struct.pack("<BBH", VERSION, msg_type, seq) + body
    payload += struct.pack("<H", binascii.crc_hqx(payload, 0xFFFF))
    return b"\x00" + cobs(payload) + b"\x00"


def main(out_dir: str) -> None:
    d = pathlib.Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    frames = {
        "hello": frame(0x01, 1, struct.pack("<I", 0xA1B2C3D4)),
        "arm": frame(0x02, 2, struct.pack("<HHHH", 100, 0, 1000, 2000)),
        "arm_slow": frame(0x02, 2, struct.pack("<HHHH", 50, 300, 1100, 1900)),
        "disarm": frame(0x03, 3, b""),
        "set_pwm": frame(0x04, 4, struct.pack("<H", 1600)),
        "heartbeat": frame(0x05, 5, b""),
        "device_info": frame(0x81, 6, struct.pack("<IBBBHHHH", 7, 1, 0, 10, 5000, 1000, 1000, 2000)),
        "telemetry": frame(0x82, 7, struct.pack("<HIHHHB", 4, 123456, 512, 100, 1580, 1)),
        "error": frame(0x83, 8, struct.pack("<BBH", 4, 0, 2)),
    }
    for name, data in frames.items():
        (d / name).write_bytes(data)
    flight = frames["hello"] + frames["arm"] + b"".join(
        frame(0x04, 10 + i, struct.pack("<H", 1500 + 10 * i)) for i in range(20))
    (d / "flight").write_bytes(flight)
    (d / "flight_with_gap").write_bytes(frames["arm"] + b"\x05" * 3 + frames["set_pwm"])


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "fuzz/seeds")
