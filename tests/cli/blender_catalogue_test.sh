#!/usr/bin/env bash
# The Blender add-on reads misc_data/bulge_types itself (blender/bulgekit_blender/catalogue.py,
# docs/blender.md): its definitions, skipped definitions and diagnostics (message, line,
# column) must be those of `bulge list --json` on the repository's catalogues, the format
# tests' hostile ones, the fuzz corpus and generated edge cases and mutants.
set -euo pipefail
source "$SOURCE_DIR/tests/cli/lib.sh"

work="$WORK_ROOT/blender_catalogue"
rm -rf "$work"
mkdir -p "$work"
seeds=("$SOURCE_DIR/data/bulge_types" "$SOURCE_DIR"/tests/data/format/valid/*.bulge_types)
python3 "$SOURCE_DIR/tests/blender/make_hostile_catalogues.py" "$work" "${seeds[@]:0:6}"

files=("$SOURCE_DIR/data/bulge_types" "$SOURCE_DIR"/tests/data/format/*/*.bulge_types
       "$SOURCE_DIR"/fuzz/format_corpus/* "$work"/*.bulge_types)
run python3 "$SOURCE_DIR/tests/blender/catalogue_check.py" "$BULGE" \
  "$SOURCE_DIR/blender/bulgekit_blender" "${files[@]}"
[ "$status" = 0 ] || fail "the add-on's reader differs from bulge list --json"$'\n'"$out"$'\n'"$err"
echo "$out"
assert_contains "$out" "catalogue reader agrees with bulge list --json"

# The comparison itself can fail: a reader that drops a diagnostic is caught.
mkdir -p "$work/broken"
sed 's/self.result.diagnostics.append(reason)/pass/' \
  "$SOURCE_DIR/blender/bulgekit_blender/catalogue.py" >"$work/broken/catalogue.py"
run python3 "$SOURCE_DIR/tests/blender/catalogue_check.py" "$BULGE" "$work/broken" \
  "$SOURCE_DIR/tests/data/format/invalid/code_hex.bulge_types"
[ "$status" = 1 ] || fail "a reader without its errors was not caught (exit $status)"
assert_contains "$err" "diagnostics differ"
