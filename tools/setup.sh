#!/usr/bin/env bash
# Installs the Debian packages hsd needs (only those missing) and builds it
# into build/ (Release, -Wall -Wextra -Werror). Used by main_job.sh and
# test.sh; safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake clang clang-format libclang-rt-14-dev
  libeigen3-dev libsundials-dev libceres-dev libnlopt-cxx-dev libfccp-dev
  libgtest-dev libbenchmark-dev libtomlplusplus-dev libcli11-dev
  nlohmann-json3-dev libssl-dev libmatio-dev
  python3 python3-dev python3-numpy python3-pandas python3-matplotlib
  pybind11-dev python3-pybind11
  python3-nbconvert python3-ipykernel python3-nbformat
  python3-distributed
)
missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

build_dir="${HSD_BUILD_DIR:-build}"
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DHSD_WERROR=ON >/dev/null
cmake --build "$build_dir" -j "$(nproc)"
