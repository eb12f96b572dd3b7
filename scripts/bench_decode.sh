#!/usr/bin/env bash
# Decode throughput of OpenImageIO's own oiiotool on the same probe files probefield_bench reads
# (BM_DecodeProbes), in the same unit: decoded float RGB bytes per second. One oiiotool process reads
# every file (--printstats forces all pixels to be decoded, -n skips writing); the time of a run on one
# file is subtracted so process start-up does not count.
#   scripts/bench_decode.sh [DATA_DIR]   (default ../shared/data)
set -euo pipefail
data=${1:-${PROBEFIELD_DATA:-$(dirname "$0")/../../shared/data}}
files=("$data"/two_lights/probes/*.exr)
args=()
for f in "${files[@]}"; do args+=("$f" --printstats); done
t() { local s e; s=$(date +%s.%N); "$@" > /dev/null; e=$(date +%s.%N); python3 -c "print($e-$s)"; }
best_all=1e9; best_one=1e9
for _ in 1 2 3; do
  a=$(t oiiotool -n "${args[@]}"); o=$(t oiiotool -n "${files[0]}" --printstats)
  best_all=$(python3 -c "print(min($best_all,$a))"); best_one=$(python3 -c "print(min($best_one,$o))")
done
python3 - "$best_all" "$best_one" "${#files[@]}" <<'PY'
import sys
a, o, n = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
per = (a - o) / (n - 1)
mb = 256 * 128 * 12 / 1e6
print(f"oiiotool: {n} probes in {a:.3f} s (one probe {o:.3f} s): {per*1000:.2f} ms per probe, "
      f"{mb/per:.1f} MB/s decoded float RGB (best of 3, start-up subtracted)")
PY
