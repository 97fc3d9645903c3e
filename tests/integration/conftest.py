"""Shared fixtures for the integration tests: where the built programs and the sources are."""
import os
import pathlib

import pytest

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[2]


def _program(env_name: str, fallback: str) -> pathlib.Path:
    path = pathlib.Path(os.environ.get(env_name, SOURCE_DIR / "build" / fallback))
    if not path.exists():
        pytest.fail(f"{path} does not exist: build the project first (scripts/build.sh) or set {env_name}")
    return path


@pytest.fixture(scope="session")
def duav_run() -> pathlib.Path:
    return _program("DUAV_RUN", "apps/duav_run")


@pytest.fixture(scope="session")
def source_dir() -> pathlib.Path:
    return SOURCE_DIR
