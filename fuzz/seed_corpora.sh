#!/usr/bin/env bash
# Seeds fuzz/corpus/<target>/ from the shipped data and the bad-input generator
# (src/testing/bad_inputs.cpp, run through BadInputMatrix.* with PROBEFIELD_BAD_INPUTS set).
# Re-run when a format changes (.pfield version 2, the response file); then minimise with
#   build-sanitize/probefield_fuzz_T -merge=1 fuzz/corpus/T.new fuzz/corpus/T
# Needs build-sanitize (scripts/sanitize.sh) and PROBEFIELD_DATA (default ../shared/data).
set -euo pipefail
cd "$(dirname "$0")/.."
data=${PROBEFIELD_DATA:-../shared/data}/two_lights
gen=$(mktemp -d)
trap 'rm -rf "$gen"' EXIT
# Any build of the tests generates the same cases (the normal build is faster than the sanitized one).
PROBEFIELD_BAD_INPUTS=$gen ASAN_OPTIONS=detect_leaks=0 ${PROBEFIELD_TESTS:-build-sanitize/probefield_tests} \
  --gtest_filter='BadInputMatrix.*' --gtest_brief=1 > /dev/null || true
c=fuzz/corpus
mkdir -p $c/manifest $c/bracket $c/response $c/pfield $c/gltf $c/probe

# manifest: shipped manifests, then every generated manifest and positions file that is JSON text.
cp "$data/manifest.json" $c/manifest/two_lights_manifest.json
cp "$data/heldout.json" $c/manifest/two_lights_heldout.json
for f in "$gen"/capture/*/manifest.json "$gen"/capture/*/positions.json "$gen"/capture/*/heldout.json; do
  [ -s "$f" ] && cp "$f" $c/manifest/"$(basename "$(dirname "$f")")".json
done
# bracket: manifests over the images the target holds in memory (b0-b2.png 8-bit, b16.png, probe.exr).
cat > $c/bracket/three_brackets.json <<'J'
{"units": "mm", "probes": [
 {"id": "a", "position": [0, 0, 0], "brackets": [{"image": "b0.png", "exposure": 0.25}, {"image": "b1.png", "exposure": 1}, {"image": "b2.png", "exposure": 4}]},
 {"id": "b", "position": [100, 0, 0], "brackets": [{"image": "b0.png", "exposure": 0.25}, {"image": "b2.png", "exposure": 4}]}]}
J
cat > $c/bracket/mixed_hdr.json <<'J'
{"units": "mm", "probes": [
 {"id": "a", "position": [0, 0, 0], "brackets": [{"image": "b0.png", "exposure": 0.5}, {"image": "b1.png", "exposure": 2}]},
 {"id": "h", "position": [0, 100, 0], "image": "probe.exr"}]}
J
cat > $c/bracket/sixteen_bit.json <<'J'
{"units": "mm", "probes": [
 {"id": "a", "position": [0, 0, 0], "brackets": [{"image": "b16.png", "exposure": 0.5}, {"image": "b16.png", "exposure": 2}]},
 {"id": "b", "position": [0, 100, 0], "brackets": [{"image": "b1.png", "exposure": 0.5}, {"image": "b16.png", "exposure": 2}]}]}
J
# response: the generated response files.
for f in "$gen"/capture/response_*/response.json; do
  [ -s "$f" ] && cp "$f" $c/response/"$(basename "$(dirname "$f")")".json
done
printf '%s\n' '{"type": "camera-response", "bits": 8, "knots": [0, 64, 128, 255], "log_exposure": {"r": [-6, -1, 0, 1.5], "g": [-6, -1, 0, 1.5], "b": [-6, -1, 0, 1.5]}}' \
  > $c/response/good_8bit.json
# pfield: the good file `build` wrote, and a few damaged ones.
cp "$gen"/pfield/good.pfield $c/pfield/good.pfield
for f in "$gen"/pfield/cases/pfield_payload_huge_*/field.pfield; do
  cp "$f" $c/pfield/"$(basename "$(dirname "$f")")".pfield
done
# gltf: the generated scenes, and the shipped scene with the first 4 kB of its buffer.
for f in "$gen"/capture/gltf_*/scene.gltf; do
  [ -s "$f" ] && cp "$f" $c/gltf/"$(basename "$(dirname "$f")")".gltf
done
{ sed 's/"uri" : "scene.bin"/"uri" : "b.bin"/' "$data/relight/scene.gltf"; printf '\n--bin--\n'; head -c 4096 "$data/relight/scene.bin"; } \
  > $c/gltf/two_lights_relight.gltf
# probe: first byte = format (0 exr, 1 hdr, 2 png, 3 tif, 4 jpg) + 5 x projection (0 equirect, 1 angular).
one() {  # one <first byte> <name> <oiiotool args...>
  local b=$1 name=$2
  shift 2
  oiiotool "$@" -o "$gen/p.${name##*.}"
  { printf "\\x$(printf %02x "$b")"; cat "$gen/p.${name##*.}"; } > $c/probe/$name
}
one 0 equirect.exr --pattern fill:top=1,1,1:bottom=0.1,0.2,0.3 32x16 3 -d half
one 5 angular.exr --pattern fill:top=1,1,1:bottom=0.1,0.2,0.3 16x16 3 -d half
one 0 alpha.exr --pattern constant:color=0.5,0.5,0.5,1 32x16 4 -d float
one 1 equirect.hdr --pattern fill:top=2,2,2:bottom=0.1,0.2,0.3 32x16 3
one 2 grey_alpha.png --pattern fill:top=1,1:bottom=0,1 32x16 2 -d uint8
one 3 sixteen.tif --pattern fill:top=1,1,1:bottom=0,0,0 32x16 3 -d uint16
one 4 equirect.jpg --pattern fill:top=1,1,1:bottom=0,0,0 32x16 3 -d uint8
du -sh $c/*
