#!/usr/bin/env bash
# Builds fuzz/fuzz_config (the config loader) with clang's libFuzzer, AddressSanitizer and UBSan,
# and runs it for SECONDS of fuzzing (default 600) or RUNS inputs, whichever ends first. Any
# sanitizer report, uncaught exception, failed property or input slower than 10 s (a hang) fails
# with a crash file in the build directory and a non-zero exit.
#   fuzz/run_config.sh [SECONDS] [RUNS]
# ctest fuzz.config runs it for a few seconds on the build tests/fuzz.cmake made ($DUAV_FUZZ_BUILD).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds="${1:-600}"
runs="${2:-100000000}"
build="${DUAV_FUZZ_BUILD:-$here/build-fuzz}"
if [[ ! -x "$build/fuzz_config" || -z "${DUAV_FUZZ_PREBUILT:-}" ]]; then
  launcher=()
  if command -v ccache >/dev/null; then
    launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  fi
  cmake -S "$here/fuzz" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang \
    "${launcher[@]}" >/dev/null
  cmake --build "$build" --target fuzz_config >/dev/null
fi
mkdir -p "$build/config_corpus" "$build/config_seeds"
python3 "$here/fuzz/make_config_seeds.py" "$here" "$build/config_seeds"

cd "$build"
set +e
UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 ASAN_OPTIONS=abort_on_error=1 \
  ./fuzz_config -max_total_time="$seconds" -runs="$runs" -max_len=4096 -timeout=10 \
  -rss_limit_mb=2048 -print_final_stats=1 config_corpus config_seeds >fuzz_config.log 2>&1
status=$?
set -e
grep -E "^(Done|stat::number_of_executed_units|==|SUMMARY)|ERROR|what\(\)" fuzz_config.log || true
if [[ $status -ne 0 ]]; then
  echo "fuzz_config FAILED (exit $status); see $build/fuzz_config.log" >&2
  exit "$status"
fi
echo "fuzz_config: no sanitizer report, no exception but ConfigError, no property violation"
