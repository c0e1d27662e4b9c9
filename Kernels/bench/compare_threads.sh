#!/usr/bin/env bash
# The CPU backend's two thread implementations against each other (issue 18): builds the core
# twice (RTE_THREADS=Pool and OpenMP, Kernels only), then alternates rte_bench (128x128x64, 40
# iterations) and rte_accel_bench (a099) between them in one run, and prints the medians.
#   bash Kernels/bench/compare_threads.sh [OUTDIR]   (default docs/benchmarks/threads)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUTDIR=${1:-docs/benchmarks/threads}
mkdir -p "$OUTDIR"
for v in Pool OpenMP; do
  cmake -S Kernels -B "/tmp/rte-threads-$v" -DCMAKE_BUILD_TYPE=Release -DRTE_ENABLE_CUDA=OFF \
    -DRTE_ENABLE_OPENCL=OFF -DRTE_THREADS=$v > /dev/null
  cmake --build "/tmp/rte-threads-$v" -j"$(nproc)" --target rte_bench rte_accel_bench > /dev/null
done
name() { [ "$1" = Pool ] && echo pool || echo omp; }
for r in 1 2 3 4 5; do
  for v in Pool OpenMP; do
    "/tmp/rte-threads-$v/bench/rte_bench" --backend CPU --sizes 128x128x64 --iterations 40 \
      --threads "$(nproc)" --json "$OUTDIR/tp_$(name $v)_$r.json" > /dev/null
  done
done
for r in 1 2 3; do
  for v in Pool OpenMP; do
    "/tmp/rte-threads-$v/bench/rte_accel_bench" --backend CPU --scenes a099 \
      --json "$OUTDIR/ac_$(name $v)_$r.json" > /dev/null
  done
done
/usr/bin/python3 Kernels/bench/threads_table.py "$OUTDIR"
