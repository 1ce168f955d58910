#!/usr/bin/env bash
# The picture commands through the real binary: plot and render, their
# outputs and their refusals. BULGE, SOURCE_DIR and WORK_ROOT come from CTest.
set -uo pipefail
# shellcheck source=/dev/null
source "$SOURCE_DIR/tests/cli/lib.sh"
work="$WORK_ROOT/pictures_cli"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || fail "cannot make $work"

# assert_png FILE WIDTH [HEIGHT]: the PNG signature and the IHDR size.
assert_png() {
  [ -f "$1" ] || fail "$1 was not written"
  local header
  header=$(od -An -tx1 -N24 "$1" | tr -d ' \n')
  assert_eq "${header:0:16}" "89504e470d0a1a0a" "$1 starts with the PNG signature"
  assert_eq "$((16#${header:32:8}))" "$2" "the width of $1"
  if [ -n "${3:-}" ]; then assert_eq "$((16#${header:40:8}))" "$3" "the height of $1"; fi
}

# assert_file_contains FILE TEXT
assert_file_contains() {
  [ -f "$1" ] || fail "$1 was not written"
  assert_contains "$(cat "$1")" "$2" "$1 holds [$2]"
}

# assert_absent FILE WHAT
assert_absent() {
  if [ -e "$1" ]; then fail "$2 wrote $1"; fi
}

catalogue="$SOURCE_DIR/data/bulge_types"

# plot: by code and by name, PNG and SVG, default and chosen sizes.
assert_exit 0 "$BULGE" plot "$catalogue" 5 -o "$work/generic.png"
assert_png "$work/generic.png" 1200 800
assert_contains "$out" "Generic" "plot says which bulge it drew"
assert_exit 0 "$BULGE" plot "$catalogue" Biceps -o "$work/biceps.svg" --width 900 --height 600
assert_file_contains "$work/biceps.svg" "<svg"
assert_file_contains "$work/biceps.svg" 'width="900'
assert_exit 0 "$BULGE" plot "$catalogue" Biceps -o "$work/small.png" --width 600 --height 400
assert_png "$work/small.png" 600 400

# plot from a project's catalogue.
assert_exit 0 "$BULGE" init "$work/p"
assert_exit 0 "$BULGE" plot --project "$work/p" Triceps -o "$work/triceps.png"
assert_png "$work/triceps.png" 1200 800

# plot refusals: unknown code or name (1), bad output or missing file (2).
assert_exit 1 "$BULGE" plot "$catalogue" 4242 -o "$work/none.png"
assert_contains "$err" "4242" "the refusal names the unknown code"
assert_absent "$work/none.png" "a refused plot"
assert_exit 1 "$BULGE" plot "$catalogue" "No Such Bulge" -o "$work/none.png"
assert_contains "$err" "No Such Bulge" "the refusal names the unknown bulge"
assert_exit 2 "$BULGE" plot "$catalogue" 5 -o "$work/generic.pdf"
assert_contains "$err" ".png or .svg" "the refusal says which outputs there are"
assert_exit 2 "$BULGE" plot "$work/missing_bulge_types" 5 -o "$work/none.png"
assert_exit 2 "$BULGE" plot "$catalogue" 5 -o "$work/no/such/dir/x.png"
assert_exit 0 "$BULGE" plot --help
assert_contains "$out" "Example" "plot --help shows an example"

# render: the demo's arm, single and compare.
assert_exit 0 "$BULGE" demo "$work/demo"
scene="$work/demo/wire/arm.gltf"
[ -f "$scene" ] || fail "bulge demo made no scene to render"
assert_exit 0 "$BULGE" render "$scene" --time 1 --size 256 -o "$work/arm.png"
assert_png "$work/arm.png" 256 256
assert_exit 0 "$BULGE" render "$scene" --time 1 --view 3q --size 200 --compare -o "$work/arm_compare.png"
assert_png "$work/arm_compare.png" 600
assert_contains "$out" "mm" "render --compare reports the displacement"
for view in front side top 3q; do
  assert_exit 0 "$BULGE" render "$scene" --view "$view" --size 64 --samples 4 -o "$work/arm_$view.png"
done
assert_exit 2 "$BULGE" render "$scene" --view back -o "$work/x.png"
assert_exit 2 "$BULGE" render "$scene" -o "$work/x.jpg"
assert_exit 1 "$BULGE" render "$scene" --animation nope -o "$work/x.png"
# A code the catalogue lacks: the error names it.
cp "$scene" "$work/demo/wire/bad.gltf"
printf 'bulge: "Other" code: 9\nangle: 0\n0 0 0\n1 1 0\n' >"$work/other_types"
assert_exit 1 "$BULGE" render "$work/demo/wire/bad.gltf" --catalogue "$work/other_types" --size 64 -o "$work/x.png"
assert_contains "$err" "2" "the refusal names the code the catalogue lacks"
assert_absent "$work/x.png" "a refused render"

# render refusals: a scene with no mesh (1), a missing scene (2).
cat >"$work/empty.gltf" <<'JSON'
{"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"name": "lonely"}]}
JSON
assert_exit 1 "$BULGE" render "$work/empty.gltf" -o "$work/x.png"
assert_contains "$err" "no skinned triangle mesh" "the refusal says what the scene lacks"
assert_absent "$work/x.png" "a refused render"
assert_exit 2 "$BULGE" render "$work/missing.gltf" -o "$work/x.png"
assert_contains "$err" "missing.gltf" "the refusal names the missing scene"
assert_exit 0 "$BULGE" render --help
assert_contains "$out" "Example" "render --help shows an example"

echo "pictures CLI: all passed"
