#!/usr/bin/env bash
# Builds (incrementally) and runs the whole test suite: GoogleTest and pytest, through ctest.
# Tests on the Blender data read PROBEFIELD_DATA (default ../shared/data); without it they skip with
# a message, except under CI (CI set and not "false"/"0"; .ci/run sets it), where they fail.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
ctest --test-dir build --output-on-failure -j "$(nproc)"
