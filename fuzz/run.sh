#!/usr/bin/env bash
# Builds fuzz/fuzz_decoder with clang's libFuzzer, AddressSanitizer and UBSan, and runs it for
# RUNS inputs (default 10 million). Any sanitizer report or failed property aborts with a crash
# file in the build directory and a non-zero exit.
#   fuzz/run.sh [RUNS] [JOBS]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
runs="${1:-10000000}"
build="${DUAV_FUZZ_BUILD:-$here/build-fuzz}"
mkdir -p "$build/corpus" "$build/seeds"

clang -std=c11 -g -O1 -fno-omit-frame-pointer \
  -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
  -Wall -Wextra -Werror -I"$here/include" \
  "$here/fuzz/fuzz_decoder.c" "$here/src/protocol/protocol.c" "$here/src/protocol/device.c" \
  -o "$build/fuzz_decoder"

python3 "$here/fuzz/make_seeds.py" "$build/seeds"

cd "$build"
# max_len 512: several frames plus garbage; the decoder's state never depends on more.
set +e
UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 ASAN_OPTIONS=abort_on_error=1 \
  ./fuzz_decoder -runs="$runs" -max_len=512 -print_final_stats=1 corpus seeds >fuzz.log 2>&1
status=$?
set -e
grep -E "^(Done|stat::|==|SUMMARY)|ERROR" fuzz.log || true
if [[ $status -ne 0 ]]; then
  echo "fuzz_decoder FAILED (exit $status); see $build/fuzz.log" >&2
  exit "$status"
fi
echo "fuzz_decoder: $runs inputs, no sanitizer report, no property violation"
