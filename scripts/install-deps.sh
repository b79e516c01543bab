#!/usr/bin/env bash
# Installs the Debian 12 packages rheovane needs to build, test and benchmark.
# Idempotent: safe to rerun; apt-get skips what is already installed.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libboost-dev libboost-system-dev libboost-program-options-dev
  libusb-1.0-0-dev
  libplplot-dev plplot-driver-cairo
  libhdf5-dev hdf5-tools
  libfftw3-dev
  libspdlog-dev libfmt-dev
  nlohmann-json3-dev
  libcli11-dev
  libssl-dev openssl
  libtomlplusplus-dev
  libsystemd-dev systemd
  libgtest-dev libgmock-dev googletest
  libbenchmark-dev
  python3 python3-scipy python3-h5py python3-numpy python3-websocket python3-matplotlib
  python3-pyvisa python3-pyvisa-py python3-silx
  help2man
  clang libclang-rt-14-dev
  lammps
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
