#!/usr/bin/env bash
# The tree is kept formatted with the committed .clang-format.
set -euo pipefail
cd "$1"
if ! command -v clang-format >/dev/null; then
  echo "clang-format is not installed (scripts/setup.sh installs it)"
  exit 1
fi
mapfile -t files < <(git ls-files '*.h' '*.cpp' 2>/dev/null || find include src tools tests bench fuzz -name '*.h' -o -name '*.cpp')
if [ ${#files[@]} -eq 0 ]; then
  echo "format: no C++ files found"
  exit 1
fi
clang-format --dry-run --Werror "${files[@]}"
echo "format: ${#files[@]} files formatted"
