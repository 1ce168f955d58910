#!/usr/bin/env bash
# The picture commands through the real binary: plot and render, their
# outputs and their refusals. BULGE, SOURCE_DIR and WORK_ROOT come from CTest.
set -uo pipefail
work="$WORK_ROOT/pictures_cli"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
if [ -f "$SOURCE_DIR/tests/cli/lib.sh" ]; then
  # shellcheck source=/dev/null
  source "$SOURCE_DIR/tests/cli/lib.sh"
fi
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
expect_exit() {  # expect_exit CODE COMMAND...
  local want=$1; shift
  "$@" >"$work/out" 2>"$work/err"; local got=$?
  [ "$got" -eq "$want" ] || fail "'$*' exited $got, wanted $want; stderr: $(cat "$work/err")"
}
expect_in() {  # expect_in FILE TEXT
  grep -qF -- "$2" "$1" || fail "$1 lacks '$2': $(head -c 600 "$1")"
}
is_png() {  # is_png FILE WIDTH [HEIGHT]: the PNG signature and the IHDR size
  local header
  header=$(od -An -tx1 -N24 "$1" | tr -d ' \n')
  [ "${header:0:16}" = "89504e470d0a1a0a" ] || { fail "$1 is not a PNG"; return; }
  local w=$((16#${header:32:8})) h=$((16#${header:40:8}))
  [ "$w" -eq "$2" ] || fail "$1 is ${w} wide, wanted $2"
  [ -z "${3:-}" ] || [ "$h" -eq "$3" ] || fail "$1 is ${h} high, wanted $3"
}

catalogue="$SOURCE_DIR/data/bulge_types"

# plot: by code and by name, PNG and SVG, default and chosen sizes.
expect_exit 0 "$BULGE" plot "$catalogue" 5 -o "$work/generic.png"
is_png "$work/generic.png" 1200 800
expect_in "$work/out" "Generic"
expect_exit 0 "$BULGE" plot "$catalogue" Biceps -o "$work/biceps.svg" --width 900 --height 600
expect_in "$work/biceps.svg" "<svg"
expect_in "$work/biceps.svg" 'width="900'
expect_exit 0 "$BULGE" plot "$catalogue" Biceps -o "$work/small.png" --width 600 --height 400
is_png "$work/small.png" 600 400

# plot from a project's catalogue.
expect_exit 0 "$BULGE" init "$work/p"
expect_exit 0 "$BULGE" plot --project "$work/p" Triceps -o "$work/triceps.png"
is_png "$work/triceps.png" 1200 800

# plot refusals: unknown code or name (1), bad output or missing file (2).
expect_exit 1 "$BULGE" plot "$catalogue" 4242 -o "$work/none.png"
expect_in "$work/err" "4242"
[ -e "$work/none.png" ] && fail "a refused plot wrote a file"
expect_exit 1 "$BULGE" plot "$catalogue" "No Such Bulge" -o "$work/none.png"
expect_in "$work/err" "No Such Bulge"
expect_exit 2 "$BULGE" plot "$catalogue" 5 -o "$work/generic.pdf"
expect_in "$work/err" ".png or .svg"
expect_exit 2 "$BULGE" plot "$work/missing_bulge_types" 5 -o "$work/none.png"
expect_exit 2 "$BULGE" plot "$catalogue" 5 -o "$work/no/such/dir/x.png"
expect_exit 0 "$BULGE" plot --help
expect_in "$work/out" "Example"

# render: the demo's arm, single and compare.
expect_exit 0 "$BULGE" demo "$work/demo"
scene="$work/demo/wire/arm.gltf"
if [ -f "$scene" ]; then
  expect_exit 0 "$BULGE" render "$scene" --time 1 --size 256 -o "$work/arm.png"
  is_png "$work/arm.png" 256 256
  expect_exit 0 "$BULGE" render "$scene" --time 1 --view 3q --size 200 --compare -o "$work/arm_compare.png"
  is_png "$work/arm_compare.png" 600
  expect_in "$work/out" "mm"
  for view in front side top 3q; do
    expect_exit 0 "$BULGE" render "$scene" --view "$view" --size 64 --samples 4 -o "$work/arm_$view.png"
  done
  expect_exit 2 "$BULGE" render "$scene" --view back -o "$work/x.png"
  expect_exit 2 "$BULGE" render "$scene" -o "$work/x.jpg"
  expect_exit 1 "$BULGE" render "$scene" --animation nope -o "$work/x.png"
  # A code the catalogue lacks: the error names it.
  cp "$scene" "$work/demo/wire/bad.gltf"
  printf 'bulge: "Other" code: 9\nangle: 0\n0 0 0\n1 1 0\n' >"$work/other_types"
  expect_exit 1 "$BULGE" render "$work/demo/wire/bad.gltf" --catalogue "$work/other_types" --size 64 -o "$work/x.png"
  expect_in "$work/err" "2"
  [ -e "$work/x.png" ] && fail "a refused render wrote a file"
else
  fail "bulge demo made no scene to render"
fi

# render refusals: a scene with no mesh (1), a missing scene (2).
cat >"$work/empty.gltf" <<'JSON'
{"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"name": "lonely"}]}
JSON
expect_exit 1 "$BULGE" render "$work/empty.gltf" -o "$work/x.png"
expect_in "$work/err" "no skinned triangle mesh"
[ -e "$work/x.png" ] && fail "a refused render wrote a file"
expect_exit 2 "$BULGE" render "$work/missing.gltf" -o "$work/x.png"
expect_in "$work/err" "missing.gltf"
expect_exit 0 "$BULGE" render --help
expect_in "$work/out" "Example"

if [ "$failures" -ne 0 ]; then
  echo "$failures failure(s)"
  exit 1
fi
echo "pictures CLI: all passed"
