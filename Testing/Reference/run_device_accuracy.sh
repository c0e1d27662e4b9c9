#!/usr/bin/env bash
# On the GPU machine (the `device` tool): build the core with CUDA, run its tests, the MCX scene
# suite on the CUDA backend, the error-against-time benchmark against pmcx on the same card, and
# the diffusion solve's cost on larger grids. Results in $OUT. Needs the pmcx and numpy wheels
# for the device's Python in .whl/ (carry it).
#   bash Testing/Reference/run_device_accuracy.sh [build|suite|all]
set -uo pipefail
OUT=${OUT:-device-out}
mkdir -p "$OUT"
STEP=${1:-all}
B=$PWD/build-device
if [ "$STEP" = build ] || [ "$STEP" = all ]; then
  { nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv; nproc; python3 --version; } > "$OUT/machine.txt" 2>&1
  cat "$OUT/machine.txt"
  cmake -S Kernels -B "$B" -DCMAKE_BUILD_TYPE=Release -DRTE_ENABLE_CUDA=ON -DRTE_ENABLE_OPENCL=ON \
    -DCMAKE_CUDA_ARCHITECTURES=90 > "$OUT/configure.log" 2>&1 || { tail -30 "$OUT/configure.log"; exit 1; }
  grep "RTE:" "$OUT/configure.log"
  cmake --build "$B" -j"$(nproc)" > "$OUT/build.log" 2>&1 || { tail -40 "$OUT/build.log"; exit 1; }
  (cd "$B" && RTE_REQUIRE_BACKENDS=CUDA,OpenCL ctest -j4 --output-on-failure -R "${CTEST_REGEX:-CUDA|OpenCL|Diffusion|Collided}") > "$OUT/ctest.log" 2>&1
  grep -E "tests passed|Failed|\*\*\*|FAIL" "$OUT/ctest.log" | head -30
fi
if [ "$STEP" = suite ] || [ "$STEP" = all ]; then
  python3 -m pip install --no-index --target "$PWD/.site" .whl/*.whl > "$OUT/pip.log" 2>&1 || tail -5 "$OUT/pip.log"
  export PYTHONPATH=$PWD/.site
  for m in iterated diffusion; do
    python3 Testing/Python/check_mcx_scenes.py --solver "$B/bench/rte_solve" --backend CUDA --mode $m \
      --check --json "$OUT/mcx_scenes_${m}_cuda.json" 2>&1 | tee "$OUT/mcx_scenes_${m}_cuda.log"
  done
  python3 Testing/Reference/error_vs_time.py --solver "$B/bench/rte_solve" --backend CUDA \
    --json "$OUT/error_vs_time.json" 2>&1 | tee "$OUT/error_vs_time.log"
  # the diffusion solve's cost on larger grids (albedo 0.99, sigma_t 1 per voxel: the slowest CG)
  for n in 64 128 256; do
    python3 - "$n" <<'PY'
import sys, numpy as np
n = int(sys.argv[1])
m = np.concatenate([np.full(n**3, 1.0), np.full(n**3, 0.99), np.zeros(n**3)]).astype("<f4")
m.tofile("/tmp/cube%d.f32" % n)
PY
    c=$(python3 -c "print(($n - 1) / 2)")
    "$B/bench/rte_solve" --dims $n $n $n --medium /tmp/cube$n.f32 --light $c $c $c --backend CUDA \
      --iterations 0 --json "$OUT/diffusion_cost_$n.json" 2>&1 | tee -a "$OUT/diffusion_cost.log"
  done
fi
