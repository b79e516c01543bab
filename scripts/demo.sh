#!/usr/bin/env bash
# The main job on the emulated rig: install, build, start rheovaned on the surrogate scene, run a
# short sweep with the CLI (progress, then the table and f1/f2), list the stored run, stop.
set -euo pipefail
cd "$(dirname "$0")/.."

./scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release --target rheovaned rheovane

SCENE="${SCENE:-scenes/surrogate-steel.toml}"
RUNS_DIR="${RUNS_DIR:-runs}"
BIN=build/release
LOG="$(mktemp --suffix=.log)"  # rheovaned's log for this demo

"$BIN/daemon/rheovaned" --emulate "$SCENE" --port 0 --runs-dir "$RUNS_DIR" >"$LOG.out" 2>"$LOG" &
DAEMON=$!
trap 'kill -TERM $DAEMON 2>/dev/null || true; wait $DAEMON 2>/dev/null || true' EXIT

for _ in $(seq 1 100); do
  grep -q "listening on" "$LOG.out" 2>/dev/null && break
  kill -0 $DAEMON 2>/dev/null || { echo "rheovaned failed to start:"; cat "$LOG"; exit 1; }
  sleep 0.1
done
URL="$(awk '/listening on/ {print $4}' "$LOG.out")"
echo "== rheovaned on the emulated rig ($SCENE) at $URL"
"$BIN/cli/rheovane" --url "$URL" status
echo
echo "== rheovane sweep --material steel --amplitude-mm 0.026 --freq 30:700:20 --dwell 2"
"$BIN/cli/rheovane" --url "$URL" sweep --material steel --amplitude-mm 0.026 --freq 30:700:20 --dwell 2
echo
echo "== rheovane runs"
"$BIN/cli/rheovane" --url "$URL" runs
echo
RUN_FILE="$("$BIN/cli/rheovane" --url "$URL" --json runs | awk -F'"' '/"file"/ {print $4; exit}')"
if [ -n "$RUN_FILE" ]; then
  echo "== rheovane plot $RUN_FILE -o ${RUN_FILE%.h5}.png"
  "$BIN/cli/rheovane" --url "$URL" plot "$RUN_FILE" -o "${RUN_FILE%.h5}.png"
  echo
fi
echo "(daemon log: $LOG; run files in $RUNS_DIR/, readable with h5dump, h5py or 'rheovane plot')"
echo "(the daemon stops with this script; start your own with: $BIN/daemon/rheovaned --emulate $SCENE,"
echo " then 'rheovane --url http://127.0.0.1:7410 status' from $BIN/cli)"
