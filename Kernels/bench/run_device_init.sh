#!/usr/bin/env bash
# Issue 15 on a GPU machine (through the `device` tool): InitialApproximation by part (march,
# collided source, media guess), this tree against an earlier one in the same run, and the CUDA
# tests of the code paths it touches.
#   bash Kernels/bench/run_device_init.sh [BEFORE_KERNELS_DIR] [ROUNDS]
# BEFORE_KERNELS_DIR: the Kernels/ folder of the earlier tree (e.g. from
#   `git archive <commit> Kernels | tar -x -C device-before`, left untracked so that it travels);
# without it only this tree is built and timed. Results land in $OUT (or ./device-out).
set -uo pipefail
OUT=${OUT:-device-out}
mkdir -p "$OUT"
BEFORE=${1:-}
ROUNDS=${2:-2}
GEN=""
command -v ninja >/dev/null && GEN="-G Ninja"
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader; nproc;
  grep -m1 "model name" /proc/cpuinfo; } > "$OUT/machine.txt" 2>&1
cat "$OUT/machine.txt"
build() { # src dir, build dir, targets
  cmake -S "$1" -B "$2" $GEN -DCMAKE_BUILD_TYPE=Release -DRTE_ENABLE_CUDA=ON -DRTE_ENABLE_OPENCL=OFF \
    -DCMAKE_CUDA_ARCHITECTURES=90 > "$2.cfg.log" 2>&1 &&
  cmake --build "$2" -j"$(nproc)" --target $3 > "$2.build.log" 2>&1 || { tail -30 "$2.build.log"; return 1; }
}
T0=$(date +%s)
TESTS="rte_test_physics rte_test_hardcases rte_test_effects rte_test_backends rte_test_optical_depth rte_test_acceleration rte_test_near_light"
build Kernels /tmp/rte-after "rte_bench $TESTS" || exit 1
[ -n "$BEFORE" ] && { build "$BEFORE" /tmp/rte-before rte_bench || exit 1; }
echo "builds: $(( $(date +%s) - T0 )) s"
(cd /tmp/rte-after && RTE_REQUIRE_BACKENDS=CUDA timeout ${T_TESTS:-200} ctest -j4 --output-on-failure \
  -R "Physics.CUDA|HardCases.CUDA|Effects.CUDA|Backends.CUDA|OpticalDepth.CUDA|Acceleration.CUDA$|NearLight") \
  > "$OUT/ctest.log" 2>&1
grep -E "tests passed|Failed|Passed|Skipped|FAIL|Timeout" "$OUT/ctest.log"
for r in $(seq "$ROUNDS"); do
  for v in before after; do
    [ "$v" = before ] && [ -z "$BEFORE" ] && continue
    echo "== $v, round $r"
    timeout 150 /tmp/rte-$v/bench/rte_bench --backend CUDA --sizes ${SIZES:-128x128x64,256x256x256} \
      --iterations 20 --json "$OUT/bench-$v-$r.json" 2>&1 | grep -E "Initial|^CUDA  "
  done
done 2>&1 | tee "$OUT/compare.log"
if command -v nsys >/dev/null; then
  timeout 120 nsys profile -o /tmp/rte-init --force-overwrite true --stats=false \
    /tmp/rte-after/bench/rte_bench --backend CUDA --sizes 128x128x64 --iterations 5 --json /tmp/x.json > /dev/null 2>&1
  nsys stats -r cuda_gpu_kern_sum,cuda_gpu_mem_time_sum,cuda_api_sum /tmp/rte-init.nsys-rep 2>&1 | head -80 > "$OUT/nsys.txt"
else
  echo "nsys: not on this machine" > "$OUT/nsys.txt"
fi
