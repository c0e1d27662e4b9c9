#!/usr/bin/env bash
# Issue 14 on a GPU machine (through the `device` tool): build the solver core (no ParaView),
# run the acceleration and backend tests, and rte_accel_bench on the CPU backend (all cores) and
# on CUDA (the acceleration through the generic host path, forced: Auto leaves it off there).
#   bash Kernels/bench/run_device_accel.sh build|cpu|cuda [scenes]
# Results land in $OUT (or ./device-out); the build goes to build-device/ (kept between calls).
set -uo pipefail
OUT=${OUT:-device-out}
mkdir -p "$OUT"
B=build-device
STEP=${1:-build}
case "$STEP" in
  build)
    { nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv; nvcc --version | tail -2; nproc; } \
      > "$OUT/machine.txt" 2>&1
    cat "$OUT/machine.txt"
    GEN=""
    command -v ninja >/dev/null && GEN="-G Ninja"
    cmake -S Kernels -B $B $GEN -DCMAKE_BUILD_TYPE=Release -DRTE_ENABLE_CUDA=ON -DRTE_ENABLE_OPENCL=ON \
      -DCMAKE_CUDA_ARCHITECTURES=90 > "$OUT/configure.log" 2>&1 || { tail -30 "$OUT/configure.log"; exit 1; }
    cmake --build $B -j"$(nproc)" > "$OUT/build.log" 2>&1 || { tail -40 "$OUT/build.log"; exit 1; }
    (cd $B && RTE_REQUIRE_BACKENDS=CUDA ctest --output-on-failure -R "Acceleration|HardCases|Backends.CUDA") \
      > "$OUT/ctest.log" 2>&1
    grep -E "tests passed|Failed|Passed|Skipped|FAIL|accelerated vs" "$OUT/ctest.log"
    $B/tests/rte_test_backends CUDA > "$OUT/backends_cuda.log" 2>&1
    grep -E "vs CPU|FAIL" "$OUT/backends_cuda.log"
    ;;
  cpu|cuda)
    BACKEND=CPU
    [ "$STEP" = cuda ] && BACKEND=CUDA
    SCENES=${2:-a050,a090,a099,a100,cloud}
    $B/bench/rte_accel_bench --backend $BACKEND --scenes "$SCENES" --json "$OUT/accel_$STEP.json" 2>&1 \
      | tee "$OUT/accel_$STEP.log"
    ;;
esac
