#!/usr/bin/env bash
# Builds the whole-entry libFuzzer target (fuzz_rpc_entry.cpp) with clang++, ASan and UBSan,
# without a second full build of the project: the code a request walks through on its way in
# (router, dispatcher, handlers, limits) is compiled with clang++'s coverage and sanitizers, and
# linked against the g++ build's libraries for the rest (sweep engine, storage, the rig), which
# is uninstrumented but exercised. Both compilers use libstdc++, so the objects link together.
#   tests/fuzz/build_rpc_entry_fuzzer.sh [G++ BUILD DIR, default build/ci] -> BUILD/fuzz/fuzz_rpc_entry
# Run (docs/SECURITY.md "Input limits and fuzzing" has the figures of the long run):
#   nice -n 19 build/ci/fuzz/fuzz_rpc_entry -max_total_time=3600 -rss_limit_mb=2048 -max_len=8192 \
#     build/ci/fuzz/corpus tests/fuzz/corpus/rpc_entry
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=$(cd "${1:-$root/build/ci}" && pwd)
out=$build/fuzz
replay=fuzz_rpc_entry_replay_test
command -v clang++ >/dev/null || { echo "clang++ not found: apt-get install clang libclang-rt-14-dev" >&2; exit 2; }
mkdir -p "$out/obj" "$out/corpus"

ninja -C "$build" "$replay" >/dev/null  # the g++ libraries the fuzzer links
commands=$(ninja -C "$build" -t commands "$replay")
compile=$(grep -F 'fuzz_rpc_entry.cpp.o -c' <<<"$commands" | tail -1)
link=$(tail -1 <<<"$commands" | sed 's/ && /\n/g' | grep -F -- " -o tests/fuzz/$replay")

# The g++ compile line's definitions and include directories (in order), for clang++.
read -r -a words <<<"$compile"
flags=(-std=c++20 -O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
       -fno-sanitize=vptr)  # vptr checks need RTTI from instrumented code; the libraries are g++'s
for ((i = 0; i < ${#words[@]}; ++i)); do
  case "${words[i]}" in
    -D* | -I*) flags+=("${words[i]//\\\"/\"}") ;;
    -isystem) flags+=(-isystem "${words[i + 1]}"); ((++i)) ;;
  esac
done

# The libraries from the g++ link line, minus the test framework.
libs=()
for w in $link; do
  case "$w" in
    *gtest* | *gmock* | *.o) ;;
    *.a | *.so | *.so.* | -l* | -Wl,*) libs+=("$( [[ $w == /* || $w == -* ]] && echo "$w" || echo "$build/$w")") ;;
  esac
done

sources=(tests/fuzz/fuzz_rpc_entry.cpp tests/fuzz/libfuzzer_entry.cpp
         protocols/src/jsonrpc.cpp protocols/src/jsonrpc_limits.cpp protocols/src/jsonrpc_params.cpp
         daemon/src/http_routes.cpp daemon/src/api.cpp daemon/src/live_api.cpp daemon/src/limits.cpp)
objects=()
for s in "${sources[@]}"; do
  o=$out/obj/$(basename "$s" .cpp).o
  objects+=("$o")
  [[ $o -nt $root/$s ]] && continue  # an object newer than its source (headers: rerun after rm -r BUILD/fuzz/obj)
  echo "clang++ $s"
  clang++ "${flags[@]}" -I"$root/tests/fuzz" -DRHEOVANE_FUZZ_BODY=rheovane::fuzz::rpc_entry -c "$root/$s" -o "$o"
done
[[ ${#libs[@]} -gt 5 ]] || { echo "could not read the libraries from the g++ link line of $replay" >&2; exit 1; }
clang++ -fsanitize=fuzzer,address,undefined "${objects[@]}" "${libs[@]}" -o "$out/fuzz_rpc_entry"
echo "built $out/fuzz_rpc_entry"
