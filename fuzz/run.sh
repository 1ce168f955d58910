#!/usr/bin/env bash
# fuzz/run.sh BINDIR SECONDS: runs every libFuzzer target in BINDIR (*_fuzzer)
# for SECONDS each. A target NAME_fuzzer gets fuzz/NAME.dict as its dictionary
# and starts from fuzz/NAME_corpus when they exist. The corpus is copied to a
# temporary folder first, so the repository is never modified by a run.
# Exits 1 on any finding (crash, broken invariant, timeout, leak, out of
# memory) and keeps that target's folder, with the input that caused it;
# exits 2 when BINDIR holds no fuzzer.
set -euo pipefail

if [ $# -ne 2 ]; then
  echo "usage: fuzz/run.sh BINDIR SECONDS" >&2
  exit 2
fi
bindir=$1
seconds=$2
here=$(cd "$(dirname "$0")" && pwd)

fuzzers=()
for candidate in "$bindir"/*_fuzzer; do
  [ -f "$candidate" ] && [ -x "$candidate" ] && fuzzers+=("$candidate")
done
if [ ${#fuzzers[@]} -eq 0 ]; then
  echo "fuzz: no *_fuzzer in $bindir (build with make fuzz)" >&2
  exit 2
fi

failed=()
for fuzzer in "${fuzzers[@]}"; do
  name=$(basename "$fuzzer" _fuzzer)
  work=$(mktemp -d "${TMPDIR:-/tmp}/bulgekit-fuzz-$name.XXXXXX")
  mkdir -p "$work/corpus" "$work/artifacts"
  if [ -d "$here/${name}_corpus" ]; then cp -R "$here/${name}_corpus/." "$work/corpus/"; fi
  args=(-max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
        -artifact_prefix="$work/artifacts/")
  if [ -f "$here/$name.dict" ]; then args+=(-dict="$here/$name.dict"); fi
  echo "fuzz: $name for ${seconds}s (corpus $(ls "$work/corpus" | wc -l) files)"
  if "$fuzzer" "${args[@]}" "$work/corpus" >"$work/log" 2>&1 &&
     [ -z "$(ls -A "$work/artifacts")" ]; then
    grep -E '^stat::number_of_executed_units|^Done [0-9]+ runs' "$work/log" | sed "s/^/fuzz: $name: /" || true
    rm -rf "$work"
  else
    echo "fuzz: $name FOUND A PROBLEM; log and inputs kept in $work" >&2
    tail -n 40 "$work/log" >&2
    ls -l "$work/artifacts" >&2 || true
    failed+=("$name")
  fi
done

if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: findings in ${failed[*]}" >&2
  exit 1
fi
echo "fuzz: no findings"
