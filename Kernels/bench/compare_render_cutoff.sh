#!/usr/bin/env bash
# The render's ray cut-off (RTE_RENDER_MIN_TRANSMITTANCE, physics/Lattice.h): the current value
# against 1e-6 (the value before 2026-12-18), rte_bench's cloud render on the CPU backend,
# alternated in one run. Builds two copies of Kernels/ (CPU only) under $WORK.
#   bash Kernels/bench/compare_render_cutoff.sh [OUTDIR] [REPEATS]
set -euo pipefail
HERE=$(cd "$(dirname "$0")/../.." && pwd)
OUT=${1:-$HERE/docs/benchmarks/render_cutoff}
REPEATS=${2:-3}
WORK=${WORK:-$(mktemp -d)}
mkdir -p "$OUT"
for v in old new; do
  rm -rf "$WORK/$v" && cp -r "$HERE/Kernels" "$WORK/$v"
done
sed -i 's/#define RTE_RENDER_MIN_TRANSMITTANCE .*/#define RTE_RENDER_MIN_TRANSMITTANCE 1.0e-6f/' \
  "$WORK/old/include/rte/physics/Lattice.h"
for v in old new; do
  grep -h "define RTE_RENDER_MIN_TRANSMITTANCE" "$WORK/$v/include/rte/physics/Lattice.h"
  cmake -S "$WORK/$v" -B "$WORK/$v/b" -DCMAKE_BUILD_TYPE=Release -DRTE_ENABLE_CUDA=OFF \
    -DRTE_ENABLE_OPENCL=OFF > /dev/null
  cmake --build "$WORK/$v/b" --target rte_bench -j"$(nproc)" > /dev/null
done
for rep in $(seq 1 "$REPEATS"); do
  for v in old new; do
    "$WORK/$v/b/bench/rte_bench" --backend CPU --sizes 64x64x32,128x128x64 --iterations 5 \
      --render 512x512 --json "$OUT/${v}_$rep.json" > "$OUT/${v}_$rep.txt" 2>&1
  done
done
python3 - "$OUT" "$REPEATS" <<'PY'
import json, statistics, sys
out, n = sys.argv[1], int(sys.argv[2])
for v, label in (("old", "1e-6"), ("new", "current")):
    runs = [json.load(open("%s/%s_%d.json" % (out, v, r)))["runs"] for r in range(1, n + 1)]
    for i in range(len(runs[0])):
        ms = [r[i]["render_ms"] for r in runs]
        print("cut-off %-8s size %d: render ms median %.1f (runs %s)" % (label, i, statistics.median(ms),
              ", ".join("%.1f" % m for m in ms)))
PY
