"""Fixtures of the external-controller tests (docs/offboard.md): duav_run with a controller in
another process over LCM, inside a private network namespace (udpm, ttl=0) as the telemetry
tests make it.

Paths come from the environment CTest sets (tests/offboard.cmake); run by hand, set them too:
    DUAV_RUN=build/apps/duav_run DUAV_EMULATOR=build/apps/duav_emulator \
    DUAV_LCMTYPES_PYTHON=build/lcmtypes/python .venv/bin/python -m pytest tests/integration/offboard
"""
from __future__ import annotations

import importlib.util
import os
import pathlib
import sys
from typing import Iterator

import pytest

HERE = pathlib.Path(__file__).resolve().parent
SOURCE_DIR = HERE.parents[2]
CONFIGS = SOURCE_DIR / "configs"
EXAMPLES = SOURCE_DIR / "examples"
sys.path.insert(0, str(SOURCE_DIR / "tests" / "integration" / "rig"))  # rigtest


def _load(name: str, path: pathlib.Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


# The telemetry tests' namespace: only lo, multicast routed over it.
_telemetry = _load("telemetry_conftest", SOURCE_DIR / "tests" / "integration" / "telemetry" / "conftest.py")
BUS_URL = _telemetry.BUS_URL
# The rig tests' settings (100 Hz, quick landing, no telemetry bus) and device processes.
rig = _load("rig_conftest", SOURCE_DIR / "tests" / "integration" / "rig" / "conftest.py")


def _existing(env_name: str, default: pathlib.Path) -> pathlib.Path:
    path = pathlib.Path(os.environ.get(env_name) or default)
    if not path.exists():
        pytest.fail(f"{path} does not exist: build the project first or set {env_name}")
    return path


@pytest.fixture(scope="session")
def duav_run() -> pathlib.Path:
    return _existing("DUAV_RUN", SOURCE_DIR / "build" / "apps" / "duav_run")


@pytest.fixture(scope="session")
def emulator_exe() -> pathlib.Path:
    return _existing("DUAV_EMULATOR", SOURCE_DIR / "build" / "apps" / "duav_emulator")


@pytest.fixture(scope="session")
def python_path(tmp_path_factory) -> str:
    """PYTHONPATH under which `duav` holds both the generated LCM types and python/duav/*.py,
    as the installed package does (issue 16): one folder of links to both."""
    generated = _existing("DUAV_LCMTYPES_PYTHON", SOURCE_DIR / "build" / "lcmtypes" / "python")
    root = tmp_path_factory.mktemp("pythonpath")
    package = root / "duav"
    package.mkdir()
    for source in list((generated / "duav").glob("*.py")) + list((SOURCE_DIR / "python" / "duav").glob("*.py")):
        link = package / source.name
        if not link.exists():
            link.symlink_to(source)
    return str(root)


@pytest.fixture()
def ns() -> Iterator:
    with _telemetry.network_namespace(multicast_route=True) as namespace:
        yield namespace
