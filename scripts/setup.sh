#!/usr/bin/env bash
# Installs the Debian 12 packages speclink builds, tests and benchmarks with.
# Idempotent: when every package is already installed it does nothing (no apt-get update).
set -euo pipefail

packages=(
  # toolchain
  g++ cmake ninja-build make pkg-config git
  # the user's chosen dependencies
  libpcl-dev libflann-dev libembree-dev libopenexr-dev libglm-dev
  # what they need / what we use beside them
  libeigen3-dev libtbb-dev liblz4-dev mpi-default-dev libpng-dev nlohmann-json3-dev
  # tests, benchmarks, comparisons, fuzzing, plots
  libgtest-dev libgmock-dev libbenchmark-dev libnanoflann-dev
  clang libclang-rt-14-dev python3 python3-matplotlib
  # scripts/bench_default_normals.py: Open3D as the baseline of the default normals
  python3-open3d
  # the Python module (python/): pybind11, Python's headers, numpy, pytest for its tests
  pybind11-dev python3-pybind11 python3-dev python3-numpy python3-pytest
  # speclink view: its HTTP server (cpp-httplib), three.js served to the page, and its test in a
  # headless browser (Chromium driven by selenium)
  libcpp-httplib-dev libjs-three chromium chromium-driver python3-selenium
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi

echo "setup: installing ${#missing[@]} missing packages: ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then
  echo "setup: need root to install packages (run as root or with sudo)" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update
apt-get install -y --no-install-recommends "${missing[@]}"
echo "setup: done"
