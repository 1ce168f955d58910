#!/usr/bin/env bash
# The Blender add-on end to end, headless (tests/blender/addon_test.py; docs/blender.md):
# installed from build/bulgekit_blender.zip into a temporary user scripts folder, it assigns,
# bakes, imports, drives the bulge shape keys live, and matches bulge deform, on the demo arm
# and on BCN_Epileptic.
set -euo pipefail
source "$SOURCE_DIR/tests/cli/lib.sh"

command -v blender >/dev/null || fail "blender is not installed (scripts/setup.sh installs it)"
zip="$(dirname "$(dirname "$BULGE")")/bulgekit_blender.zip"
[ -f "$zip" ] || fail "no add-on zip at $zip (it is part of the default build)"

work="$WORK_ROOT/blender_addon"
rm -rf "$work"
mkdir -p "$work/scripts" "$work/config" "$work/bake"
(cd "$work" && "$BULGE" demo demo >/dev/null)
# BCN_Epileptic, converted by assimp as tests/cli/bake_viewer_test.sh does.
bcn_character "$work/bcn" "$work/bcn/wire/BCN_Epileptic.glb"

run env BLENDER_USER_SCRIPTS="$work/scripts" BLENDER_USER_CONFIG="$work/config" \
  blender -b --factory-startup --python-exit-code 1 \
  --python "$SOURCE_DIR/tests/blender/addon_test.py" -- \
  "$zip" "$BULGE" "$work/bake" "$work/demo" "$work/bcn"
echo "$out" | grep -E "(driver of|shape key values|largest difference|bone_heuristic)" || true
[ "$status" = 0 ] || fail "the Blender add-on test failed (exit $status)"$'\n'"$out"$'\n'"$err"
assert_contains "$out" "blender add-on test passed"
