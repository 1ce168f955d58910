#!/usr/bin/env bash
# The scene commands through the real binary: init, assign, unassign, deform,
# bake, demo. BULGE, SOURCE_DIR and WORK_ROOT come from CTest.
set -uo pipefail
work="$WORK_ROOT/scene_cli"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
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

# demo: the main job, from nothing.
expect_exit 0 "$BULGE" demo "$work/demo"
expect_in "$work/out" "arm_bulged.glb"
expect_in "$work/out" "mm"
[ -f "$work/demo/misc_data/bulge_types" ] || fail "demo made no catalogue"
[ -f "$work/demo/wire/arm.gltf" ] || fail "demo made no scene"
[ -f "$work/demo/out/arm_bulged.glb" ] || fail "demo baked nothing"
node "$SOURCE_DIR/tests/tools/validate_gltf.mjs" "$work/demo/out/arm_bulged.glb" >"$work/validator" 2>&1 \
  || fail "the demo's bake fails the Khronos validator: $(cat "$work/validator")"
cmp -s "$work/demo/misc_data/bulge_types" "$SOURCE_DIR/data/bulge_types" || fail "the demo's catalogue is not the default"

# init: idempotent, installs the default catalogue once.
expect_exit 0 "$BULGE" init "$work/p"
expect_in "$work/out" "installed the default catalogue"
expect_exit 0 "$BULGE" init "$work/p"
grep -q "installed" "$work/out" && fail "a second init installed the catalogue again"
cp "$work/demo/wire/arm.gltf" "$work/p/wire/arm.gltf"

# assign / unassign on a scene in the project's wire/.
scene="$work/p/wire/arm.gltf"
expect_exit 0 "$BULGE" unassign "$scene" shoulder
expect_exit 1 "$BULGE" assign "$scene" shoulder 4242
expect_in "$work/err" "4242"
expect_in "$work/err" "shoulder"
expect_exit 1 "$BULGE" assign "$scene" no_such_joint 2
expect_in "$work/err" "no_such_joint"
expect_exit 0 "$BULGE" assign "$scene" shoulder 5 --factor 1.5 --angle 60 --mirror
[ -f "$scene.bak" ] || fail "assign kept no backup"
extras=$(python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); print([n.get("extras") for n in j["nodes"] if n.get("name")=="shoulder"][0])' "$scene")
[ "$extras" = "{'bulge_angle': 60.0, 'bulge_code': 5, 'bulge_factor': 1.5, 'bulge_mirror': True}" ] \
  || fail "assign wrote the extras $extras"

# deform: OBJ keeps the vertex order; glTF outputs are static and valid.
expect_exit 0 "$BULGE" deform "$scene" --time 1.0 -o "$work/bent.obj"
expect_exit 0 "$BULGE" deform "$scene" --time 0 -o "$work/rest.obj"
[ "$(grep -c '^v ' "$work/bent.obj")" -eq "$(grep -c '^v ' "$work/rest.obj")" ] || fail "vertex counts differ"
cmp -s "$work/bent.obj" "$work/rest.obj" && fail "the bent arm is the rest arm"
expect_exit 0 "$BULGE" deform "$scene" --frame 24 --fps 24 -o "$work/frame24.obj"
cmp -s "$work/bent.obj" "$work/frame24.obj" || fail "--frame 24 --fps 24 is not --time 1"
expect_exit 0 "$BULGE" deform "$scene" --time 1.0 -o "$work/bent.glb"
node "$SOURCE_DIR/tests/tools/validate_gltf.mjs" "$work/bent.glb" >"$work/validator" 2>&1 \
  || fail "deform .glb fails the validator: $(cat "$work/validator")"
expect_exit 0 "$BULGE" deform "$scene" --time 1.0 -o "$work/bent.gltf"
expect_exit 2 "$BULGE" deform "$scene" -o "$work/bent.stl"
expect_exit 2 "$BULGE" deform "$scene" --animation nope -o "$work/x.obj"
expect_in "$work/err" "nope"
expect_exit 2 "$BULGE" deform "$scene" --time 1 --frame 2 -o "$work/x.obj"

# bake: valid, and refused with a clear error on a code the catalogue lacks.
expect_exit 0 "$BULGE" bake "$scene" -o "$work/baked.glb"
expect_in "$work/out" "morph target"
node "$SOURCE_DIR/tests/tools/validate_gltf.mjs" "$work/baked.glb" >"$work/validator" 2>&1 \
  || fail "bake fails the validator: $(cat "$work/validator")"
expect_exit 0 "$BULGE" bake "$scene" -o "$work/baked30.glb" --fps 30
# --catalogue overrides the project: an empty catalogue lacks code 5.
: >"$work/empty_types"
expect_exit 1 "$BULGE" bake "$scene" -o "$work/never.glb" --catalogue "$work/empty_types"
expect_in "$work/err" "shoulder"
expect_in "$work/err" "5"
[ -f "$work/never.glb" ] && fail "a failed bake wrote its output"

# Bad scenes: a clear error, never a crash.
printf '{"asset":{"version":"2.0"},"nodes":[{"mesh":7}]}' >"$work/bad.gltf"
expect_exit 1 "$BULGE" deform "$work/bad.gltf" -o "$work/x.obj" --project "$work/p"
expect_in "$work/err" "bad.gltf"
head -c 100 "$work/demo/out/arm_bulged.glb" >"$work/truncated.glb"
expect_exit 1 "$BULGE" bake "$work/truncated.glb" -o "$work/x.glb" --project "$work/p"
expect_in "$work/err" "truncated.glb"
expect_exit 2 "$BULGE" deform "$work/missing.gltf" -o "$work/x.obj" --project "$work/p"

# --help of each command carries an example.
for command in init assign unassign deform bake demo; do
  "$BULGE" "$command" --help >"$work/help" 2>&1 || fail "$command --help failed"
  grep -q "Example" "$work/help" || fail "$command --help has no example"
done

if [ "$failures" -gt 0 ]; then
  echo "scene_cli: $failures failed"
  exit 1
fi
echo "scene_cli: all passed"
