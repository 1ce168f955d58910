#!/usr/bin/env bash
# A program that links bulgekit::format alone, from the installed package, has
# no cairo, cpp-httplib, tinygltf or assimp on its link line nor among the
# libraries it loads; a program that links bulgekit::pictures, the control,
# has cairo on both (so the checks can see one).
source "$(dirname "$0")/lib.sh"
build="$WORK_ROOT/format_only"
configure_against_prefix "$SOURCE_DIR/tests/package/format_only" "$build"
cmake --build "$build" -j2 >"$build.build.log" 2>&1 || { cat "$build.build.log" >&2; fail "the format-only program does not build"; }

expected=$(grep -c '^bulge:' "$SOURCE_DIR/data/bulge_types")
out=$("$build/format_only") || fail "format_only failed: $out"
[ "$out" = "$expected definitions" ] || fail "format_only printed '$out', not '$expected definitions'"

# Each listing is taken whole before it is searched: `ldd … | grep -q` under pipefail fails
# when grep stops reading early and ldd dies of SIGPIPE (as it did in CI).
format_link=$(cat "$build/CMakeFiles/format_only.dir/link.txt")
control_link=$(cat "$build/CMakeFiles/pictures_control.dir/link.txt")
format_loads=$(ldd "$build/format_only")
control_loads=$(ldd "$build/pictures_control")
heavy='cairo|httplib|tinygltf|assimp'
grep -q 'libbulgekit_format\.a' <<<"$format_link" || fail "format_only does not link bulgekit_format: $format_link"
if grep -Eo "[^ ]*($heavy)[^ ]*" <<<"$format_link"; then fail "format_only links the libraries above"; fi
if grep -E "$heavy" <<<"$format_loads"; then fail "format_only loads the libraries above"; fi
grep -q cairo <<<"$control_link" || fail "the control's link line has no cairo: the check above sees nothing"
grep -q libcairo <<<"$control_loads" || fail "the control does not load cairo: $control_loads"
echo "package: bulgekit::format links none of $heavy"
