#!/usr/bin/env bash
# bulge rebake against a shell loop of bulge bake (docs/rebake.md, "Speed"): COUNT copies of the
# demo arm in one project (default 100), baked once by a loop of `bulge bake` and once by
# `bulge rebake` (a pool of one bake per core); prints both wall times and their ratio. Not a
# test: timings depend on the machine and on what else runs on it.
#
#   bench/rebake_bench.sh [BULGE] [COUNT]     (BULGE defaults to build/bin/bulge)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
bulge=$(realpath "${1:-$here/build/bin/bulge}")
count=${2:-100}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

"$bulge" demo "$work/demo" >/dev/null
"$bulge" init "$work/proj" >/dev/null
for i in $(seq -w 1 "$count"); do cp "$work/demo/wire/arm.gltf" "$work/proj/wire/arm$i.gltf"; done
cd "$work/proj"

now() { echo "$EPOCHREALTIME"; }
mkdir -p loop

start=$(now)
for scene in wire/*.gltf; do
  name=$(basename "$scene" .gltf)
  "$bulge" bake "$scene" -o "loop/${name}_bulged.glb" >/dev/null
done
loop=$(awk -v a="$(now)" -v b="$start" 'BEGIN { print a - b }')

start=$(now)
"$bulge" rebake >/dev/null
rebake=$(awk -v a="$(now)" -v b="$start" 'BEGIN { print a - b }')

[ "$("$bulge" rebake --dry-run --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["stale"])')" = 0 ] ||
  { echo "rebake left stale bakes" >&2; exit 1; }

printf 'machine: %s, %s cores\n' "$(uname -m) $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')" "$(nproc)"
printf '%d scenes, demo arm\n' "$count"
printf 'loop of bulge bake: %.2f s\n' "$loop"
printf 'bulge rebake:       %.2f s\n' "$rebake"
printf 'ratio (loop / rebake): %.2f\n' "$(awk -v a="$loop" -v b="$rebake" 'BEGIN { print a / b }')"
