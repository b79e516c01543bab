#!/usr/bin/env bash
# Atom-steps per second of the embedded DEM against LAMMPS gran/hooke/history on the seed's box, from
# the same initial state (rheovane-sim exports it as a LAMMPS data file), in the same invocation,
# interleaved, R runs each; the median and the best wall time of the timed run (LAMMPS "Loop time",
# rheovane-sim's own timer) and the median user CPU time of the whole process (/usr/bin/time) are
# reported, with the load average.
#   STATE=undriven (default): STEPS steps from the initial lattice, plate driven at e = 0.8831, f = 2.
#   STATE=driven: the issue's driven state: e = 0.9, A = 0.1 d, f = 2.4/t0; SETTLE steps (default 2000)
#     with the plate at rest, then STEPS driven steps timed (both engines time only these).
#   WORK=matched (default): the DEM does the work LAMMPS does: ledger off, observables every 0.5 t0
#     (LAMMPS prints thermo every 1000 steps). WORK=shipped: the scene as shipped (ledger on, seven
#     observables every 0.05 t0).
# The two vCPUs of the 2-core VMs here are not alike (the same run takes 0.68 s on one and 0.86 s on
# the other, in session 10): pin the whole comparison to one of them, `taskset -c 0 bench/dem/...`
# (children inherit the affinity), so that every engine runs on the same one and the medians settle.
#   THREADS2=1 adds a 2-thread DEM run (OMP_WAIT_POLICY=passive).
#   BASE=path/to/rheovane-sim adds that binary's 1-thread run to every repeat (an interleaved A/B of two
#     builds of the DEM against the same LAMMPS runs).
# Usage: [STATE=..] [WORK=..] bench/dem/compare_lammps.sh BUILD_DIR [STEPS] [REPEATS] [extra rheovane-sim args]
set -euo pipefail
BUILD=${1:?build dir, e.g. build/release}
STEPS=${2:-8000}
REPEATS=${3:-3}
shift $(( $# < 3 ? $# : 3 )) || true
STATE=${STATE:-undriven}
WORK=${WORK:-matched}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
SIM=$(find "$BUILD" -name rheovane-sim -type f -perm -u+x | head -1)
SCENE="$ROOT/scenes/dem-seed-box.toml"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
A=0.1
if [ "$STATE" = driven ]; then
  F=2.4; E=0.9; SETTLE=${SETTLE:-2000}
else
  F=2.0; E=0.8831; SETTLE=0
fi
KN=$(python3 -c "import math; l=math.log($E); print(repr((math.pi**2/(4*l*l)+0.25)*50**2/2))")
PERIOD=$(python3 -c "print(1.0/$F)")
SETTLE_T=$(python3 -c "print($SETTLE*5e-4)")
STATE_ARGS=(--set drive.frequency=$F --set contact.e_g=$E --set contact.e_b=$E --set run.settle_time=$SETTLE_T)
WORK_ARGS=()
[ "$WORK" = matched ] && WORK_ARGS=(--set effects.ledger=false --set observables.every=0.5)
"$SIM" "$SCENE" --steps 0 --no-settle --quiet "${STATE_ARGS[@]}" "$@" --write-lammps-data "$TMP/box.data" >/dev/null 2>&1
wall_of() { echo "$1" | sed -E 's/.* in ([0-9.]+) s.*/\1/'; }
: >"$TMP/lmp"; : >"$TMP/sim"; : >"$TMP/sim2"; : >"$TMP/clmp"; : >"$TMP/csim"; : >"$TMP/csim2"; : >"$TMP/simb"; : >"$TMP/csimb"
for r in $(seq "$REPEATS"); do
  ( cd "$TMP" && OMP_NUM_THREADS=1 /usr/bin/time -o cpu.txt -f %U lmp -in "$ROOT/bench/dem/in.seed_box.lmp" \
      -var data box.data -var nsteps "$STEPS" -var A $A -var period "$PERIOD" -var kn "$KN" -var settle "$SETTLE" \
      -log lmp.log -screen none )
  grep "Loop time" "$TMP/lmp.log" | tail -1 | awk '{print $4}' >>"$TMP/lmp"; cat "$TMP/cpu.txt" >>"$TMP/clmp"
  out=$(/usr/bin/time -o "$TMP/cpu.txt" -f %U "$SIM" "$SCENE" --steps "$STEPS" --quiet --threads 1 \
      "${STATE_ARGS[@]}" "${WORK_ARGS[@]}" "$@" 2>/dev/null | tail -1)
  wall_of "$out" >>"$TMP/sim"; cat "$TMP/cpu.txt" >>"$TMP/csim"
  if [ -n "${BASE:-}" ]; then
    out=$(/usr/bin/time -o "$TMP/cpu.txt" -f %U "$BASE" "$SCENE" --steps "$STEPS" --quiet --threads 1 \
        "${STATE_ARGS[@]}" "${WORK_ARGS[@]}" "$@" 2>/dev/null | tail -1)
    wall_of "$out" >>"$TMP/simb"; cat "$TMP/cpu.txt" >>"$TMP/csimb"
  fi
  if [ "${THREADS2:-0}" = 1 ]; then
    out=$(OMP_WAIT_POLICY=passive /usr/bin/time -o "$TMP/cpu.txt" -f %U "$SIM" "$SCENE" --steps "$STEPS" --quiet \
        --threads 2 "${STATE_ARGS[@]}" "${WORK_ARGS[@]}" "$@" 2>/dev/null | tail -1)
    wall_of "$out" >>"$TMP/sim2"; cat "$TMP/cpu.txt" >>"$TMP/csim2"
  fi
done
ATOMS=$(grep -m1 " atoms" "$TMP/box.data" | awk '{print $1}')
python3 - "$ATOMS" "$STEPS" "$STATE" "$WORK" "$TMP" "$(cut -d' ' -f1-3 /proc/loadavg)" <<'PY'
import statistics as st, sys
atoms, steps, state, work, tmp, load = int(sys.argv[1]), int(sys.argv[2]), *sys.argv[3:]
read = lambda n: [float(x) for x in open(f"{tmp}/{n}").read().split()]
rows = [("LAMMPS 29Sep2021 gran/hooke/history", 1, "lmp", "clmp"), ("rheovane DEM", 1, "sim", "csim"),
        ("rheovane DEM", 2, "sim2", "csim2"), ("rheovane DEM (BASE)", 1, "simb", "csimb")]
print(f"state {state}, work {work}, {steps} steps, {len(read('lmp'))} runs each, load average {load}")
print("| engine | threads | wall s (median) | wall s (best) | atom-steps/s (median wall) | user CPU s (median) |")
print("|---|---|---|---|---|---|")
med, best = {}, {}
for name, th, w, c in rows:
    ws, cs = read(w), read(c)
    if not ws: continue
    med[w], best[w] = st.median(ws), min(ws)
    print(f"| {name} | {th} | {med[w]:.3f} | {min(ws):.3f} | {atoms * steps / med[w]:.3g} | {st.median(cs):.2f} |")
ratio = f"ratio DEM/LAMMPS on 1 core (median wall): {med['lmp'] / med['sim']:.2f}x"
if "sim2" in med: ratio += f"; DEM 2 threads vs 1: {med['sim'] / med['sim2']:.2f}x"
if "simb" in med: ratio += f"; BASE/LAMMPS {med['lmp'] / med['simb']:.2f}x; DEM vs BASE {med['simb'] / med['sim']:.2f}x"
print(ratio)
bb = f"best to best: DEM/LAMMPS {best['lmp'] / best['sim']:.2f}x"
if "simb" in best: bb += f"; BASE/LAMMPS {best['lmp'] / best['simb']:.2f}x"
print(bb)
PY
