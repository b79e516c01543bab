#!/usr/bin/env bash
# Instruction counts (valgrind callgrind; repeatable on a loaded machine, unlike wall or CPU time) of
# rheovane-sim and LAMMPS gran/hooke/history on the seed's box from the same initial state, for STEPS
# steps and for 0 steps (start-up only), so both the whole-run and the loop-only ratios come out.
#   STATE=undriven (default): from the initial lattice, e = 0.8831, f = 2 (the DEM with its scene's
#     ledger and sampling, as before).
#   STATE=driven: e = 0.9, f = 2.4/t0, SETTLE steps (default 1000) with the plate at rest in both
#     engines, then STEPS driven steps; the DEM at matched work (ledger off, observables every 0.5 t0).
#     The 0-step runs include the settling, so the loop-only ratio is the driven steps' alone.
# Usage: [STATE=..] bench/dem/callgrind_lammps.sh BUILD_DIR [STEPS]   (keep STEPS small: 1000-2000)
set -euo pipefail
BUILD=${1:?build dir, e.g. build/release}
STEPS=${2:-2000}
STATE=${STATE:-undriven}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
SIM=$(find "$BUILD" -name rheovane-sim -type f -perm -u+x | head -1)
SCENE="$ROOT/scenes/dem-seed-box.toml"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
if [ "$STATE" = driven ]; then
  F=2.4; E=0.9; SETTLE=${SETTLE:-1000}
  DEM_ARGS=(--set effects.ledger=false --set observables.every=0.5)
else
  F=2.0; E=0.8831; SETTLE=0
  DEM_ARGS=()
fi
KN=$(python3 -c "import math; l=math.log($E); print(repr((math.pi**2/(4*l*l)+0.25)*50**2/2))")
PERIOD=$(python3 -c "print(1.0/$F)")
SETTLE_T=$(python3 -c "print($SETTLE*5e-4)")
STATE_ARGS=(--set drive.frequency=$F --set contact.e_g=$E --set contact.e_b=$E --set run.settle_time=$SETTLE_T)
"$SIM" "$SCENE" --steps 0 --no-settle --quiet "${STATE_ARGS[@]}" --write-lammps-data "$TMP/box.data" >/dev/null 2>&1
irefs() { grep -m1 "^summary:\|^totals:" "$1" | awk '{print $2}'; }
count_sim() {
  valgrind --tool=callgrind --callgrind-out-file="$TMP/sim.$1.out" "$SIM" "$SCENE" --steps "$1" --quiet \
    --threads 1 "${STATE_ARGS[@]}" "${DEM_ARGS[@]}" >/dev/null 2>&1
  irefs "$TMP/sim.$1.out"
}
count_lmp() {
  ( cd "$TMP" && OMP_NUM_THREADS=1 valgrind --tool=callgrind --callgrind-out-file="$TMP/lmp.$1.out" lmp \
      -in "$ROOT/bench/dem/in.seed_box.lmp" -var data box.data -var nsteps "$1" -var A 0.1 -var period "$PERIOD" \
      -var kn "$KN" -var settle "$SETTLE" -log lmp.log -screen none >/dev/null 2>&1 )
  irefs "$TMP/lmp.$1.out"
}
s0=$(count_sim 0); s1=$(count_sim "$STEPS"); l0=$(count_lmp 0); l1=$(count_lmp "$STEPS")
python3 - "$STEPS" "$STATE" "$s0" "$s1" "$l0" "$l1" <<'PY'
import sys
steps = int(sys.argv[1]); state = sys.argv[2]; s0, s1, l0, l1 = map(int, sys.argv[3:])
print(f"state {state}")
print(f"| engine | instructions, {steps} steps | start-up (0 steps) | per step (loop) |")
print("|---|---|---|---|")
print(f"| LAMMPS gran/hooke/history | {l1:.4g} | {l0:.3g} | {(l1 - l0) / steps:.4g} |")
print(f"| rheovane DEM, 1 thread | {s1:.4g} | {s0:.3g} | {(s1 - s0) / steps:.4g} |")
print(f"instruction ratio LAMMPS/DEM: {l1 / s1:.2f}x (whole run), {(l1 - l0) / (s1 - s0):.2f}x (loop only)")
PY
