#!/usr/bin/env bash
# Installs the Debian packages probefield builds and tests with. Idempotent: apt-get skips what is there.
#   --with-blender  also Debian's blender (3.4, ~300 MB with its libraries), for the tests of the
#                   Blender rig (python/tests/test_blender.py); .ci/run passes it, the README does not.
set -euo pipefail
PKGS=(cmake g++ ninja-build pkg-config
  libopenimageio-dev libimath-dev openimageio-tools python3-openimageio
  libopencv-core-dev libopencv-imgproc-dev libopencv-photo-dev libopencv-features2d-dev
  libopencv-calib3d-dev libopencv-imgcodecs-dev libcgal-dev libembree-dev libtbb-dev libeigen3-dev
  libcli11-dev nlohmann-json3-dev libspdlog-dev libfmt-dev libtinygltf-dev pybind11-dev python3-dev
  python3-numpy python3-pytest libgtest-dev libgmock-dev libbenchmark-dev
  zlib1g-dev  # crc32 for the PNG chunk check before OpenImageIO (src/io/image_sniff.cpp)
  libcpp-httplib-dev  # `probefield serve` (src/view/probe_server.cpp)
  chromium  # chromium: headless checks of the report and viewer pages (python/tests/test_report.py, test_viewer.py)
  ccache clang-14 libclang-rt-14-dev lld)  # scripts/sanitize.sh: ASan/UBSan, libFuzzer, lld (docs/fuzzing.md)
[ "${1:-}" = "--with-blender" ] && PKGS+=(blender)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PKGS[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO=sudo
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
