#!/usr/bin/env bash
# Builds probefield with clang 14 under AddressSanitizer + UndefinedBehaviorSanitizer (and libFuzzer's
# coverage hooks, so the same build serves the fuzz targets) into build-sanitize/, then runs
#   1. the C++ unit tests and the CLI's bad-input tests (scripts/sanitize-tests.txt says what is left
#      out and why: renders, scene tests, Python and the browser test stay in the normal suite),
#   2. a smoke run of every fuzz target on its committed corpus (FUZZ_SECONDS, default 10 s each).
# halt_on_error=1 and leak checking on; scripts/sanitizer.supp holds the few suppressions, each for an
# uninstrumented Debian library. docs/fuzzing.md describes the set-up and the long fuzz runs.
#   scripts/sanitize.sh            build + tests + fuzz smoke
#   scripts/sanitize.sh --no-fuzz  build + tests only
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
dir=build-sanitize
fuzz=1
[ "${1:-}" = "--no-fuzz" ] && fuzz=0
launcher=()
command -v ccache > /dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
if [ ! -f $dir/build.ninja ]; then
  # -O1 -g1: line tables for the reports, a quarter of the compile time of -O2 -g.
  cmake -S . -B $dir -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" "${launcher[@]}" \
    -DPROBEFIELD_SANITIZE=address,undefined -DPROBEFIELD_FUZZ=ON \
    -DPROBEFIELD_BUILD_BENCH=OFF -DPROBEFIELD_BUILD_PYTHON=OFF > /dev/null
fi
cmake --build $dir -j "$(nproc)" --target probefield probefield_tests probefield_fuzz

supp=$root/scripts/sanitizer.supp
export ASAN_OPTIONS=halt_on_error=1:abort_on_error=0:detect_leaks=1:detect_stack_use_after_return=1:strict_string_checks=1:check_initialization_order=1
export LSAN_OPTIONS=suppressions=$supp:print_suppressions=0
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1:suppressions=$supp
# The tests run the sanitized CLI too (PROBEFIELD_CLI is the build's own executable); its reports go
# to stderr, which the bad-input tests check is one line, and its exit code is not 1: both fail.

# gtest negative filter: one pattern a line, '#' comments (the reasons).
filter=$(grep -v '^\s*#' scripts/sanitize-tests.txt | grep -v '^\s*$' | paste -sd: -)
start=$(date +%s)
pids=()
shards=$(nproc)
for ((i = 0; i < shards; ++i)); do
  GTEST_TOTAL_SHARDS=$shards GTEST_SHARD_INDEX=$i PROBEFIELD_SOURCE_DIR=$root \
    $dir/probefield_tests --gtest_filter="-$filter" --gtest_brief=1 > $dir/tests.$i.log 2>&1 &
  pids+=($!)
done
status=0
for ((i = 0; i < shards; ++i)); do
  if ! wait "${pids[$i]}"; then
    status=1
    echo "sanitize: test shard $i failed:" >&2
    tail -n 60 $dir/tests.$i.log >&2
  fi
done
ran=$(cat $dir/tests.*.log | grep -c '^\[       OK \]\|^\[  SKIPPED \]' || true)
echo "sanitize: unit + CLI tests under ASan+UBSan: $(( $(date +%s) - start )) s, status $status"
[ $status -eq 0 ] || exit 1

[ $fuzz -eq 1 ] || exit 0
./scripts/fuzz.sh smoke "${FUZZ_SECONDS:-10}"
