#!/usr/bin/env bash
# Refreshes the three.js files that `probefield view` inlines into its page (third_party/three): the
# ES module build (three.module.js and the three.core.js it imports) and OrbitControls, from the npm
# registry package at the pinned version below, with their checksums. The build embeds the committed
# files, so building needs no network.
# Usage: scripts/update-three.sh            (re-fetch the pinned version, rewrite SHA256SUMS)
#        scripts/update-three.sh --check    (fetch and verify the committed files are that package's)
set -euo pipefail
THREE=0.187.0
here=$(cd "$(dirname "$0")/.." && pwd)
dst=$here/third_party/three
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$tmp"
npm pack --silent "three@$THREE" >/dev/null
mkdir pkg && tar xzf "three-$THREE.tgz" -C pkg
mkdir out
cp pkg/package/build/three.core.js pkg/package/build/three.module.js out/
cp pkg/package/examples/jsm/controls/OrbitControls.js out/
cp pkg/package/LICENSE out/LICENSE
(cd out && sha256sum three.core.js three.module.js OrbitControls.js > SHA256SUMS)
if [ "${1:-}" = "--check" ]; then
  (cd "$dst" && sha256sum -c "$tmp/out/SHA256SUMS")
  exit 0
fi
mkdir -p "$dst"
cp out/* "$dst/"
echo "three $THREE -> $dst"
