#!/usr/bin/env bash
# Atom-steps per second of the embedded DEM against LAMMPS gran/hooke/history on the seed's box, from
# the same initial state (rheovane-sim exports it as a LAMMPS data file), in the same invocation,
# interleaved, best of R runs each. Both wall time (LAMMPS "Loop time", rheovane-sim's own timer) and
# user CPU time of the whole process (/usr/bin/time; the fairer figure on a shared, loaded machine)
# are reported. The 2-thread run uses OMP_WAIT_POLICY=passive (spinning waits collapse when the
# machine has no idle core). Observables are sampled every 0.5 t0 (1000 steps), as the LAMMPS input
# prints thermo every 1000 steps; the scene's default 0.05 t0 costs about 2 % more.
# Usage: bench/dem/compare_lammps.sh BUILD_DIR [STEPS] [REPEATS] [extra rheovane-sim args]
set -euo pipefail
BUILD=${1:?build dir, e.g. build/dem}
STEPS=${2:-8000}
REPEATS=${3:-3}
shift $(( $# < 3 ? $# : 3 )) || true
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
SIM=$(find "$BUILD" -name rheovane-sim -type f -perm -u+x | head -1)
SCENE="$ROOT/scenes/dem-seed-box.toml"
SAMPLE=(--set observables.every=0.5)
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
A=0.1; F=2.0
PERIOD=$(python3 -c "print(1.0/$F)")
"$SIM" "$SCENE" --steps 0 --no-settle --quiet --set drive.frequency=$F --write-lammps-data "$TMP/box.data" >/dev/null
best_lmp=1e9; best_sim=1e9; best_sim2=1e9; cpu_lmp=1e9; cpu_sim=1e9; cpu_sim2=1e9
for r in $(seq "$REPEATS"); do
  ( cd "$TMP" && OMP_NUM_THREADS=1 /usr/bin/time -o cpu.txt -f %U lmp -in "$ROOT/bench/dem/in.seed_box.lmp" \
      -var data box.data -var nsteps "$STEPS" -var A $A -var period "$PERIOD" -log lmp.log -screen none )
  t=$(grep -m1 "Loop time" "$TMP/lmp.log" | awk '{print $4}')
  best_lmp=$(python3 -c "print(min($best_lmp, $t))"); cpu_lmp=$(python3 -c "print(min($cpu_lmp, $(cat $TMP/cpu.txt)))")
  out=$(/usr/bin/time -o "$TMP/cpu.txt" -f %U "$SIM" "$SCENE" --steps "$STEPS" --no-settle --quiet --threads 1 \
      --set drive.frequency=$F "${SAMPLE[@]}" "$@" | tail -1)
  t=$(echo "$out" | sed -E 's/.* in ([0-9.]+) s.*/\1/')
  best_sim=$(python3 -c "print(min($best_sim, $t))"); cpu_sim=$(python3 -c "print(min($cpu_sim, $(cat $TMP/cpu.txt)))")
  out=$(OMP_WAIT_POLICY=passive /usr/bin/time -o "$TMP/cpu.txt" -f %U "$SIM" "$SCENE" --steps "$STEPS" --no-settle \
      --quiet --threads 2 --set drive.frequency=$F "${SAMPLE[@]}" "$@" | tail -1)
  t=$(echo "$out" | sed -E 's/.* in ([0-9.]+) s.*/\1/')
  best_sim2=$(python3 -c "print(min($best_sim2, $t))"); cpu_sim2=$(python3 -c "print(min($cpu_sim2, $(cat $TMP/cpu.txt)))")
done
ATOMS=$(grep -m1 " atoms" "$TMP/box.data" | awk '{print $1}')
python3 - "$ATOMS" "$STEPS" "$best_lmp" "$best_sim" "$best_sim2" "$cpu_lmp" "$cpu_sim" "$cpu_sim2" <<'PY'
import sys
atoms, steps = int(sys.argv[1]), int(sys.argv[2])
tl, t1, t2, cl, c1, c2 = map(float, sys.argv[3:])
rate = lambda t: atoms * steps / t
print("| engine | threads | wall s (best) | atom-steps/s (wall) | user CPU s (best) |")
print("|---|---|---|---|---|")
print(f"| LAMMPS 29Sep2021 gran/hooke/history | 1 | {tl:.3f} | {rate(tl):.3g} | {cl:.2f} |")
print(f"| rheovane DEM | 1 | {t1:.3f} | {rate(t1):.3g} | {c1:.2f} |")
print(f"| rheovane DEM | 2 | {t2:.3f} | {rate(t2):.3g} | {c2:.2f} |")
print(f"ratio DEM/LAMMPS on 1 core: {tl/t1:.2f}x (wall), {cl/c1:.2f}x (user CPU); DEM 2 threads vs 1 (wall): {t1/t2:.2f}x")
PY
