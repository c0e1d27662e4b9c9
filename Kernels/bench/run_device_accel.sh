#!/usr/bin/env bash
# Issues 14 and 15 on a GPU machine (through the `device` tool): build the solver core (no
# ParaView), run the GPU tests, the acceleration benchmark on CUDA (the correction solved on the
# device) and on the CPU backend (all cores) in the same run, and rte_bench (the bare sweep
# against the sweeps inside RunFCCIteration).
#   bash Kernels/bench/run_device_accel.sh build|tests|cuda|cpu|bench|all|lean|mini [scenes]
# Results land in $OUT (or ./device-out), at most 7 files; the build goes to build-device/ (kept
# between calls while the machine stays warm). Each step is bounded by `timeout` so that a slow
# step cannot take the others' results with it.
set -uo pipefail
OUT=${OUT:-device-out}
mkdir -p "$OUT"
B=build-device
STEP=${1:-all}
SUMMARY="$OUT/summary.log"
case "$STEP" in
  build)
    { nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.sm,clocks.max.mem --format=csv
      nvcc --version | tail -2; nproc; } > "$OUT/machine.txt" 2>&1
    cat "$OUT/machine.txt" | tee -a "$SUMMARY"
    GEN=""
    command -v ninja >/dev/null && GEN="-G Ninja"
    cmake -S Kernels -B $B $GEN -DCMAKE_BUILD_TYPE=Release -DRTE_ENABLE_CUDA=ON -DRTE_ENABLE_OPENCL=ON \
      -DCMAKE_CUDA_ARCHITECTURES=90 > "$OUT/build.log" 2>&1 || { tail -30 "$OUT/build.log"; exit 1; }
    # BUILD_TARGETS (optional): only these targets (a shorter build for a short lease)
    cmake --build $B -j"$(nproc)" ${BUILD_TARGETS:+--target $BUILD_TARGETS} >> "$OUT/build.log" 2>&1 \
      || { tail -40 "$OUT/build.log"; exit 1; }
    echo "build: ok" | tee -a "$SUMMARY"
    ;;
  tests)
    (cd $B && RTE_REQUIRE_BACKENDS=CUDA timeout ${T_TESTS:-200} ctest -j4 --output-on-failure \
      -R "Acceleration.CUDA|HardCases.CUDA|Backends.CUDA|Physics.CUDA|RandomScenes.CUDA|Effects.CUDA|OpticalDepth.CUDA") \
      > "$OUT/ctest.log" 2>&1
    grep -E "tests passed|Failed|Passed|Skipped|FAIL|Timeout" "$OUT/ctest.log" | tee -a "$SUMMARY"
    ;;
  cpu|cuda)
    BACKEND=CPU
    [ "$STEP" = cuda ] && BACKEND=CUDA
    SCENES=${2:-a050,a090,a099,a100,cloud}
    timeout ${T_ACCEL:-200} $B/bench/rte_accel_bench --backend $BACKEND --scenes "$SCENES" --json "$OUT/accel_$STEP.json" \
      2>&1 | tee -a "$SUMMARY"
    ;;
  bench)
    timeout ${T_BENCH:-150} $B/bench/rte_bench --backend CUDA --sizes ${2:-128x128x64,256x256x256,512x512x512} \
      --iterations 100 --json "$OUT/bench_cuda.json" 2>&1 | tee -a "$SUMMARY"
    ;;
  all)
    # one call of at most 600 s on a fresh machine: each step bounded (seconds)
    bash "$0" build || exit 1
    T_TESTS=100 bash "$0" tests
    T_ACCEL=80 bash "$0" cuda a050,a090,a099,a100,cloud
    T_ACCEL=100 bash "$0" cpu a050,a090,a099,a100
    T_BENCH=40 bash "$0" bench 128x128x64,256x256x256
    ;;
  mini)
    # the least that checks the CUDA code paths never run yet (device-side correction,
    # fixed-order residual): two test programs, no benchmark
    BUILD_TARGETS="rte_test_acceleration rte_test_physics rte_test_optical_depth" bash "$0" build || exit 1
    (cd $B && RTE_REQUIRE_BACKENDS=CUDA timeout ${T_TESTS:-150} ctest -j3 --output-on-failure \
      -R "Acceleration.CUDA|Physics.CUDA|OpticalDepth.CUDA") > "$OUT/ctest.log" 2>&1
    grep -E "tests passed|Failed|Passed|FAIL|bytes per point|iterations|reproducible" "$OUT/ctest.log" | head -60 | tee -a "$SUMMARY"
    ;;
  lean)
    # the least that shows the device-side correction: its tests, the CUDA benchmark against the
    # CPU's, and the bare sweep (rte_bench)
    BUILD_TARGETS="rte_test_acceleration rte_test_backends rte_test_hardcases rte_test_physics rte_test_optical_depth rte_accel_bench rte_bench" \
      bash "$0" build || exit 1
    (cd $B && RTE_REQUIRE_BACKENDS=CUDA timeout 150 ctest -j4 --output-on-failure \
      -R "Acceleration.CUDA|Backends.CUDA|HardCases.CUDA|Physics.CUDA|OpticalDepth.CUDA") > "$OUT/ctest.log" 2>&1
    grep -E "tests passed|Failed|Passed|FAIL|bytes per point|iterations" "$OUT/ctest.log" | head -60 | tee -a "$SUMMARY"
    T_ACCEL=80 bash "$0" cuda a050,a090,a099,a100,cloud
    T_ACCEL=90 bash "$0" cpu a099,a100
    T_BENCH=40 bash "$0" bench 128x128x64,256x256x256
    ;;
esac
