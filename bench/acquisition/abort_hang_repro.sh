#!/usr/bin/env bash
# The issue-10 report's abort hang, as it was reported: `rheovane abort` at 3.1 s and 4.4 s into
# a --dwell 2 sweep on the steel surrogate with pace = 1, on a loaded 2-core machine (BURNERS busy
# shell loops at the daemon's priority). Prints, per trial, the time from the abort command to the
# sweep command's exit and the count of trials over 5 s.
# Usage: bench/acquisition/abort_hang_repro.sh BUILD_DIR [TRIALS=9] [BURNERS=3] [PORT=7495]
set -euo pipefail
build=$(realpath "$1"); trials=${2:-9}; burners=${3:-3}; port=${4:-7495}
src=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d); cd "$work"
sed 's/^pace = 0.0.*/pace = 1.0/' "$src/scenes/surrogate-steel.toml" > paced.toml
"$build/daemon/rheovaned" --emulate paced.toml --port "$port" --runs-dir runs --log-level warn > daemon.log 2>&1 &
daemon=$!
burn=()
for _ in $(seq 1 "$burners"); do (while :; do :; done) & burn+=($!); done
cleanup() { kill "${burn[@]}" "$daemon" 2> /dev/null || true; wait 2> /dev/null || true; rm -rf "$work"; }
trap cleanup EXIT
cli=("$build/cli/rheovane" --url "http://127.0.0.1:$port")
for _ in $(seq 1 50); do "${cli[@]}" status > /dev/null 2>&1 && break; sleep 0.2; done
hung=0
for i in $(seq 1 "$trials"); do
  for at in 3.1 4.4; do
    "${cli[@]}" sweep --material steel --amplitude-mm 0.026 --freq 100:200:10 --dwell 2 > /dev/null 2> sweep.err &
    sweep=$!
    sleep "$at"
    t0=$(date +%s.%N)
    "${cli[@]}" abort > /dev/null 2>&1 || true
    wait "$sweep" || true
    took=$(echo "$(date +%s.%N) - $t0" | bc)
    if (( $(echo "$took > 5" | bc) )); then hung=$((hung + 1)); fi
    printf 'trial %d, abort at %s s: sweep ended %.2f s after the abort; %s\n' "$i" "$at" "$took" "$(tail -n 1 sweep.err | cut -c1-110)"
  done
done
echo "over 5 s: $hung of $((2 * trials))"
