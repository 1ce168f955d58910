#!/usr/bin/env bash
# Every editing command changes only the lines of the definition it edits
# (docs/format.md, "Edits keep bytes"), in a catalogue written by hand: CRLF,
# `0 0 0`, `.5`, `1e-1`, extra blank lines, a skipped definition in the middle
# holding code 12. Each expected file is the original's parts with the edited
# definition written out by hand. Also: the reserved code of the skipped
# definition, and check/list/show/fmt finding the project's catalogue.
set -u
: "${BULGE:?BULGE must name the bulge binary}" "${SOURCE_DIR:?}" "${WORK_ROOT:?}"
# shellcheck source=lib.sh
source "$SOURCE_DIR/tests/cli/lib.sh"
unset BULGE_PROJECT BULGEKIT_FAULT

work="$WORK_ROOT/edit_bytes"
rm -rf "$work"
mkdir -p "$work"
P="$work/p"
"$BULGE" init "$P" >/dev/null || fail "bulge init failed"
CAT="$P/misc_data/bulge_types"

# The parts, as in tests/support/hand_made_catalogue.h.
A=$'bulge: "A" code: 1\r\nangle: 0\r\n0 0 0\r\n.5 .5 1e-1\r\n1 1 0'
GAP_A=$'\r\n\r\n\r\n'
B=$'bulge: "B" code: 2\r\nangle: 0\r\n0 0 0\r\n1 1 .25'
GAP_B=$'\r\n\r\n'
BROKEN=$'bulge: "Broken" code: 12\r\nangle: 400\r\n0 0 0\r\n1 1 0'
GAP_BROKEN=$'\r\n\r\n\r\n\r\n'
C=$'bulge: "C" code: 3\r\nangle: 0\r\n0  0 0\r\n1 1 0\r\nangle: 90\r\n0 0 0\r\n1 1 1e-1'
END=$'\r\n'
ORIGINAL="$A$GAP_A$B$GAP_B$BROKEN$GAP_BROKEN$C$END"

reset() { printf '%s' "$ORIGINAL" >"$CAT"; }
# expect_file WANT WHAT: the catalogue is exactly WANT (compared as bytes, via files).
expect_file() {
  printf '%s' "$1" >"$work/want"
  if ! cmp -s "$work/want" "$CAT"; then
    fail "$2: the catalogue is not what was expected"$'\n'"$(diff <(od -c "$work/want") <(od -c "$CAT") | head -20)"
  fi
}
# edit ARGS...: runs an editing command on the project, which must succeed.
edit() {
  assert_exit 0 "$BULGE" "$@" --project "$P"
}
Z='0.000000 0.000000 0.000000'

reset
edit rename 2 Bee
expect_file "$A$GAP_A"$'bulge: "Bee" code: 2\r\nangle: 0\r\n'"$Z"$'\r\n1.000000 1.000000 0.250000'"$GAP_B$BROKEN$GAP_BROKEN$C$END" "rename"

reset
edit recode 2 20
expect_file "$A$GAP_A"$'bulge: "B" code: 20\r\nangle: 0\r\n'"$Z"$'\r\n1.000000 1.000000 0.250000'"$GAP_B$BROKEN$GAP_BROKEN$C$END" "recode"

reset
edit section 3 --angle 90 --keypoints "0 0 0; 1 1 .5"
C_EDITED=$'bulge: "C" code: 3\r\nangle: 0\r\n'"$Z"$'\r\n1.000000 1.000000 0.000000\r\n\r\nangle: 90\r\n'"$Z"$'\r\n1.000000 1.000000 0.500000'
expect_file "$A$GAP_A$B$GAP_B$BROKEN$GAP_BROKEN$C_EDITED$END" "section"

reset
edit keypoint 1 --angle 0 --set 1 "0.5 0.5 0.2"
A_EDITED=$'bulge: "A" code: 1\r\nangle: 0\r\n'"$Z"$'\r\n0.500000 0.500000 0.200000\r\n1.000000 1.000000 0.000000'
expect_file "$A_EDITED$GAP_A$B$GAP_B$BROKEN$GAP_BROKEN$C$END" "keypoint --set"

# A, B, broken, C: removing A leaves B, broken, C as they were.
reset
edit rm 1
expect_file "$B$GAP_B$BROKEN$GAP_BROKEN$C$END" "rm of the first"
reset
edit rm 2
expect_file "$A$GAP_B$BROKEN$GAP_BROKEN$C$END" "rm before the skipped definition"

# add: 12 is the skipped definition's, so the new bulge gets 13, at the end.
reset
edit add D
assert_contains "$out" 'added "D" with code 13' "add names the code"
D=$'bulge: "D" code: 13\r\nangle: 0\r\n'"$Z"$'\r\n1.000000 1.000000 0.000000'
expect_file "$ORIGINAL$END$D$END" "add"
reset
edit add B
assert_contains "$err" 'warning: another bulge is also named "B" (code 2)' "add warns of a repeated name"

# merge and copy append only what they bring (E clashes with B's code 2: 13).
printf 'bulge: "E" code: 2\nangle: 0\n0 0 0\n1 1 .5\n' >"$work/incoming"
E=$'bulge: "E" code: 13\r\nangle: 0\r\n'"$Z"$'\r\n1.000000 1.000000 0.500000'
reset
edit merge "$work/incoming"
expect_file "$ORIGINAL$END$E$END" "merge"
Q="$work/q"
"$BULGE" init "$Q" >/dev/null || fail "bulge init of the source failed"
cp "$work/incoming" "$Q/misc_data/bulge_types"
reset
assert_exit 0 "$BULGE" copy 2 --to "$P" --project "$Q"
expect_file "$ORIGINAL$END$E$END" "copy"

# The skipped definition's code is reserved.
reset
assert_exit 1 "$BULGE" recode 3 12 --project "$P"
assert_contains "$err" 'bulge code 12 is reserved by the definition "Broken" at line 13' "recode to a skipped code"
expect_file "$ORIGINAL" "a refused recode"
assert_exit 1 "$BULGE" add T --code 12 --project "$P"
expect_file "$ORIGINAL" "a refused add"

# check, list, show and fmt find the project's catalogue without FILE.
reset
cd "$P/misc_data" || fail "cd"
assert_exit 1 "$BULGE" list
assert_contains "$out" "3 definitions; 1 skipped" "list in a project lists its catalogue"
assert_contains "$err" "bulge_types:14:8: error: angle 400 is out of range" "list names the file and the line"
cd "$work" || fail "cd"
assert_exit 1 "$BULGE" check --project "$P"
assert_contains "$err" "angle 400 is out of range" "check --project"
export BULGE_PROJECT="$P"
assert_exit 1 "$BULGE" show 2
assert_contains "$out" $'bulge: "B" code: 2\nangle: 0\n'"$Z" "show KEY with BULGE_PROJECT"
unset BULGE_PROJECT
assert_exit 1 "$BULGE" fmt --check --project "$P"
assert_contains "$err" "not in canonical form" "fmt --check --project"
assert_exit 2 "$BULGE" list "$CAT" --project "$P"
assert_contains "$err" "not both" "FILE and --project together"
assert_exit 1 "$BULGE" show "$CAT" 3
assert_contains "$out" 'bulge: "C" code: 3' "show FILE KEY still works"
expect_file "$ORIGINAL" "reading commands write nothing"

echo "edit_bytes: all passed"
