#!/usr/bin/env bash
# The systemd unit we ship (packaging/systemd/rheovaned.service), pointed at this build's
# binaries, passes systemd's own checker with no complaint (an unknown or misspelt key is only a
# warning to systemd, so any output fails here), and keeps the directives the dead-man relies on
# (docs/SAFETY.md): Type=notify with a watchdog, the whole cgroup signalled on stop (so the guard
# is), and the guard's --off-now after every stop. The guard accepts the options the unit gives it.
# Usage: systemd_unit_test.sh UNIT DAEMON GUARD
set -euo pipefail
unit=$1 daemon=$2 guard=$3
command -v systemd-analyze > /dev/null || { echo "systemd-analyze missing: install the systemd package"; exit 1; }
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
sed -e "s#/usr/local/bin/rheovaned#$daemon#g; s#/usr/local/bin/rheovane-guard#$guard#g" "$unit" > "$dir/rheovaned.service"
out=$(systemd-analyze verify "$dir/rheovaned.service" 2>&1) || { echo "systemd-analyze verify failed: $out"; exit 1; }
if [ -n "$out" ]; then echo "systemd-analyze verify complained: $out"; exit 1; fi
for directive in 'Type=notify' 'WatchdogSec=' 'NotifyAccess=main' 'KillMode=control-group' 'ExecStopPost=.*--off-now' 'Restart=on-failure'; do
  grep -Eq "^$directive" "$unit" || { echo "the unit lost '$directive' (docs/SAFETY.md relies on it)"; exit 1; }
done
help=$("$guard" --help 2>&1)
for option in --off-now --report --config; do
  grep -q -- "$option" <<< "$help" || { echo "rheovane-guard has no $option, which the unit's ExecStopPost uses"; exit 1; }
done
echo "unit verified: $(grep -c . "$unit") lines, dead-man directives present"
