#!/usr/bin/env bash
# The test suite: set up (installs what is missing), build, and run every test through ctest.
# Arguments go to ctest (e.g. -L kernels, -R MonteCarlo).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
cd "${RTE_BUILD_DIR:-build}"
# setup.sh installs PoCL, so the OpenCL tests must run, not skip (a kernel that does not build
# fails them); set RTE_REQUIRE_BACKENDS= (empty) to allow skipping, or CUDA,OpenCL on a GPU.
export RTE_REQUIRE_BACKENDS=${RTE_REQUIRE_BACKENDS-OpenCL}
ctest --output-on-failure "$@"
