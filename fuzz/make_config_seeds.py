#!/usr/bin/env python3
"""Writes the seed corpus of fuzz/fuzz_config.cpp: every config in configs/ as YAML text (mode
byte 0x00), and a few inputs for its tree generator (odd mode byte, fixed bytes so that the seeds
are the same on every run)."""
import hashlib
import pathlib
import sys


def main(source_dir: str, out_dir: str) -> None:
    src = pathlib.Path(source_dir)
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for cfg in sorted((src / "configs").rglob("*.yaml")):
        name = "raw_" + str(cfg.relative_to(src / "configs")).replace("/", "_")
        (out / name).write_bytes(b"\x00" + cfg.read_bytes())
    for i in range(8):
        body = b"".join(hashlib.sha256(f"duav-{i}-{k}".encode()).digest() for k in range(8))
        (out / f"tree_{i}").write_bytes(b"\x01" + body)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
