#!/usr/bin/env bash
# Configures and builds duav into build/ (or $DUAV_BUILD_DIR). Extra arguments go to CMake.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
build="${DUAV_BUILD_DIR:-build}"
jobs="${DUAV_JOBS:-$(nproc)}"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE="${DUAV_BUILD_TYPE:-Release}" "$@" >/dev/null
cmake --build "$build" -j "$jobs"
