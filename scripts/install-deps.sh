#!/usr/bin/env bash
# Installs the Debian 12 packages shoal needs, only those missing. Idempotent; run as root.
set -euo pipefail

packages=(
  build-essential cmake git pkg-config clang-format-14 clang-tidy-14
  libeigen3-dev libomp-14-dev clang-14 libclang-rt-14-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libtomlplusplus-dev libcli11-dev nlohmann-json3-dev libssl-dev libnanoflann-dev
  libegl-dev libgles-dev libopengl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri libstb-dev libfreetype-dev fonts-dejavu-core
  ffmpeg gnuplot-nox valgrind libhdf5-dev zlib1g-dev
  python3 python3-numpy python3-pandas python3-h5py python3-matplotlib
  libopenmpi-dev openmpi-bin
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: missing packages (${missing[*]}) and not root; install them with apt-get" >&2
  exit 1
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
