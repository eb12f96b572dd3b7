#!/usr/bin/env bash
# Configures (once) and builds probefield in ./build (Release, Ninja). Incremental; uses ccache when
# it is installed.
set -euo pipefail
cd "$(dirname "$0")/.."
launcher=()
command -v ccache > /dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
# Under CI (CI set and not "false"/"0") every build is cold, so it is a unity build of 16 files a
# compile linked with lld: the heavy headers (nlohmann/json, CLI11, fmt, spdlog, TBB, Eigen, OpenCV)
# are parsed once per batch instead of once per file (docs/benchmarks.md, "clean-clone CI"). A
# developer's build stays per file, which rebuilds one file, not a batch, after an edit.
cold=()
case "${CI:-}" in
  "" | false | 0) ;;
  *) cold=(-DCMAKE_UNITY_BUILD=ON -DCMAKE_UNITY_BUILD_BATCH_SIZE=16 -DCMAKE_EXE_LINKER_FLAGS=-fuse-ld=lld
           -DCMAKE_SHARED_LINKER_FLAGS=-fuse-ld=lld -DCMAKE_MODULE_LINKER_FLAGS=-fuse-ld=lld) ;;
esac
if [ ! -f build/build.ninja ]; then
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" "${cold[@]}"
fi
cmake --build build -j "$(nproc)"
