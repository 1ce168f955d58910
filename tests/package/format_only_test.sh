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

link_line() { cat "$build/CMakeFiles/$1.dir/link.txt"; }
heavy='cairo|httplib|tinygltf|assimp'
link_line format_only | grep -q 'libbulgekit_format\.a' || fail "format_only does not link bulgekit_format: $(link_line format_only)"
if link_line format_only | grep -Eo "[^ ]*($heavy)[^ ]*"; then fail "format_only links the libraries above"; fi
if ldd "$build/format_only" | grep -E "$heavy"; then fail "format_only loads the libraries above"; fi
link_line pictures_control | grep -q cairo || fail "the control's link line has no cairo: the check above sees nothing"
ldd "$build/pictures_control" | grep -q libcairo || fail "the control does not load cairo"
echo "package: bulgekit::format links none of $heavy"
