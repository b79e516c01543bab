#!/usr/bin/env bash
# Parallel efficiency of `rheovane-sim campaign` from 1 to N ranks (issue 13 item 2): the same
# 12-point campaign (seed box, e = 0.9, 30 t0 per point, f/f1 from 0.5 to 8) run on 1 rank and on
# N ranks into fresh folders, interleaved ROUNDS times; efficiency = T1 / (N TN). Prints one line
# per run and the efficiencies; checks that the N-rank results equal the 1-rank ones.
#   bench/dem/campaign_scaling.sh [N=2] [ROUNDS=2]      (SIM=the binary)
set -euo pipefail
cd "$(dirname "$0")/../.."
n="${1:-2}"
rounds="${2:-2}"
sim="$(realpath "${SIM:-build/ci/sim-backend/tools/rheovane-sim}")"
tmp="$(mktemp -d /tmp/rheovane-scaling.XXXXXX)"
trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/spec.toml" <<SPEC
scene = "$(pwd)/scenes/dem-seed-box.toml"
[set]
"run.settle_time" = 2.0
"contact.e_g" = 0.9
"contact.e_b" = 0.9
[grid]
"drive.f_over_f1" = [0.5, 1.0, 1.5, 2.0, 3.0, 4.0]
seeds = [1, 2]
[stop]
time = 30
SPEC
run() {  # ranks, folder -> wall seconds
  local start end
  start=$(date +%s.%N)
  if [ "$1" -eq 1 ]; then "$sim" campaign "$tmp/spec.toml" --out "$2" --quiet >/dev/null
  else mpirun --allow-run-as-root --oversubscribe -np "$1" "$sim" campaign "$tmp/spec.toml" --out "$2" --quiet >/dev/null; fi
  end=$(date +%s.%N)
  echo "$end - $start" | bc
}
echo "machine: $(nproc) CPUs, load average $(cut -d' ' -f1-3 /proc/loadavg)"
for r in $(seq 1 "$rounds"); do
  t1=$(run 1 "$tmp/one-$r")
  tn=$(run "$n" "$tmp/many-$r")
  eff=$(echo "scale=3; $t1 / ($n * $tn)" | bc)
  same=$(cmp -s <(cut -d, -f1-17,19- "$tmp/one-$r/points.csv") <(cut -d, -f1-17,19- "$tmp/many-$r/points.csv") && echo yes || echo NO)
  echo "round $r: 1 rank ${t1} s, $n ranks ${tn} s, efficiency $eff, results equal: $same"
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
