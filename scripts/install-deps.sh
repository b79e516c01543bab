#!/usr/bin/env bash
# Installs the Debian 12 packages rheovane needs to build, test and benchmark, then the
# dashboard's charting library from web/package-lock.json (npm ci).
# Idempotent: safe to rerun; apt-get skips what is already installed, and npm runs only when
# web/node_modules does not match the lockfile.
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
  libopenmpi-dev openmpi-bin
  chromium chromium-driver python3-selenium
)
# The dashboard's npm step needs npm; Debian's nodejs and npm unless one is already on PATH.
if ! command -v npm >/dev/null 2>&1; then PACKAGES+=(nodejs npm); fi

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
else
  echo "install-deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The dashboard's library (uPlot), pinned by web/package-lock.json. npm ci writes
# node_modules/.package-lock.json; when it equals the lockfile's packages nothing has changed.
web="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/web"
installed="$web/node_modules/.package-lock.json"
if [ -f "$installed" ] && [ "$installed" -nt "$web/package-lock.json" ] &&
   python3 - "$web/package-lock.json" "$installed" <<'PY'
import json, sys
want = {k: v.get("version") for k, v in json.load(open(sys.argv[1]))["packages"].items() if k}
have = {k: v.get("version") for k, v in json.load(open(sys.argv[2]))["packages"].items() if k}
sys.exit(0 if want == have else 1)
PY
then
  echo "install-deps: web/node_modules matches web/package-lock.json"
else
  echo "install-deps: npm ci in web/ (the dashboard's charting library)"
  (cd "$web" && npm ci --no-audit --no-fund --loglevel=error)
fi
