#!/usr/bin/env bash
# examples/ built against the installed package with find_package, then run:
# the default catalogue's Generic (code 5) on the demo arm at full bend, and a
# catalogue whose code 5 moves nothing.
source "$(dirname "$0")/lib.sh"
build="$WORK_ROOT/examples"
configure_against_prefix "$SOURCE_DIR/examples" "$build"
cmake --build "$build" -j2 >"$build.build.log" 2>&1 || { cat "$build.build.log" >&2; fail "examples/ does not build"; }
grep -q "$PACKAGE_PREFIX/lib/cmake/bulgekit" "$build/CMakeCache.txt" || fail "bulgekit was not found in the prefix"

out=$("$build/deform_frame") || fail "deform_frame failed: $out"
echo "$out"
# The elbow bends 120 degrees at t = 1 s (docs/scenes.md); with the bulge's
# angle of 90 the amount is clamp(120 / 90, 0, 1) = 1 (docs/deformer.md).
[[ $out == *"1 bulge(s); bend 120.0 degrees, amount 1.000;"* ]] || fail "unexpected output: $out"
[[ $out != *"largest move 0.0000 m"* ]] || fail "Generic moved no vertex"

flat="$WORK_ROOT/flat_bulge_types"
printf 'bulge: "Flat" code: 5\nangle: 0\n0 0 0\n1 1 0\n' >"$flat"
out=$("$build/deform_frame" "$flat") || fail "deform_frame $flat failed: $out"
echo "$out"
[[ $out == *"amount 1.000; largest move 0.0000 m"* ]] || fail "a flat definition moved the skin: $out"

if "$build/deform_frame" "$WORK_ROOT/no_such_catalogue" 2>"$WORK_ROOT/err"; then fail "a missing catalogue was accepted"; fi
grep -q "no_such_catalogue" "$WORK_ROOT/err" || fail "the error does not name the file: $(cat "$WORK_ROOT/err")"
echo "package: examples/ built and ran against the installed package"
