#!/usr/bin/env bash
# `cmake --install` puts what a lab PC needs where it belongs: the programs (each answering
# --version), their man pages, the scenes, the config, the systemd unit, the Python client,
# bash completion, the dashboard's files and the docs. Installs into a temporary prefix and removes it.
set -euo pipefail
build_dir=$1
prefix=$(mktemp -d /tmp/rheovane-install-XXXXXX)
trap 'rm -rf "$prefix"' EXIT
cmake --install "$build_dir" --prefix "$prefix" > "$prefix.log" 2>&1 || { cat "$prefix.log"; exit 1; }
rm -f "$prefix.log"
fail=0
need() { [ -e "$prefix/$1" ] || { echo "missing after install: $1"; fail=1; }; }
for p in rheovane rheovaned rheovane-sim rheovane-guard; do
  need "bin/$p"
  need "share/man/man1/$p.1"
  if [ -e "$prefix/bin/$p" ] && ! "$prefix/bin/$p" --version | grep -q "^$p [0-9]"; then
    echo "$p --version does not print '$p VERSION'"; fail=1
  fi
  if [ -e "$prefix/share/man/man1/$p.1" ] && ! grep -qF -- '\-\-version' "$prefix/share/man/man1/$p.1"; then
    echo "the man page of $p does not list its options"; fail=1
  fi
done
need share/rheovane/scenes/surrogate-steel.toml
need share/rheovane/config/rheovaned.toml
need share/rheovane/systemd/rheovaned.service
need share/rheovane/python/rheovane_client.py
need share/bash-completion/completions/rheovane
need share/doc/rheovane/SAFETY.md
need share/rheovane/web/index.html
need share/doc/rheovane/DASHBOARD.md
exit $fail
