#!/usr/bin/env bash
# Before and after, in one run (issue 18: "the benchmarks do not get slower"): builds the core
# (Kernels only, CPU backend) at two commits, then alternates between the two builds, 5 rounds:
#   rte_bench --sizes 128x128x64 --iterations 40 (the bare sweep and RunFCCIteration's loop);
#   rte_solve on a 64^3 medium, sigma_t 1, albedo 0.9, light off the lattice (the whole pipeline:
#     ray march, collided source, near-light scattering, diffusion guess, accelerated iteration);
#   rte_solve on a 64^3 sphere (sigma_t 5, g 0.8, in sigma_t 0.5), the light inside it.
# Prints the medians and their ratio (after / before) and writes them to OUTDIR/summary.json.
#   bash Kernels/bench/compare_commits.sh BEFORE [AFTER] [OUTDIR]
#   (AFTER defaults to HEAD, OUTDIR to docs/benchmarks/compare-BEFORE-AFTER)
set -euo pipefail
cd "$(dirname "$0")/../.."
BEFORE=$(git rev-parse --short "${1:?usage: compare_commits.sh BEFORE [AFTER] [OUTDIR]}")
AFTER=$(git rev-parse --short "${2:-HEAD}")
OUTDIR=${3:-docs/benchmarks/compare-$BEFORE-$AFTER}
mkdir -p "$OUTDIR"
WORK=$(mktemp -d /tmp/rte-compare-XXXX)
for c in "$BEFORE" "$AFTER"; do
  git worktree add -f -q "$WORK/src-$c" "$c"
  cmake -S "$WORK/src-$c/Kernels" -B "$WORK/build-$c" -DCMAKE_BUILD_TYPE=Release \
    -DRTE_ENABLE_CUDA=OFF -DRTE_ENABLE_OPENCL=OFF > /dev/null
  cmake --build "$WORK/build-$c" -j"$(nproc)" --target rte_bench rte_solve > /dev/null
done
/usr/bin/python3 - "$WORK" <<'PY'
import numpy as np, sys
n = 64
w = sys.argv[1]
x = np.indices((n, n, n)).reshape(3, -1)[::-1]  # x fastest
np.concatenate([np.full(n**3, 1.0), np.full(n**3, 0.9), np.zeros(n**3)]).astype(np.float32).tofile(w + "/homog.f32")
r = np.sqrt(((x - 32) ** 2).sum(0))
np.concatenate([np.where(r < 16, 5.0, 0.5), np.full(n**3, 0.95), np.where(r < 16, 0.8, 0.0)]).astype(np.float32).tofile(w + "/sphere.f32")
PY
for r in 1 2 3 4 5; do
  for c in "$BEFORE" "$AFTER"; do
    B="$WORK/build-$c/bench"
    "$B/rte_bench" --backend CPU --sizes 128x128x64 --iterations 40 --json "$OUTDIR/bench_${c}_$r.json" > /dev/null
    "$B/rte_solve" --dims 64 64 64 --medium "$WORK/homog.f32" --light 32.3 32.1 31.7 \
      --json "$OUTDIR/homog_${c}_$r.json" > /dev/null
    "$B/rte_solve" --dims 64 64 64 --medium "$WORK/sphere.f32" --light 30.5 33.2 31.1 \
      --json "$OUTDIR/sphere_${c}_$r.json" > /dev/null
  done
done
for c in "$BEFORE" "$AFTER"; do git worktree remove --force "$WORK/src-$c"; done
rm -rf "$WORK"
/usr/bin/python3 - "$OUTDIR" "$BEFORE" "$AFTER" "$(nproc)" <<'PY'
import json, glob, statistics, sys, platform
out, before, after, cores = sys.argv[1:]
def load(kind, c):
    return [json.load(open(f)) for f in sorted(glob.glob("%s/%s_%s_*.json" % (out, kind, c)))]
rows = []
def add(label, b, a):
    mb, ma = statistics.median(b), statistics.median(a)
    rows.append({"measure": label, "before": mb, "after": ma, "ratio": ma / mb,
                 "before_all": b, "after_all": a})
sb, sa = load("bench", before), load("bench", after)
for k in [k for k in sb[0]["runs"][0] if k.endswith("_ms")]:
    add("rte_bench 128x128x64 " + k, [d["runs"][0][k] for d in sb], [d["runs"][0][k] for d in sa])
for scene in ("homog", "sphere"):
    b, a = load(scene, before), load(scene, after)
    for k in ("initial_seconds", "iteration_seconds", "seconds"):
        add("rte_solve %s %s" % (scene, k), [d[k] for d in b], [d[k] for d in a])
    its_b = sorted({d["iterations"] for d in b}); its_a = sorted({d["iterations"] for d in a})
    rows.append({"measure": "rte_solve %s iterations" % scene, "before": its_b, "after": its_a})
summary = {"before": before, "after": after, "machine": platform.node(), "cores": int(cores),
           "backend": "CPU", "rounds": len(sb), "rows": rows}
json.dump(summary, open(out + "/summary.json", "w"), indent=1)
print("before %s, after %s; CPU backend, %s cores; medians of %d alternating rounds" % (before, after, cores, len(sb)))
for r in rows:
    if "ratio" in r:
        print("%-46s %10.4g %10.4g  after/before %.3f" % (r["measure"], r["before"], r["after"], r["ratio"]))
    else:
        print("%-46s %10s %10s" % (r["measure"], r["before"], r["after"]))
PY
