#!/usr/bin/env bash
# Refreshes the Vega-Lite bundle that `probefield report` inlines into its HTML (third_party/vega).
# Takes the prebuilt UMD files from the npm registry packages at the pinned versions below and
# records their checksums; the build embeds the committed files, so building needs no network.
# Usage: scripts/update-vega.sh            (re-fetch the pinned versions, rewrite SHA256SUMS)
#        scripts/update-vega.sh --check    (fetch and verify the committed files are those packages')
set -euo pipefail
VEGA=6.4.0 VEGA_LITE=6.5.0 VEGA_EMBED=7.3.0
here=$(cd "$(dirname "$0")/.." && pwd)
dst=$here/third_party/vega
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$tmp"
npm pack --silent "vega@$VEGA" "vega-lite@$VEGA_LITE" "vega-embed@$VEGA_EMBED" >/dev/null
for p in vega-$VEGA vega-lite-$VEGA_LITE vega-embed-$VEGA_EMBED; do mkdir "$p" && tar xzf "$p.tgz" -C "$p"; done
mkdir out
cp vega-$VEGA/package/build/vega.min.js out/
cp vega-lite-$VEGA_LITE/package/build/vega-lite.min.js out/
cp vega-embed-$VEGA_EMBED/package/build/vega-embed.min.js out/
cp vega-$VEGA/package/LICENSE out/LICENSE.vega
cp vega-lite-$VEGA_LITE/package/LICENSE out/LICENSE.vega-lite
cp vega-embed-$VEGA_EMBED/package/LICENSE out/LICENSE.vega-embed
(cd out && sha256sum vega.min.js vega-lite.min.js vega-embed.min.js > SHA256SUMS)
if [ "${1:-}" = "--check" ]; then
  (cd "$dst" && sha256sum -c "$tmp/out/SHA256SUMS")
  exit 0
fi
cp out/* "$dst/"
echo "vega $VEGA, vega-lite $VEGA_LITE, vega-embed $VEGA_EMBED -> $dst"
