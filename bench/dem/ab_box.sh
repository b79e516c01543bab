#!/usr/bin/env bash
# Interleaved A/B of rheovane-sim binaries on the driven seed box (e = 0.9, A = 0.1 d, f = 2.4/t0,
# settled 1 t0, 20 000 driven steps, one thread): N rounds, each binary once per round, and the best
# and median of the timed loop (rheovane-sim's own timer) per binary, with the ratio of the bests to
# the first binary's. WORK=matched (default: ledger off, observables every 0.5 t0, LAMMPS's work) or
# WORK=shipped (the scene file as it is).
# Usage: [WORK=..] bench/dem/ab_box.sh N SIM_A SIM_B [...]
# Pin it to one vCPU (`taskset -c 0 bench/dem/ab_box.sh ...`): the two vCPUs differ by about 25 %, and
# unpinned runs split by which one they land on (see compare_lammps.sh).
set -euo pipefail
N=${1:?rounds}; shift
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
ARGS=("$ROOT/scenes/dem-seed-box.toml" --quiet --threads 1 --set drive.frequency=2.4 --set contact.e_g=0.9
      --set contact.e_b=0.9 --set run.settle_time=1.0 --steps 20000)
[ "${WORK:-matched}" = matched ] && ARGS+=(--set effects.ledger=false --set observables.every=0.5)
OUT=$(mktemp); trap 'rm -f "$OUT"' EXIT
for _ in $(seq "$N"); do
  for b in "$@"; do
    t=$("$b" "${ARGS[@]}" 2>&1 | grep throughput | sed -E 's/.* in ([0-9.]+) s.*/\1/')
    echo "$b $t" >>"$OUT"
  done
done
/usr/bin/python3 - "$OUT" <<'PY'
import collections, statistics, sys
runs = collections.OrderedDict()
for line in open(sys.argv[1]):
    b, t = line.split()
    runs.setdefault(b, []).append(float(t))
first = None
for b, v in runs.items():
    best = min(v); first = first or best
    print(f"{b}: best {best:.3f} s, median {statistics.median(v):.3f} s, first's best / this best {first / best:.3f}")
PY
