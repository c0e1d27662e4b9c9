#!/usr/bin/env bash
# Installs what the project needs on Debian 12, and only what is missing: a second run installs
# nothing. Used by scripts/demo.sh and scripts/test.sh; safe to run on its own.
set -euo pipefail

PACKAGES=(
  # compilers and build tools
  build-essential cmake git
  # ParaView 5.11 with its SDK and the -dev packages find_package(ParaView) needs
  paraview paraview-dev python3-paraview python3-numpy python3-matplotlib
  # Python headers (the filters' plain-VTK Python module) and mpi4py (its MPI test)
  libpython3-dev python3-mpi4py
  qtbase5-dev qttools5-dev libqt5svg5-dev qtxmlpatterns5-dev-tools libqt5x11extras5-dev
  libqt5opengl5-dev
  libopenmpi-dev openmpi-bin libhdf5-openmpi-dev libhdf5-dev libnetcdf-dev libcgns-dev
  libexpat1-dev libxml2-dev libpugixml-dev libgl2ps-dev libfreetype-dev libjpeg-dev
  libpng-dev libtiff-dev zlib1g-dev liblz4-dev liblzma-dev libjsoncpp-dev libglew-dev
  libprotobuf-dev protobuf-compiler libtbb-dev libdouble-conversion-dev libutfcpp-dev
  libfmt-dev libexodusii-dev libogg-dev libtheora-dev libsqlite3-dev libproj-dev
  nlohmann-json3-dev libavformat-dev libavcodec-dev libavutil-dev libswscale-dev
  libswresample-dev libgdal-dev
  # OpenCL on the CPU (PoCL) and headless rendering
  pocl-opencl-icd ocl-icd-opencl-dev opencl-headers clinfo
  xvfb xauth
  # the fuzzer (scripts/fuzz.sh): clang with libFuzzer and the sanitizers
  clang libclang-rt-14-dev
  # OpenMP for clang (the CPU backend's threads; GCC brings its own libgomp)
  libomp-dev
  # pip, for the optional MCX-CL reference (pmcxcl from PyPI, into .mcx/)
  python3-pip
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# MCX-CL (an independent Monte Carlo, the Reference.MCX test) from PyPI into .mcx/, once;
# optional: without it that test reports itself skipped.
fetch_mcx() {
  local root
  root="$(cd "$(dirname "$0")/.." && pwd)"
  if [ -d "$root/.mcx/pmcxcl" ]; then
    return 0
  fi
  if /usr/bin/python3 -m pip install -q --target "$root/.mcx" pmcxcl==0.7.5 >/dev/null 2>&1; then
    echo "setup: installed pmcxcl 0.7.5 into .mcx/"
  else
    echo "setup: could not install pmcxcl from PyPI (the Reference.MCX test will be skipped)"
    rm -rf "$root/.mcx"
  fi
}

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages are installed"
  fetch_mcx
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "setup: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  SUDO=sudo
fi
echo "setup: installing ${#missing[@]} missing packages: ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"
fetch_mcx
