"""Fixtures of the telemetry integration tests: the built programs, the LCM tools, and private
network namespaces so that no multicast ever reaches a real network.

Paths come from the environment CTest sets (tests/telemetry.cmake); run by hand, set them too:
    DUAV_RUN=build/apps/duav_run DUAV_LCMTYPES_JAR=build/lcmtypes/duav_lcmtypes.jar \
    .venv/bin/python -m pytest tests/integration/telemetry
The duav Python package (LCM types, duav.lcmlog) is the one installed in .venv (scripts/setup.sh).
"""
from __future__ import annotations

import contextlib
import os
import pathlib
import secrets
import subprocess
import sys
from typing import Iterator, List

import pytest

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[3]
SITE_PACKAGES = next((SOURCE_DIR / ".venv" / "lib").glob("python3*/site-packages"))

# udpm inside a namespace; ttl=0 so that even a misrouted packet stays on this host.
BUS_URL = "udpm://239.255.76.67:7667?ttl=0"


def _existing(env_name: str, default: pathlib.Path) -> pathlib.Path:
    path = pathlib.Path(os.environ.get(env_name) or default)
    if not path.exists():
        pytest.fail(f"{path} does not exist: build the project first or set {env_name}")
    return path


@pytest.fixture(scope="session")
def duav_run() -> pathlib.Path:
    return _existing("DUAV_RUN", SOURCE_DIR / "build" / "apps" / "duav_run")


@pytest.fixture(scope="session")
def lcm_bin() -> pathlib.Path:
    """The LCM tools as native programs. The wheel's .venv/bin/lcm-logger is a Python wrapper:
    a signal to the wrapper does not reach the logger, which then never flushes its last
    messages."""
    return _existing("DUAV_LCM_BIN", SITE_PACKAGES / "bin")


@pytest.fixture(scope="session")
def types_jar() -> pathlib.Path:
    return _existing("DUAV_LCMTYPES_JAR", SOURCE_DIR / "build" / "lcmtypes" / "duav_lcmtypes.jar")


@pytest.fixture(scope="session")
def lcm_jar() -> pathlib.Path:
    return _existing("DUAV_LCM_JAR", SITE_PACKAGES / "share" / "java" / "lcm.jar")


@pytest.fixture(scope="session")
def configs_dir() -> pathlib.Path:
    return _existing("DUAV_CONFIGS", SOURCE_DIR / "configs")


@pytest.fixture(scope="session")
def sim_config(configs_dir) -> pathlib.Path:
    """The paper's scenario with F-SMFC (section 4)."""
    return _existing("DUAV_TELEMETRY_CONFIG", configs_dir / "sim_fsmfc.yaml")


class Namespace:
    def __init__(self, name: str):
        self.name = name

    def cmd(self, argv: List[str]) -> List[str]:
        """argv run inside the namespace (ip netns exec execs it: the pid is the program's)."""
        return ["ip", "netns", "exec", self.name] + [str(a) for a in argv]


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True)


@contextlib.contextmanager
def network_namespace(multicast_route: bool) -> Iterator[Namespace]:
    """A fresh network namespace holding only lo (up). multicast_route: lo carries multicast
    and 224.0.0.0/4 is routed over it, so udpm works; otherwise LCM has no route at all."""
    name = f"duav-tel-{os.getpid()}-{secrets.token_hex(3)}"
    created = _ip("netns", "add", name)
    if created.returncode != 0:
        pytest.fail(
            f"cannot create the network namespace {name} ({created.stderr.strip()}). The LCM "
            "bus tests need root (or CAP_SYS_ADMIN) and iproute2: they run LCM's udpm multicast "
            "inside a private namespace so that no packet can reach a real network.")
    try:
        steps = [["link", "set", "lo", "up"]]
        if multicast_route:
            steps += [["link", "set", "lo", "multicast", "on"],
                      ["route", "add", "224.0.0.0/4", "dev", "lo"]]
        for step in steps:
            done = _ip("netns", "exec", name, "ip", *step)
            if done.returncode != 0:
                pytest.fail(f"ip {' '.join(step)} in {name} failed: {done.stderr.strip()}")
        yield Namespace(name)
    finally:
        _ip("netns", "del", name)


@pytest.fixture()
def bus_namespace() -> Iterator[Namespace]:
    with network_namespace(multicast_route=True) as ns:
        yield ns


@pytest.fixture()
def routeless_namespace() -> Iterator[Namespace]:
    with network_namespace(multicast_route=False) as ns:
        yield ns
