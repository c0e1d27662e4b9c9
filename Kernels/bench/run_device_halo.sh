#!/usr/bin/env bash
# On a GPU machine (through the `device` tool): build the core, run its tests on every backend
# (logs), then the halo-exchange benchmark of the slab decomposition on the GPU and the CPU.
#   bash Kernels/bench/run_device_halo.sh [cuda sizes] [cpu sizes] [tolerance]
set -uo pipefail
OUT=${OUT:-device-out}
mkdir -p "$OUT"
SIZES=${1:-128x128x64,256x256x256,512x512x512}
CPU_SIZES=${2:-128x128x64}
TOL=${3:-1e-5}
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv > "$OUT/machine.txt" 2>&1
nproc >> "$OUT/machine.txt"
GEN=""
command -v ninja >/dev/null && GEN="-G Ninja"
cmake -S Kernels -B /tmp/rte-build $GEN -DCMAKE_BUILD_TYPE=Release -DRTE_ENABLE_CUDA=ON \
  -DRTE_ENABLE_OPENCL=ON -DCMAKE_CUDA_ARCHITECTURES=90 > /tmp/configure.log 2>&1 || { tail -30 /tmp/configure.log; exit 1; }
cmake --build /tmp/rte-build -j"$(nproc)" > /tmp/build.log 2>&1 || { tail -40 /tmp/build.log; exit 1; }
(cd /tmp/rte-build && ctest --output-on-failure -j4) > "$OUT/ctest.log" 2>&1
grep -E "tests passed|Failed|\(Failed\)|Skipped" "$OUT/ctest.log"
for b in CUDA OpenCL; do
  /tmp/rte-build/tests/rte_test_hardcases $b > /tmp/hard_$b.log 2>&1; echo "hard cases $b: rc $?"
  /tmp/rte-build/tests/rte_test_random_scenes $b 200 > /tmp/random_$b.log 2>&1; echo "random scenes $b: rc $?"
done
cat /tmp/hard_*.log /tmp/random_*.log > "$OUT/backend_tests.log"
tail -1 /tmp/random_CUDA.log
/tmp/rte-build/bench/rte_halo_bench --backend CUDA --sizes "$SIZES" --slabs 1,2,4 \
  --periods 1,2,4,8,16 --tolerance "$TOL" --json "$OUT/halo_cuda.json" 2>&1 | tee "$OUT/halo_cuda.log"
/tmp/rte-build/bench/rte_halo_bench --backend CPU --sizes "$CPU_SIZES" --slabs 1,2,4 \
  --periods 1,2,4,8,16 --tolerance "$TOL" --threads "$(nproc)" --json "$OUT/halo_cpu.json" 2>&1 | tee "$OUT/halo_cpu.log"
# Several GPUs (issue 9): one slab per GPU, the same sizes, slab counts up to the GPU count.
GPUS=$(nvidia-smi -L 2>/dev/null | wc -l)
if [ "$GPUS" -ge 2 ]; then
  SLABS=1,2; [ "$GPUS" -ge 4 ] && SLABS=1,2,4
  /tmp/rte-build/bench/rte_halo_bench --backend CUDA --spread-gpus --sizes "$SIZES" --slabs "$SLABS" \
    --periods 1,2,4,8,16 --tolerance "$TOL" --json "$OUT/halo_multigpu.json" 2>&1 | tee "$OUT/halo_multigpu.log"
fi
