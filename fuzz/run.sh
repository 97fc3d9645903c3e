#!/usr/bin/env bash
# Builds one libFuzzer target of fuzz/CMakeLists.txt with clang, AddressSanitizer and UBSan, and
# runs it from its seed corpus for SECONDS of fuzzing or RUNS inputs, whichever ends first. Any
# sanitizer report, failed property, uncaught exception or input slower than 10 s (a hang) fails
# with a crash file in the build directory and a non-zero exit.
#   fuzz/run.sh decoder [SECONDS (default 0: no limit)] [RUNS (default 10 million)]
#       the protocol's receive path (fuzz_decoder.c: decoder, COBS, device)
#   fuzz/run.sh config [SECONDS (default 600)] [RUNS (default 100 million)]
#       the config loader (fuzz_config.cpp)
# ctest fuzz.config runs `config 5` on the build tests/fuzz.cmake made ($DUAV_FUZZ_BUILD with
# DUAV_FUZZ_PREBUILT=1); otherwise the target is configured and built in $DUAV_FUZZ_BUILD
# (default build-fuzz/).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
target="${1:?usage: fuzz/run.sh decoder|config [SECONDS] [RUNS]}"
build="${DUAV_FUZZ_BUILD:-$here/build-fuzz}"
# Per target: the default time and input budget, the longest input, and the seed generator.
case "$target" in
  decoder)
    # max_len 512: several frames plus garbage; the decoder's state never depends on more.
    seconds="${2:-0}" runs="${3:-10000000}" max_len=512
    make_seeds=(python3 "$here/fuzz/make_seeds.py" "$build/decoder_seeds")
    passed="no sanitizer report, no property violation" ;;
  config)
    seconds="${2:-600}" runs="${3:-100000000}" max_len=4096
    make_seeds=(python3 "$here/fuzz/make_config_seeds.py" "$here" "$build/config_seeds")
    passed="no sanitizer report, no exception but ConfigError, no property violation" ;;
  *)
    echo "fuzz/run.sh: unknown target '$target' (decoder or config)" >&2
    exit 2 ;;
esac
exe="fuzz_$target"

if [[ ! -x "$build/$exe" || -z "${DUAV_FUZZ_PREBUILT:-}" ]]; then
  launcher=()
  if command -v ccache >/dev/null; then
    launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  fi
  cmake -S "$here/fuzz" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang \
    "${launcher[@]}" >/dev/null
  cmake --build "$build" --target "$exe" >/dev/null
fi
mkdir -p "$build/${target}_corpus" "$build/${target}_seeds"
"${make_seeds[@]}"

cd "$build"
set +e
UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 ASAN_OPTIONS=abort_on_error=1 \
  "./$exe" -max_total_time="$seconds" -runs="$runs" -max_len="$max_len" -timeout=10 \
  -rss_limit_mb=2048 -print_final_stats=1 "${target}_corpus" "${target}_seeds" >"$exe.log" 2>&1
status=$?
set -e
grep -E "^(Done|stat::number_of_executed_units|==|SUMMARY)|ERROR|what\(\)" "$exe.log" || true
if [[ $status -ne 0 ]]; then
  echo "$exe FAILED (exit $status); see $build/$exe.log" >&2
  exit "$status"
fi
echo "$exe: $passed"
