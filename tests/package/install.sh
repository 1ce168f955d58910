#!/usr/bin/env bash
# The fixture of the package tests: `cmake --install BUILD --prefix PREFIX`
# into a fresh prefix, and the files find_package(bulgekit CONFIG) needs.
source "$(dirname "$0")/lib.sh"
build=$1
rm -rf "$PACKAGE_PREFIX"
cmake --install "$build" --prefix "$PACKAGE_PREFIX" >"$WORK_ROOT/install.log" 2>&1 ||
  { cat "$WORK_ROOT/install.log" >&2; fail "cmake --install failed"; }
for f in lib/cmake/bulgekit/bulgekitConfig.cmake lib/cmake/bulgekit/bulgekitConfigVersion.cmake \
  lib/cmake/bulgekit/bulgekitTargets.cmake include/bulgekit/bulgekit.h lib/libbulgekit_format.a bin/bulge; do
  [ -f "$PACKAGE_PREFIX/$f" ] || fail "the install has no $f"
done
# Only public headers are installed.
[ ! -e "$PACKAGE_PREFIX/include/bulgekit/posix_file.h" ] || fail "an internal header was installed"
echo "package: installed to $PACKAGE_PREFIX"
