#!/usr/bin/env bash
# Instruction counts (valgrind callgrind; repeatable on a loaded machine, unlike wall or CPU time) of
# rheovane-sim and LAMMPS gran/hooke/history on the seed's box from the same initial state, for STEPS
# steps and for 0 steps (start-up only), so both the whole-run and the loop-only ratios come out.
# Usage: bench/dem/callgrind_lammps.sh BUILD_DIR [STEPS]   (keep STEPS small: 1000-2000)
set -euo pipefail
BUILD=${1:?build dir, e.g. build/dem}
STEPS=${2:-2000}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
SIM=$(find "$BUILD" -name rheovane-sim -type f -perm -u+x | head -1)
SCENE="$ROOT/scenes/dem-seed-box.toml"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
F=2.0
PERIOD=$(python3 -c "print(1.0/$F)")
"$SIM" "$SCENE" --steps 0 --no-settle --quiet --set drive.frequency=$F --write-lammps-data "$TMP/box.data" >/dev/null
irefs() { grep -m1 "^summary:\|^totals:" "$1" | awk '{print $2}'; }
count_sim() {
  valgrind --tool=callgrind --callgrind-out-file="$TMP/sim.$1.out" "$SIM" "$SCENE" --steps "$1" --no-settle --quiet \
    --threads 1 --set drive.frequency=$F >/dev/null 2>&1
  irefs "$TMP/sim.$1.out"
}
count_lmp() {
  ( cd "$TMP" && OMP_NUM_THREADS=1 valgrind --tool=callgrind --callgrind-out-file="$TMP/lmp.$1.out" lmp \
      -in "$ROOT/bench/dem/in.seed_box.lmp" -var data box.data -var nsteps "$1" -var A 0.1 -var period "$PERIOD" \
      -log lmp.log -screen none >/dev/null 2>&1 )
  irefs "$TMP/lmp.$1.out"
}
s0=$(count_sim 0); s1=$(count_sim "$STEPS"); l0=$(count_lmp 0); l1=$(count_lmp "$STEPS")
python3 - "$STEPS" "$s0" "$s1" "$l0" "$l1" <<'PY'
import sys
steps = int(sys.argv[1]); s0, s1, l0, l1 = map(int, sys.argv[2:])
print(f"| engine | instructions, {steps} steps | start-up (0 steps) | per step (loop) |")
print("|---|---|---|---|")
print(f"| LAMMPS gran/hooke/history | {l1:.4g} | {l0:.3g} | {(l1 - l0) / steps:.4g} |")
print(f"| rheovane DEM, 1 thread | {s1:.4g} | {s0:.3g} | {(s1 - s0) / steps:.4g} |")
print(f"instruction ratio LAMMPS/DEM: {l1 / s1:.2f}x (whole run), {(l1 - l0) / (s1 - s0):.2f}x (loop only)")
PY
