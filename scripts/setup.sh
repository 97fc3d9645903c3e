#!/usr/bin/env bash
# Installs everything duav needs on a fresh Debian 12 machine (run as root) and
# creates the project's Python environment in .venv. Safe to run repeatedly.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"

apt_packages=(
  build-essential cmake ninja-build pkg-config
  libsundials-dev libeigen3-dev libyaml-cpp-dev libboost-program-options-dev
  libgtest-dev libgmock-dev libglib2.0-0 libglib2.0-dev nlohmann-json3-dev libbenchmark-dev
  clang clang-format libclang-rt-14-dev
  iproute2 xvfb x11-apps imagemagick
  default-jdk-headless
  gcc-avr avr-libc binutils-avr simavr libsimavr-dev libelf-dev
  python3-venv
  slurm-wlm munge parallel
)
missing=()
for p in "${apt_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

if [[ ! -x .venv/bin/python ]]; then
  python3 -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -r requirements.txt
# The duav Python package (pyproject.toml: the LCM types, duav.lcmlog, duav-plot), editable so
# that python/duav/ is imported in place. Its build needs setuptools and lcm-gen, both already in
# .venv, hence no isolated build environment (and no download).
.venv/bin/python -m pip install -q --no-build-isolation -e .
