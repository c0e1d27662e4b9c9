#!/usr/bin/env bash
# Build the solver core (no ParaView) on a GPU machine, run its tests and the benchmark.
# Used through the `device` tool: results land in $OUT (or ./device-out).
#   bash Kernels/bench/run_device.sh [sizes] [iterations]
# CTEST_REGEX limits the tests (default: all); when docs/accuracy/work holds the accuracy
# study's Monte Carlo files (carry it), the scene table is timed too (rte_scene_study).
set -uo pipefail
OUT=${OUT:-device-out}
mkdir -p "$OUT"
SIZES=${1:-128x128x64,256x256x256,512x512x512}
ITERS=${2:-50}
{
  nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.sm,clocks.max.mem --format=csv
  nvcc --version | tail -2
  nproc
} > "$OUT/machine.txt" 2>&1
cat "$OUT/machine.txt"
GEN=""
command -v ninja >/dev/null && GEN="-G Ninja"
cmake -S Kernels -B /tmp/rte-build $GEN -DCMAKE_BUILD_TYPE=Release -DRTE_ENABLE_CUDA=ON \
  -DRTE_ENABLE_OPENCL=ON -DCMAKE_CUDA_ARCHITECTURES=90 > "$OUT/configure.log" 2>&1 || { tail -30 "$OUT/configure.log"; exit 1; }
grep "RTE:" "$OUT/configure.log"
cmake --build /tmp/rte-build -j"$(nproc)" > "$OUT/build.log" 2>&1 || { tail -40 "$OUT/build.log"; exit 1; }
grep -E "registers|stack frame" "$OUT/build.log" | head -20
(cd /tmp/rte-build && RTE_REQUIRE_BACKENDS=CUDA,OpenCL ctest --output-on-failure -R "${CTEST_REGEX:-.}") > "$OUT/ctest.log" 2>&1
grep -E "tests passed|Failed|Passed|Skipped|vs CPU|FAIL" "$OUT/ctest.log"
/tmp/rte-build/tests/rte_test_backends CUDA > "$OUT/backends_cuda.log" 2>&1
/tmp/rte-build/tests/rte_test_backends OpenCL > "$OUT/backends_opencl.log" 2>&1
/tmp/rte-build/tests/rte_test_physics CUDA > "$OUT/physics_cuda.log" 2>&1
tail -3 "$OUT/physics_cuda.log"
/tmp/rte-build/bench/rte_bench --backend all --sizes "$SIZES" --iterations "$ITERS" \
  --max-cpu-points 2e7 --json "$OUT/bench.json" 2>&1 | tee "$OUT/bench.log"
if [ -d docs/accuracy/work ]; then
  for b in CUDA CPU; do
    /tmp/rte-build/bench/rte_scene_study --work docs/accuracy/work --backend $b --repeat 3 \
      --json "$OUT/scenes_$(echo $b | tr A-Z a-z).json" 2>&1 | tee "$OUT/scenes_$(echo $b | tr A-Z a-z).log"
  done
fi
