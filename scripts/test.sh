#!/usr/bin/env bash
# Build everything and run the test suite (all labels but 'slow'), as CI does.
set -euo pipefail
cd "$(dirname "$0")/.."

./scripts/install-deps.sh
cmake --preset ci
cmake --build --preset ci -j "$(nproc)"
ctest --preset ci -LE slow -j "$(nproc)"
