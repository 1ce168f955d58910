#!/usr/bin/env bash
# The three.js runtime (runtime/three/bulgekit_runtime.js, docs/runtime.md) against
# `bulge deform`, in node: the demo arm's bake and Debian's BCN_Epileptic (as
# bake_viewer_test.sh makes it), posed in ways no baked clip holds (random driver
# rotations within ±150 degrees, two clips blended 30/70, a clip played on a bake that
# had no animation; and a driver without a child, whose bend is Q's whole angle); every
# vertex within 0.1 % of the largest bulge displacement. Also:
# update() allocates nothing, and a record of another version is refused by name.
# BULGE, SOURCE_DIR and WORK_ROOT come from CTest.
set -uo pipefail
source "$SOURCE_DIR/tests/cli/lib.sh"
fresh_work runtime_three
check="$SOURCE_DIR/tests/tools/runtime_check.mjs"
limit=0.001

# matches POSED_AS BAKED SCENE CASE [CLIPS]: the runtime's pose of BAKED is bulge deform's.
matches() {
  local name=$1 baked=$2 scene=$3 kind=$4
  shift 4
  run node "$check" pose "$BULGE" "$baked" "$scene" "$kind" "$work/$name" "$limit" "$@"
  echo "$out"
  [ "$status" -eq 0 ] || fail "the runtime and bulge deform disagree ($name): $out $err"
}

# The demo: its bake carries the record and two clips, and stays valid.
assert_exit 0 "$BULGE" demo "$work/demo"
arm="$work/demo/wire/arm.gltf"
arm_baked="$work/demo/out/arm_bulged.glb"
validates "$arm_baked" --warnings-are-errors
# The poses go into the scene the demo baked (its own clips do not matter to them).
matches arm_random "$arm_baked" "$arm" random
matches arm_blend "$arm_baked" "$arm" blend
# A bake of the arm without animations, then the demo's clips played on it.
python3 - "$arm" "$work/demo/wire/still.gltf" <<'EOF2' || fail "cannot write the still arm"
import json, sys
scene = json.load(open(sys.argv[1]))
scene.pop("animations", None)
json.dump(scene, open(sys.argv[2], "w"))
EOF2
assert_exit 0 "$BULGE" bake "$work/demo/wire/still.gltf" -o "$work/still.glb"
matches arm_clip "$work/still.glb" "$work/demo/wire/still.gltf" clip "$arm_baked"

# A driver without a child joint (the hand): the whole-angle mode, axis null.
cp "$arm" "$work/demo/wire/hand.gltf"
assert_exit 0 "$BULGE" assign "$work/demo/wire/hand.gltf" shoulder 2 --driver hand
assert_exit 0 "$BULGE" bake "$work/demo/wire/hand.gltf" -o "$work/hand.glb"
grep -q '"axis":null' "$work/hand.glb" || fail "the hand-driven bulge's record has an axis"
matches arm_hand "$work/hand.glb" "$work/demo/wire/hand.gltf" random

# Nothing allocated per update().
for baked in "$arm_baked" "$work/hand.glb"; do
  run node "$check" allocations "$baked"
  echo "$out"
  [ "$status" -eq 0 ] || fail "update() allocates on $baked: $out $err"
done

# A record of another version is refused, naming the mesh.
python3 - "$arm_baked" "$work/v2.glb" <<'EOF2' || fail "cannot write the version 2 file"
import json, struct, sys
data = open(sys.argv[1], "rb").read()
length = struct.unpack_from("<I", data, 12)[0]
text = data[20:20 + length].replace(b'"version":1', b'"version":2')
assert text != data[20:20 + length]
text += b" " * ((4 - len(text) % 4) % 4)
rest = data[20 + length:]
out = struct.pack("<III", 0x46546C67, 2, 20 + len(text) + len(rest)) + struct.pack("<II", len(text), 0x4E4F534A) + text + rest
open(sys.argv[2], "wb").write(out)
EOF2
run node "$check" allocations "$work/v2.glb"
[ "$status" -ne 0 ] || fail "a version 2 record was accepted"
assert_contains "$err" "version 1" "the refusal says which version the runtime reads"

# BCN_Epileptic with its upper arms and thighs bulged.
bcn_character "$work/p"
bulge_bcn_limbs "$character"
assert_exit 0 "$BULGE" bake "$character" -o "$work/BCN_Epileptic_bulged.glb"
validates "$work/BCN_Epileptic_bulged.glb"
matches bcn_random "$work/BCN_Epileptic_bulged.glb" "$character" random
matches bcn_blend "$work/BCN_Epileptic_bulged.glb" "$character" blend

echo "PASS"
