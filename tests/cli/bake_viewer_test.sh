#!/usr/bin/env bash
# Baked files as three.js plays them (docs/baking.md): the demo arm and Debian's
# BCN_Epileptic character (assimp-testmodels, converted by assimp as the real-character
# test in tests/character_test.cpp does, with the same bulges), each animation played by
# three's GLTFLoader and AnimationMixer to 200 instants spread over its duration, every
# vertex's world position compared with `bulge deform` at the same instant (one deform
# run writes all 200 OBJs). Also: the bake's size and sparse targets, the Khronos
# validator on every bake (sparse and quantized), and a world-space OBJ of a scene whose
# skinned mesh node is rotated. BULGE, SOURCE_DIR and WORK_ROOT come from CTest.
set -uo pipefail
source "$SOURCE_DIR/tests/cli/lib.sh"
fresh_work bake_viewer
three="$SOURCE_DIR/tests/tools/three_check.mjs"
instants=200


# matches_three SCENE BAKED LIMIT [COUNT]: every animation of BAKED, played by three.js to
# COUNT instants (default $instants), is within LIMIT of `bulge deform SCENE` (a fraction
# of the largest bulge displacement, or abs:D).
matches_three() {
  local scene=$1 baked=$2 limit=$3 count=${4:-$instants} animation name times time args
  run node "$three" animations "$baked"
  [ "$status" -eq 0 ] || fail "three.js cannot load $baked: $err"
  [ -n "$out" ] || fail "$baked has no animation"
  while IFS= read -r animation; do
    name=$(basename "$baked" .glb)_$(printf '%s' "$animation" | tr -c 'A-Za-z0-9_' '_')
    run node "$three" times "$baked" "$animation" "$count"
    [ "$status" -eq 0 ] || fail "no instants for '$animation' of $baked: $err"
    times=$out
    args=()
    while IFS= read -r time; do args+=(--time "$time"); done <<<"$times"
    mkdir -p "$work/$name"
    run "$BULGE" deform "$scene" --animation "$animation" "${args[@]}" -o "$work/$name/f_###.obj"
    [ "$status" -eq 0 ] || fail "deform of $scene at $count instants failed: $err"
    [ -f "$work/$name/f_$(printf '%03d' $((count - 1))).obj" ] || fail "deform wrote no OBJ per instant"
    run node "$three" compare "$baked" "$animation" "$count" "$work/$name/f_###.obj" "$limit"
    echo "$out"
    [ "$status" -eq 0 ] || fail "three.js and bulge deform disagree on '$animation' of $baked: $out $err"
  done <<<"$out"
}

# The demo arm: its own scene and its bake carry no validator warning.
assert_exit 0 "$BULGE" demo "$work/demo"
arm="$work/demo/wire/arm.gltf"
validates "$arm" --warnings-are-errors
validates "$work/demo/out/arm_bulged.glb" --warnings-are-errors
assert_exit 0 "$BULGE" bake "$arm" -o "$work/arm.glb"
assert_contains "$out" "keys, largest error" "bake says how many keys each channel got and the error left"
assert_contains "$out" "sparse positions and normals" "bake says the targets are sparse"
validates "$work/arm.glb" --warnings-are-errors
matches_three "$arm" "$work/arm.glb" 0.005
assert_exit 0 "$BULGE" bake "$arm" -o "$work/arm_q.glb" --quantize
assert_contains "$out" "int16" "bake says the targets are quantized"
validates "$work/arm_q.glb" --warnings-are-errors
grep -q KHR_mesh_quantization "$work/arm_q.glb" || fail "a quantized bake does not name KHR_mesh_quantization"
matches_three "$arm" "$work/arm_q.glb" 0.005 50

# A fixed rate and a coarse tolerance still bake; a bad tolerance is refused.
assert_exit 0 "$BULGE" bake "$arm" -o "$work/arm_fps.glb" --fps 10
validates "$work/arm_fps.glb" --warnings-are-errors
assert_exit 2 "$BULGE" bake "$arm" -o "$work/never.glb" --tolerance 0
assert_contains "$err" "--tolerance" "a zero tolerance is named"
[ -e "$work/never.glb" ] && fail "a refused bake wrote its output"

# A skinned mesh node with a rotation and a translation (glTF ignores both): the
# world-space OBJ is what three.js shows; the mesh-space one is not.
python3 - "$arm" "$work/demo/wire/rotated.gltf" <<'EOF' || fail "cannot write the rotated scene"
import json, math, sys
scene = json.load(open(sys.argv[1]))
for node in scene["nodes"]:
    if node.get("name") == "arm":
        half = math.radians(-90) / 2
        node["rotation"] = [math.sin(half), 0, 0, math.cos(half)]
        node["translation"] = [0.5, 0.25, -1.0]
json.dump(scene, open(sys.argv[2], "w"))
EOF
cp "$work/demo/wire/rotated.gltf" "$work/demo/wire/rotated_plain.gltf"
assert_exit 0 "$BULGE" unassign "$work/demo/wire/rotated_plain.gltf" shoulder
assert_exit 0 "$BULGE" deform "$work/demo/wire/rotated_plain.gltf" --time 0 --time 1 --time 2 \
  -o "$work/plain_#.obj"
assert_contains "$out" "in world space" "deform says the OBJ is in world space"
run node "$three" compare "$work/demo/wire/rotated_plain.gltf" elbow_bend 3 "$work/plain_#.obj" abs:2e-6
echo "$out"
[ "$status" -eq 0 ] || fail "the world-space OBJ of a rotated mesh node is not what three.js shows: $out $err"
assert_exit 0 "$BULGE" deform "$work/demo/wire/rotated_plain.gltf" --time 0 --time 1 --time 2 \
  --space mesh -o "$work/mesh_#.obj"
run node "$three" compare "$work/demo/wire/rotated_plain.gltf" elbow_bend 3 "$work/mesh_#.obj" abs:2e-6
[ "$status" -eq 1 ] || fail "the mesh-space OBJ of a rotated mesh node matched three's world positions: $out $err"
assert_exit 2 "$BULGE" deform "$work/demo/wire/rotated_plain.gltf" --time 0 --time 1 -o "$work/x.obj"
assert_contains "$err" "#" "several --time values without a '#' in the name are refused"
assert_exit 0 "$BULGE" bake "$work/demo/wire/rotated.gltf" -o "$work/rotated.glb"
validates "$work/rotated.glb"
matches_three "$work/demo/wire/rotated.gltf" "$work/rotated.glb" 0.005 20

# BCN_Epileptic with its upper arms and thighs bulged.
bcn_character "$work/p"
cp "$character" "$work/BCN_Epileptic_source.glb"
bulge_bcn_limbs "$character"
assert_exit 0 "$BULGE" bake "$character" -o "$work/BCN_Epileptic_bulged.glb"
echo "$out"
validates "$work/BCN_Epileptic_bulged.glb"
run node "$three" targets "$work/BCN_Epileptic_bulged.glb" "$work/BCN_Epileptic_source.glb" 1.15
echo "$out"
[ "$status" -eq 0 ] || fail "the bake of BCN_Epileptic is too large or not sparse: $out $err"
matches_three "$character" "$work/BCN_Epileptic_bulged.glb" 0.005
assert_exit 0 "$BULGE" bake "$character" -o "$work/BCN_Epileptic_q.glb" --quantize
validates "$work/BCN_Epileptic_q.glb"

echo "PASS"
