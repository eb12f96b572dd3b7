#!/usr/bin/env bash
# Builds probefield with clang 14 under AddressSanitizer + UndefinedBehaviorSanitizer (and libFuzzer's
# coverage hooks, so the same build serves the fuzz targets) into build-sanitize/, then runs
#   1. the C++ unit tests and the CLI's bad-input tests (scripts/sanitize-tests.txt says what is left
#      out and why: renders, scene tests and heavy numeric loops stay in the normal suite, as do
#      Python and the browser test),
#   2. a smoke run of every fuzz target on its committed corpus (FUZZ_SECONDS, default 10 s each).
# halt_on_error=1 and leak checking on; scripts/sanitizer.supp holds the few suppressions, each for an
# uninstrumented Debian library. docs/fuzzing.md describes the set-up and the long fuzz runs;
# docs/benchmarks.md its cost in .ci/run.
#   scripts/sanitize.sh            build + tests + fuzz smoke
#   scripts/sanitize.sh --no-fuzz  build + tests only
#   scripts/sanitize.sh --build    build only
# SANITIZE_DIR (default build-sanitize) names the build folder (a fresh one measures a cold build).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
dir=${SANITIZE_DIR:-build-sanitize}
fuzz=1 tests=1
[ "${1:-}" = "--no-fuzz" ] && fuzz=0
[ "${1:-}" = "--build" ] && fuzz=0 tests=0
launcher=()
command -v ccache > /dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
# Test files none of whose tests run here (sanitize-tests.txt): not compiled.
skip_files="render_test.cpp;scene_registry_test.cpp;direct_simulate_test.cpp;hdr_realistic_test.cpp"
t0=$(date +%s)
if [ ! -f $dir/build.ninja ]; then
  # The cold build is most of this stage's cost on CI (no ccache there), so:
  #   -O1 -g1          line tables for the reports, a quarter of the compile time of -O2 -g;
  #   unity build      16 files a compile: the heavy headers (nlohmann/json, CLI11, fmt, spdlog, TBB,
  #                    Eigen) parsed and their templates instantiated once per batch, not per file;
  #   lld              links the eight sanitized executables in seconds;
  #   only the library, the CLI, probefield_tests (minus skip_files) and the fuzz targets
  #                    (no benchmarks, no Python module).
  cmake -S . -B $dir -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" "${launcher[@]}" \
    -DCMAKE_UNITY_BUILD=ON -DCMAKE_UNITY_BUILD_BATCH_SIZE=16 -DCMAKE_EXE_LINKER_FLAGS=-fuse-ld=lld \
    -DPROBEFIELD_SANITIZE=address,undefined -DPROBEFIELD_FUZZ=ON -DPROBEFIELD_TEST_EXCLUDE="$skip_files" \
    -DPROBEFIELD_BUILD_BENCH=OFF -DPROBEFIELD_BUILD_PYTHON=OFF > /dev/null
fi
cmake --build $dir -j "$(nproc)" --target probefield probefield_tests probefield_fuzz
echo "sanitize: build: $(( $(date +%s) - t0 )) s"
[ $tests -eq 1 ] || exit 0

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
    $dir/probefield_tests --gtest_filter="-$filter" > $dir/tests.$i.log 2>&1 &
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
ran=$(cat $dir/tests.*.log | grep -c '^\[       OK \]' || true)
echo "sanitize: $ran unit + CLI tests passed under ASan+UBSan: $(( $(date +%s) - start )) s, status $status"
[ $status -eq 0 ] || exit 1

if [ $fuzz -eq 1 ]; then
  FUZZ_DIR=$dir ./scripts/fuzz.sh smoke "${FUZZ_SECONDS:-10}"
fi
echo "sanitize: total $(( $(date +%s) - t0 )) s"
