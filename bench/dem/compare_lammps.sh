#!/usr/bin/env bash
# Atom-steps per second of the embedded DEM against LAMMPS gran/hooke/history on the seed's box, from
# the same initial state (rheovane-sim exports it as a LAMMPS data file), in the same invocation,
# interleaved, best of R runs each (the machine is shared). Prints one table row per engine and the
# ratio. Usage: bench/dem/compare_lammps.sh BUILD_DIR [STEPS] [REPEATS] [extra rheovane-sim args]
set -euo pipefail
BUILD=${1:?build dir, e.g. build/dem}
STEPS=${2:-8000}
REPEATS=${3:-3}
shift $(( $# < 3 ? $# : 3 )) || true
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
SIM=$(find "$BUILD" -name rheovane-sim -type f -perm -u+x | head -1)
SCENE="$ROOT/scenes/dem-seed-box.toml"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
A=0.1; F=2.0
PERIOD=$(python3 -c "print(1.0/$F)")
"$SIM" "$SCENE" --steps 0 --no-settle --quiet --set drive.frequency=$F --write-lammps-data "$TMP/box.data" >/dev/null
best_lmp=1e9; best_sim=1e9; best_sim2=1e9
for r in $(seq "$REPEATS"); do
  ( cd "$TMP" && OMP_NUM_THREADS=1 lmp -in "$ROOT/bench/dem/in.seed_box.lmp" -var data box.data -var nsteps "$STEPS" \
      -var A $A -var period "$PERIOD" -log lmp.log -screen none )
  t=$(grep -m1 "Loop time" "$TMP/lmp.log" | awk '{print $4}')
  best_lmp=$(python3 -c "print(min($best_lmp, $t))")
  out=$("$SIM" "$SCENE" --steps "$STEPS" --no-settle --quiet --threads 1 --set drive.frequency=$F "$@" | tail -1)
  t=$(echo "$out" | sed -E 's/.* in ([0-9.]+) s.*/\1/')
  best_sim=$(python3 -c "print(min($best_sim, $t))")
  out=$("$SIM" "$SCENE" --steps "$STEPS" --no-settle --quiet --threads 2 --set drive.frequency=$F "$@" | tail -1)
  t=$(echo "$out" | sed -E 's/.* in ([0-9.]+) s.*/\1/')
  best_sim2=$(python3 -c "print(min($best_sim2, $t))")
done
ATOMS=$(grep -m1 " atoms" "$TMP/box.data" | awk '{print $1}')
python3 - "$ATOMS" "$STEPS" "$best_lmp" "$best_sim" "$best_sim2" <<'PY'
import sys
atoms, steps, tl, t1, t2 = int(sys.argv[1]), int(sys.argv[2]), *map(float, sys.argv[3:])
rate = lambda t: atoms * steps / t
print(f"| engine | threads | wall s | atom-steps/s |")
print(f"|---|---|---|---|")
print(f"| LAMMPS 29Sep2021 gran/hooke/history | 1 | {tl:.3f} | {rate(tl):.3g} |")
print(f"| rheovane DEM | 1 | {t1:.3f} | {rate(t1):.3g} |")
print(f"| rheovane DEM | 2 | {t2:.3f} | {rate(t2):.3g} |")
print(f"ratio DEM/LAMMPS (1 core): {tl/t1:.2f}x; DEM 2 threads / 1 thread: {t1/t2:.2f}x")
PY
