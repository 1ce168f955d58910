# tests/cli/lib.sh: small assertions for the CLI tests. Source it:
#
#   source "$SOURCE_DIR/tests/cli/lib.sh"
#   run "$BULGE" check file          # sets $status, $out (stdout) and $err (stderr)
#   assert_exit 1 "$BULGE" check bad  # runs, then checks the exit status
#   assert_eq "$out" "expected" "what is compared"
#   assert_contains "$err" "error:" "what is looked at"
#
# Every assertion names what it checked when it fails, and fails the script.

# Prints the message and where in the test it failed, then ends the script with 1.
fail() {
  echo "FAIL: $*" >&2
  local i
  for ((i = 1; i < ${#BASH_SOURCE[@]}; i++)); do
    if [[ "${BASH_SOURCE[i]}" != */lib.sh ]]; then
      echo "  at ${BASH_SOURCE[i]}:${BASH_LINENO[i - 1]}" >&2
      break
    fi
  done
  exit 1
}

# run CMD ARGS...: runs the command, setting $status, and $out and $err to what
# it printed (without trailing newlines, as $(...) gives). Leaves `set -e` as it was.
run() {
  local out_file err_file errexit=0
  [[ $- == *e* ]] && errexit=1
  out_file=$(mktemp)
  err_file=$(mktemp)
  set +e
  "$@" >"$out_file" 2>"$err_file"
  status=$?
  if [ "$errexit" = 1 ]; then set -e; fi
  out=$(cat "$out_file")
  err=$(cat "$err_file")
  rm -f "$out_file" "$err_file"
}

# assert_eq ACTUAL EXPECTED [WHAT]
assert_eq() {
  if [ "$1" != "$2" ]; then
    fail "${3:-values differ}"$'\n'"  expected: [$2]"$'\n'"  actual:   [$1]"
  fi
}

# assert_contains HAYSTACK NEEDLE [WHAT]
assert_contains() {
  case "$1" in
    *"$2"*) ;;
    *) fail "${3:-text does not contain [$2]}"$'\n'"  looked for: [$2]"$'\n'"  in: [$1]" ;;
  esac
}

# assert_not_contains HAYSTACK NEEDLE [WHAT]
assert_not_contains() {
  case "$1" in
    *"$2"*) fail "${3:-text contains [$2]}"$'\n'"  in: [$1]" ;;
    *) ;;
  esac
}

# assert_exit STATUS CMD ARGS...: runs the command (as run does) and checks its exit status.
assert_exit() {
  local expected=$1
  shift
  run "$@"
  if [ "$status" != "$expected" ]; then
    fail "exit $status, expected $expected: $*"$'\n'"  stdout: [$out]"$'\n'"  stderr: [$err]"
  fi
}

# fresh_work NAME: $work set to an empty folder $WORK_ROOT/NAME, and made the current one.
fresh_work() {
  work="$WORK_ROOT/$1"
  rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
}

# validates FILE [--warnings-are-errors]: the Khronos validator finds no error in FILE (and
# no warning when asked).
validates() {
  run node "$SOURCE_DIR/tests/tools/validate_gltf.mjs" "$@"
  [ "$status" -eq 0 ] || fail "the Khronos validator rejects $1: $out $err"
}

# bcn_character PROJECT [FILE]: a new project PROJECT holding Debian's BCN_Epileptic
# character (assimp-testmodels) as FILE (default PROJECT/BCN_Epileptic.glb), converted by
# assimp as the real-character test in tests/character_test.cpp does; sets $character to FILE.
bcn_character() {
  local source_x=/usr/share/assimp/models/X/BCN_Epileptic.X
  character=${2:-$1/BCN_Epileptic.glb}
  [ -f "$source_x" ] || fail "assimp-testmodels is not installed (scripts/setup.sh installs it)"
  assert_exit 0 "$BULGE" init "$1"
  mkdir -p "$(dirname "$character")"
  run assimp export "$source_x" "$character" -fglb2
  [ "$status" -eq 0 ] || fail "assimp could not convert $source_x: $out $err"
}

# bulge_bcn_limbs CHARACTER: BCN_Epileptic's upper arms and thighs bulged (the bulges of
# tests/character_test.cpp: codes 2 and 7, factor 1.5, the right side mirrored).
bulge_bcn_limbs() {
  assert_exit 0 "$BULGE" assign "$1" B_UpperArm_Left 2 --factor 1.5
  assert_exit 0 "$BULGE" assign "$1" B_UpperArm_Right 2 --factor 1.5 --mirror
  assert_exit 0 "$BULGE" assign "$1" B_Hip_Left 7 --factor 1.5
  assert_exit 0 "$BULGE" assign "$1" B_Hip_Right 1 --factor 1.5 --mirror
}
