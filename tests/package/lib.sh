# Shared by the package tests: the installed prefix and how to configure a
# small project against it, with the compiler and sanitizer flags of this build.
# Set by tests/CMakeLists.txt: PACKAGE_PREFIX, SOURCE_DIR, WORK_ROOT, CXX,
# CXX_FLAGS, LAUNCHER.
set -euo pipefail
: "${PACKAGE_PREFIX:?}" "${SOURCE_DIR:?}" "${WORK_ROOT:?}"

fail() {
  echo "FAIL: $*" >&2
  exit 1
}

# configure_against_prefix SOURCE BUILD: a Release build of SOURCE that finds
# bulgekit only in the installed prefix (the build tree is not on any path).
configure_against_prefix() {
  local source=$1 build=$2
  rm -rf "$build"
  cmake -S "$source" -B "$build" -G "Unix Makefiles" -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_PREFIX_PATH="$PACKAGE_PREFIX" -DCMAKE_FIND_PACKAGE_NO_PACKAGE_REGISTRY=ON \
    -DCMAKE_CXX_COMPILER="$CXX" -DCMAKE_CXX_FLAGS="${CXX_FLAGS:-}" \
    -DCMAKE_EXE_LINKER_FLAGS="${CXX_FLAGS:-}" ${LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER="$LAUNCHER"} \
    >"$build.configure.log" 2>&1 || { cat "$build.configure.log" >&2; fail "cannot configure $source against $PACKAGE_PREFIX"; }
}
