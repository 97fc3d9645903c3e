#!/usr/bin/env bash
# Everything a fresh machine needs to pass the whole test suite: install, build warnings-clean,
# run every test with ctest, then run the unit tests again under AddressSanitizer and UBSan.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/setup.sh

DUAV_BUILD_DIR=build bash scripts/build.sh -DDUAV_WERROR=ON
(cd build && ctest --output-on-failure -j 2 --timeout 300)

DUAV_BUILD_DIR=build-asan DUAV_BUILD_TYPE=RelWithDebInfo bash scripts/build.sh \
  -DDUAV_WERROR=ON -DDUAV_SANITIZE=ON -DDUAV_BUILD_BENCH=OFF
(cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
  LSAN_OPTIONS="suppressions=$here/tests/lsan.supp" \
  ctest --output-on-failure -j 2 --timeout 600 -L unit)
