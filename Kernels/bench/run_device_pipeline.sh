#!/usr/bin/env bash
# Issue 15 on a GPU machine (through the `device` tool): rte_pipeline_bench (scene -> converged
# image, light moves -> updated image, per stage) on CUDA, this tree against an earlier one
# alternated in the same run, and the CUDA tests of the code paths the change touches.
#   bash Kernels/bench/run_device_pipeline.sh [BEFORE_KERNELS_DIR] [ROUNDS]
# BEFORE_KERNELS_DIR: the Kernels/ folder of the earlier tree (e.g. from
#   `git archive <commit> Kernels | tar -x -C device-before`, left untracked so that it travels);
# without it only this tree is built and timed. SIZES (default 128x128x64) and TESTS_RE choose
# more; SKIP_TESTS=1 runs the benchmark only. Results land in $OUT (or ./device-out).
set -uo pipefail
OUT=${OUT:-device-out}
mkdir -p "$OUT/json"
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
TESTS="rte_test_physics rte_test_hardcases rte_test_backends rte_test_acceleration rte_test_effects rte_test_random_scenes rte_test_optical_depth rte_test_near_light"
build Kernels /tmp/rte-after "rte_pipeline_bench $TESTS" &
PA=$!
if [ -n "$BEFORE" ]; then build "$BEFORE" /tmp/rte-before rte_pipeline_bench & PB=$!; wait $PB || exit 1; fi
wait $PA || exit 1
echo "builds: $(( $(date +%s) - T0 )) s"
[ -z "${SKIP_TESTS:-}" ] && (cd /tmp/rte-after && RTE_REQUIRE_BACKENDS=CUDA timeout ${T_TESTS:-200} ctest -j4 --output-on-failure \
  -R "${TESTS_RE:-Physics.CUDA|HardCases.CUDA|Backends.CUDA|Acceleration.CUDA$|Effects.CUDA}") \
  > "$OUT/ctest.log" 2>&1
[ -z "${SKIP_TESTS:-}" ] && grep -E "tests passed|Failed|Passed|Skipped|FAIL|Timeout|diffusion solve on|per-decade" "$OUT/ctest.log"
for size in ${SIZES:-128x128x64}; do
  for r in $(seq "$ROUNDS"); do
    for v in before after; do
      [ "$v" = before ] && [ -z "$BEFORE" ] && continue
      echo "== $v, $size, round $r"
      timeout 200 /tmp/rte-$v/bench/rte_pipeline_bench --backend CUDA --size "$size" --repeat 2 \
        --moves 2 --json "$OUT/json/pipe-$size-$v-$r.json" 2>&1
    done
  done
done 2>&1 | tee -a "$OUT/pipeline.log"
# one archive of the JSON (the device tool brings back a limited number of files)
tar -czf "$OUT/pipeline-json-$(echo ${SIZES:-128x128x64} | tr " " _).tgz" -C "$OUT" json && rm -rf "$OUT/json"
