#!/usr/bin/env bash
# Benchmark (not a test): wall time of a 20-point sweep with 2 s dwell on the surrogate scene, as a
# technician sees it from the CLI. Usage: bench/sweep/sweep_wall_time.sh [BUILD_DIR] [REPEATS]
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD="${1:-build/release}"
REPEATS="${2:-5}"
RUNS="$(mktemp -d)"  # run files of this benchmark
OUT="$RUNS/daemon.out"

"$BUILD/daemon/rheovaned" --emulate scenes/surrogate-steel.toml --port 0 --runs-dir "$RUNS" --log-level warn >"$OUT" 2>&1 &
DAEMON=$!
trap 'kill -TERM $DAEMON 2>/dev/null; wait $DAEMON 2>/dev/null; rm -rf "$RUNS"' EXIT
for _ in $(seq 1 100); do grep -q "listening on" "$OUT" && break; sleep 0.1; done
URL="$(awk '/listening on/ {print $4}' "$OUT")"

# 30:410:20 gives 20 points; settle 1 s + dwell 2 s each = 60 s of rig time.
times=()
for _ in $(seq 1 "$REPEATS"); do
  start=$(date +%s%N)
  "$BUILD/cli/rheovane" --url "$URL" sweep --material steel --amplitude-mm 0.026 --freq 30:410:20 --dwell 2 --settle 1 >/dev/null 2>&1
  end=$(date +%s%N)
  times+=("$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.6f", (b - a) / 1e9 }')")
done
printf '%s\n' "${times[@]}" | sort -n | awk -v n="$REPEATS" '
  { t[NR] = $1; s += $1 }
  END { printf "20-point sweep, 2 s dwell + 1 s settle (60 s of rig time), %d runs: min %.3f s, median %.3f s, mean %.3f s wall; rig time / wall time = %.0fx\n", n, t[1], t[int((n+1)/2)], s/n, 60/t[int((n+1)/2)] }'
