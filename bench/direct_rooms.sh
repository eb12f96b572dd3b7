#!/usr/bin/env bash
# The 512x256 direct-light checks of issue [7] on the rooms of bench/room_gltf.py:
#   bench/direct_rooms.sh PROBEFIELD OUTDIR [SCENE...] (default: window_room slanted five_squares)
# Per scene: simulate 7x7 probes (9x9 for five_squares) over [-250,250]^2 at z = 0, 512x256, 16 spp,
# 8 held-out probes; build; compare `lights --json` with the truth (bench/lights_vs_truth.py); eval
# the non-uniform and the uniform field on the held-out probes. Existing captures are reused.
set -euo pipefail
pf=$(realpath "$1"); out=$2; shift 2
scenes=("$@"); [ ${#scenes[@]} -eq 0 ] && scenes=(window_room slanted five_squares)
here=$(dirname "$(realpath "$0")")
mkdir -p "$out"
for s in "${scenes[@]}"; do
  d=$out/$s; n=7; [ "$s" = five_squares ] && n=9
  python3 "$here/room_gltf.py" "$s" "$out/$s.gltf"
  [ -f "$d/manifest.json" ] || "$pf" simulate "$out/$s.gltf" --grid ${n}x$n --stage=-250,250,-250,250 --height 0 \
      --size 512x256 --heldout 8 --spp 16 --seed 7 -o "$d" > /dev/null
  "$pf" build "$d/manifest.json" -o "$out/$s.pfield" > "$out/$s.build.log" 2>&1
  "$pf" lights "$out/$s.pfield" --json > "$out/$s.lights.json"
  echo "== $s"
  python3 "$here/lights_vs_truth.py" "$out/$s.lights.json" "$out/$s.truth.json"
  for f in nonuniform uniform; do
    src=$out/$s.pfield; [ $f = uniform ] && src=$d/manifest.json
    "$pf" eval "$src" --field $f --heldout "$d/heldout.json" --json > "$out/$s.eval.$f.json"
    python3 -c "import json,sys; m=json.load(open(sys.argv[1]))['mean']; f=lambda v: 'n/a' if v is None else f'{v:.4f}'; print(f'  {sys.argv[2]:>10}: total {f(m[\"total\"])} direct {f(m[\"direct\"])} indirect {f(m[\"indirect\"])}')" "$out/$s.eval.$f.json" $f
  done
  echo "  $(grep -o '[0-9]* direct part = [0-9.]*% of the raw probe bytes' "$out/$s.build.log")"
done
