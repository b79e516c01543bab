#!/usr/bin/env bash
# The seed's simulation results (issue 13 item 3) from one command: the Fig. 4 campaign and the
# amplitude campaign over MPI ranks, then the figures and the tables (bench/dem/seed_figures.py).
# A killed run restarted with the same command finishes only the missing points.
#   bench/dem/seed_results.sh [OUT]        (default OUT: campaigns/; NP=2 ranks, SIM=the binary)
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-campaigns}"
np="${NP:-2}"
sim="${SIM:-build/ci/sim-backend/tools/rheovane-sim}"
mpirun=(mpirun --allow-run-as-root --oversubscribe -np "$np")
[ "$np" -gt 1 ] || mpirun=()
mkdir -p "$out"
timings="$out/timings.txt"
: > "$timings"
for name in fig4 amplitudes; do
  spec="scenes/campaigns/seed-$name.toml"
  start=$(date +%s.%N)
  # Exit code 3: some points were refused by the DEM (recorded in points.csv); the rest are done.
  "${mpirun[@]}" "$sim" campaign "$spec" --out "$out/$name" --quiet || [ $? -eq 3 ]
  end=$(date +%s.%N)
  echo "$name $(echo "$end - $start" | bc) s wall, $np ranks" | tee -a "$timings"
done
/usr/bin/python3 bench/dem/seed_figures.py "$out" --images "$out/images"
