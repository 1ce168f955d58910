#!/usr/bin/env bash
# CLI tests of the catalogue-editing commands (docs/editing.md): add, rename,
# recode, section, keypoint, rm, refs, merge, copy, errlog. Refused edits leave
# every file byte for byte as it was; confirmations with and without a
# terminal; recode rewrites two scenes; merge with clashes and the round trip.
# The faults of saving and the concurrency test are in editing_faults_test.sh.
set -u
: "${BULGE:?BULGE must name the bulge binary}" "${SOURCE_DIR:?}" "${WORK_ROOT:?}"
# shellcheck source=editing_lib.sh
source "$SOURCE_DIR/tests/cli/editing_lib.sh"
ed_setup editing_cli

P="$ED_WORK/p"
ed_init "$P"
# arm: shoulder on Biceps (2), elbow on Generic (5); leg: shoulder on Generic,
# elbow on 20, which the catalogue lacks (a dangling code).
ed_make_scene "$P/wire/arm.gltf" 2 5
ed_make_scene "$P/wire/leg.gltf" 5 20
cd "$ED_WORK" || exit 2

ed_section "refs"
ed_run refs --project "$P"
ed_expect 1 "refs with a dangling code exits 1"
ed_expect_out "wire/arm.gltf	shoulder	2	\"Biceps\"" "refs lists scene, joint, code, name"
ed_expect_out "wire/leg.gltf	elbow	20	(missing)" "refs marks a missing code"
ed_expect_out "dangling: 20" "refs lists the dangling codes"
ed_run refs 5 --project "$P"
ed_expect 0 "refs CODE"
ed_expect_out "wire/arm.gltf	elbow	5" "refs 5: arm elbow"
ed_expect_out "wire/leg.gltf	shoulder	5" "refs 5: leg shoulder"
ed_expect_no_out "shoulder	2" "refs 5 lists only code 5"
ed_run refs 20 --project "$P" --json
ed_expect 1 "refs of a dangling code exits 1"
ed_expect_out '"dangling": [' "refs --json has the dangling array"
ed_expect_out '"missing": true' "refs --json says the code is missing"
ed_expect_out '"bulge": null' "refs --json: a missing bulge is null"
ed_run refs 77 --project "$P"
ed_expect 1 "refs of a code neither in the catalogue nor in scenes"
ed_expect_err "no bulge with code 77" "refs names the missing code"
ed_run refs abc --project "$P"
ed_expect 2 "refs of a non-integer is a usage error"
(cd "$P/wire" && "$BULGE" refs 2 >"$ED_WORK/out" 2>"$ED_WORK/err")
ED_RC=$?
ed_expect 0 "refs finds the project from inside wire/"
ed_expect_out "shoulder	2" "refs from inside wire/"

ed_section "add"
ed_run add "Flat one" --project "$P"
ed_expect 0 "add"
# The next free code is above the catalogue's (11) and the scenes' (20).
ed_expect_out "added \"Flat one\" with code 21" "add takes the next code above catalogue and scenes"
ed_run show "$CAT" 21
ed_expect_out_exact $'bulge: "Flat one" code: 21\nangle: 0\n0.000000 0.000000 0.000000\n1.000000 1.000000 0.000000' \
  "a new bulge is one flat section"
ed_run add "Generic twin" --like 5 --code 40 --project "$P"
ed_expect 0 "add --like --code"
"$BULGE" show "$CAT" 5 | sed 's/^bulge: "Generic" code: 5$//' >"$ED_WORK/a"
"$BULGE" show "$CAT" 40 | sed 's/^bulge: "Generic twin" code: 40$//' >"$ED_WORK/b"
cmp -s "$ED_WORK/a" "$ED_WORK/b" && ed_pass || ed_fail "add --like copies the sections"
ed_run add "Dangling fix" --code 20 --project "$P"
ed_expect 0 "add with a code scenes reference"
ed_expect_err "leg.gltf joint elbow referenced the missing code 20" "add says which joints now use it"
ed_run refs --project "$P"
ed_expect 0 "no dangling code left"

ed_refused "add with a code in use" "bulge code 5 is already used by \"Generic\"" add Again --code 5 --project "$P"
ed_refused "add with an empty name" "bulge name is empty" add "" --project "$P"
ed_refused "add with a quote in the name" "double quote" add 'a"b' --project "$P"
ed_refused "add with a code out of range" "bulge code 2147483648 is out of range" add Big --code 2147483648 --project "$P"
ed_refused "add --like a missing code" "no bulge with code 99" add Like --like 99 --project "$P"
ed_snapshot "$P"
ed_run add Bad --code x12 --project "$P"
ed_expect 2 "add --code that is not an integer"
ed_expect_unchanged "$P" "add with a bad --code"

ed_section "rename"
ed_run rename 40 "Generic copy" --project "$P"
ed_expect 0 "rename an unreferenced bulge asks nothing"
ed_expect_out "renamed bulge 40 from \"Generic twin\" to \"Generic copy\"" "rename says what it did"
ed_refused "rename to a bad name" "bulge name contains a tab" rename 40 $'tab\there' --project "$P"
ed_refused "rename a missing code" "no bulge with code 41" rename 41 X --project "$P"
ed_snapshot "$P"
ed_run rename 5 "Generic soft" --project "$P" </dev/null
ed_expect 1 "rename of a referenced bulge without a terminal is refused"
ed_expect_err "wire/arm.gltf: elbow (code 5)" "the confirmation lists the arm's joint"
ed_expect_err "wire/leg.gltf: shoulder (code 5)" "the confirmation lists the leg's joint"
ed_expect_err "pass --yes" "the refusal says to pass --yes"
ed_expect_unchanged "$P" "a refused confirmation"
ed_run rename 5 "Generic soft" --project "$P" --yes
ed_expect 0 "rename --yes"
ed_run rename 5 "Generic" --project "$P" -y
ed_expect 0 "rename back"

ed_section "section"
ed_run section 40 --angle 90 --keypoints "0 0 0; 0.5 0.5 0.2; 1 1 0" --project "$P"
ed_expect 0 "section adds an angle"
ed_expect_out "added the section at angle 90 of bulge 40 (3 keypoints)" "section says it added"
ed_run show "$CAT" 40
ed_expect_out $'angle: 90\n0.000000 0.000000 0.000000\n0.500000 0.500000 0.200000\n1.000000 1.000000 0.000000' \
  "the new section is written in canonical form"
ed_run section 40 --angle 90 --keypoints "0 0 0; 1 1 0.1" --project "$P"
ed_expect 0 "section replaces an angle"
ed_expect_out "replaced the section at angle 90" "section says it replaced"
ed_refused "a keypoint p out of range" "keypoint p = 1.5 is outside [0, 1]" \
  section 40 --angle 45 --keypoints "0 0 0; 1.5 1 0" --project "$P"
ed_refused "a decreasing p" "keypoint p = 0.2 is less than the p = 0.5 before it" \
  section 40 --angle 45 --keypoints "0.5 0 0; 0.2 1 0" --project "$P"
ed_refused "a section of one keypoint" "has 1 keypoint; a section needs at least 2" \
  section 40 --angle 45 --keypoints "0 0 0" --project "$P"
ed_refused "angle 360 where 0 is" "angles 0 and 360 name the same place" \
  section 40 --angle 360 --keypoints "0 0 0; 1 1 0" --project "$P"
ed_refused "angle out of range" "angle 400 is out of range" \
  section 40 --angle 400 --keypoints "0 0 0; 1 1 0" --project "$P"
ed_refused "a keypoint that is not a number" "keypoint 2 (\"0.5 abc 1\"): 'abc' is not a decimal number" \
  section 40 --angle 45 --keypoints "0 0 0; 0.5 abc 1" --project "$P"
ed_refused "nan" "'nan' is not a finite number" \
  section 40 --angle 45 --keypoints "0 0 0; 1 nan 0" --project "$P"
ed_run section 40 --angle 90 --remove --project "$P"
ed_expect 0 "section --remove"
ed_expect_out "removed the section at angle 90 of bulge 40" "section --remove says what it removed"
ed_run section 40 --angle 180 --remove --project "$P"
ed_expect 0 "section --remove down to one section"
ed_refused "removing the last section" "it is the last one, and a bulge needs at least one section" \
  section 40 --angle 0 --remove --project "$P"
ed_refused "removing a missing section" "has no section at angle 90" \
  section 40 --angle 90 --remove --project "$P"
ed_snapshot "$P"
ed_run section 40 --angle 0 --project "$P"
ed_expect 2 "section without --keypoints or --remove is a usage error"
ed_expect_unchanged "$P" "a section usage error"

ed_section "keypoint"
ed_run keypoint 40 --angle 0 --set 1 "0.5 0.5 0.3" --project "$P"
ed_expect 0 "keypoint --set"
ed_expect_out "the section is now: 0 0 0.008335; 0.5 0.5 0.3; 1 1 0" "keypoint --set shows the section"
ed_run keypoint 40 --angle 0 --add "0.75 0.75 0.1" --project "$P"
ed_expect 0 "keypoint --add"
ed_expect_out "0.5 0.5 0.3; 0.75 0.75 0.1; 1 1 0" "keypoint --add puts it where its p belongs"
ed_run keypoint 40 --angle 0 --remove 2 --project "$P"
ed_expect 0 "keypoint --remove"
ed_expect_out "the section is now: 0 0 0.008335; 0.5 0.5 0.3; 1 1 0" "keypoint --remove"
ed_refused "a keypoint index out of range" "there is no keypoint 7" \
  keypoint 40 --angle 0 --set 7 "1 1 0" --project "$P"
ed_refused "a keypoint that breaks the order" "keypoint p = 0.5 is less than the p = 0.9 before it" \
  keypoint 40 --angle 0 --set 0 "0.9 0 0" --project "$P"
ed_refused "a keypoint of two numbers" "expected three numbers p x y, found 2" \
  keypoint 40 --angle 0 --add "0.5 0.5" --project "$P"
ed_run keypoint 40 --angle 0 --remove 0 --project "$P"
ed_expect 0 "keypoint --remove down to two"
ed_refused "a section left with one keypoint" "a section needs at least 2" \
  keypoint 40 --angle 0 --remove 0 --project "$P"
ed_refused "a keypoint of a missing section" "has no section at angle 270" \
  keypoint 40 --angle 270 --remove 0 --project "$P"
ed_snapshot "$P"
ed_run keypoint 40 --angle 0 --project "$P"
ed_expect 2 "keypoint without an action is a usage error"
ed_run keypoint 40 --angle 0 --remove 0 --add "1 1 1" --project "$P"
ed_expect 2 "keypoint with two actions is a usage error"
ed_expect_unchanged "$P" "keypoint usage errors"
ed_snapshot "$P"
ed_run keypoint 5 --angle 0 --set 1 "0.5 0.5 0.3" --project "$P" </dev/null
ed_expect 1 "a keypoint edit of a referenced bulge without a terminal"
ed_expect_err "wire/arm.gltf: elbow (code 5)" "the keypoint confirmation lists the joints"
ed_expect_unchanged "$P" "a refused keypoint confirmation"
ed_snapshot "$P"
ed_run keypoint 5 --angle 0 --set 1 "0.5 2" --project "$P" --yes
ed_expect 1 "an invalid edit of a referenced bulge is refused even with --yes"
ed_expect_unchanged "$P" "an invalid edit of a referenced bulge"

ed_section "rm and the confirmation on a terminal"
ed_run rm 99 --project "$P"
ed_expect 1 "rm of a missing code"
ed_expect_err "no bulge with code 99" "rm names the missing code"
ed_snapshot "$P"
ed_run rm 5 --project "$P" </dev/null
ed_expect 1 "rm of a referenced bulge without a terminal"
ed_expect_err "removing bulge 5 (\"Generic\") changes 2 joints that reference it, in 2 scenes:" "rm lists what it changes"
ed_expect_unchanged "$P" "rm refused without a terminal"
if ed_have_script; then
  ed_pty "n" rm 5 --project "$P"
  ed_expect 1 "rm answered n on a terminal"
  ed_expect_out "Go ahead? [y/N]" "the terminal shows the y/N prompt"
  ed_expect_out "wire/leg.gltf: shoulder (code 5)" "the terminal shows the joints"
  ed_expect_unchanged "$P" "rm answered n"
  ed_pty "" rm 5 --project "$P"
  ed_expect 1 "rm answered Enter (the default is no)"
  ed_expect_unchanged "$P" "rm answered Enter"
  ed_pty "y" rename 5 "Generic (asked)" --project "$P"
  ed_expect 0 "rename answered y on a terminal"
  grep -q '^bulge: "Generic (asked)" code: 5$' "$CAT" && ed_pass || ed_fail "the answered rename was saved"
  ed_pty "YES" rename 5 "Generic" --project "$P"
  ed_expect 0 "rename answered YES"
else
  ed_fail "script(1) from util-linux is missing: no pseudo-terminal tests"
fi
ed_run rm 21 --project "$P"
ed_expect 0 "rm of an unreferenced bulge asks nothing"
ed_expect_out "removed bulge \"Flat one\" (code 21)" "rm says what it removed"
[ -f "$P/misc_data/bulge_types.bak" ] && ed_pass || ed_fail "a save keeps bulge_types.bak"

ed_section "recode updates two scenes"
ed_snapshot "$P"
ed_run recode 5 105 --project "$P" </dev/null
ed_expect 1 "recode of a referenced bulge without a terminal"
ed_expect_unchanged "$P" "recode refused without a terminal"
ed_refused "recode to a code in use" "bulge code 2 is already used by \"Biceps\"" recode 5 2 --project "$P" --yes
ed_refused "recode to a code out of range" "out of range" recode 5 -3 --project "$P" --yes
ed_refused "recode of a missing code" "no bulge with code 999" recode 999 1000 --project "$P" --yes
ed_run recode 5 105 --project "$P" --yes
ed_expect 0 "recode --yes"
ed_expect_out "rewrote wire/arm.gltf joint elbow: code 5 -> 105" "recode rewrote the arm"
ed_expect_out "rewrote wire/leg.gltf joint shoulder: code 5 -> 105" "recode rewrote the leg"
ed_run refs 105 --project "$P"
ed_expect 0 "refs of the new code"
ed_expect_out "wire/arm.gltf	elbow	105	\"Generic\"" "the arm references the new code"
ed_expect_out "wire/leg.gltf	shoulder	105	\"Generic\"" "the leg references the new code"
ed_run refs --project "$P"
ed_expect 0 "no dangling code after recode"
ed_expect_no_out "	5	" "no joint is left on the old code"
grep -q '^bulge: "Generic" code: 105$' "$CAT" && ed_pass || ed_fail "the catalogue has the new code"
ed_run check "$CAT"
ed_expect 0 "the catalogue checks clean after the edits"

ed_section "skipped definitions are kept verbatim"
S="$ED_WORK/s"
"$BULGE" init "$S" >/dev/null
broken=$'bulge: "Broken" code: 12\nangle: 0\n0.5 0.5 0.1   # one keypoint only'
{ head -n 8 "$SOURCE_DIR/data/bulge_types"; printf '\n%s\n\n' "$broken"; tail -n +9 "$SOURCE_DIR/data/bulge_types"; } >"$S/misc_data/bulge_types"
ed_run add "After broken" --project "$S"
ed_expect 0 "an edit of a catalogue with a skipped definition succeeds"
ed_expect_err "1 skipped definition that could not be read was written back verbatim" "the user is told"
ed_expect_err "error:" "the skipped definition's error is shown"
content=$(cat "$S/misc_data/bulge_types")
[[ "$content" == *"$broken"* ]] && ed_pass || ed_fail "the skipped text is in the file verbatim"
b=$(grep -n '"Broken"' "$S/misc_data/bulge_types" | cut -d: -f1)
r=$(grep -n '"Uniform Ring"' "$S/misc_data/bulge_types" | cut -d: -f1)
t=$(grep -n '"Biceps"' "$S/misc_data/bulge_types" | cut -d: -f1)
[ "$r" -lt "$b" ] && [ "$b" -lt "$t" ] && ed_pass || ed_fail "the skipped text stands where it stood"
ed_run rm 1 --project "$S"
ed_expect 0 "rm before a skipped definition"
b=$(grep -n '"Broken"' "$S/misc_data/bulge_types" | cut -d: -f1)
t=$(grep -n '"Biceps"' "$S/misc_data/bulge_types" | cut -d: -f1)
[ "$b" -lt "$t" ] && ed_pass || ed_fail "after rm the skipped text still comes before Biceps"
ed_run errlog --project "$S"
ed_expect 0 "errlog"
ed_expect_out "misc_data/bulge_types:" "the errlog records the skipped definition"
ed_expect_out "error: expected a keypoint (p x y)" "the errlog records why it was skipped"

ed_section "merge with clashes"
Q="$ED_WORK/q"
"$BULGE" init "$Q" >/dev/null
# Q: Generic as shipped (code 5, recoded to 105 in P: matched), a different
# bulge on code 2 (Biceps in P: recoded), a new one on 300 (added), and Calf
# exactly as in P (kept).
{
  "$BULGE" show "$SOURCE_DIR/data/bulge_types" 5
  printf '\nbulge: "Q biceps" code: 2\nangle: 0\n0 0 0\n0.5 0.5 0.4\n1 1 0\n\n'
  printf 'bulge: "Fresh" code: 300\nangle: 0\n0 0 0\n1 1 0.1\n\n'
  "$BULGE" show "$SOURCE_DIR/data/bulge_types" 6
} >"$Q/misc_data/bulge_types"
ed_make_scene "$Q/wire/q_arm.gltf" 2 5
ed_snapshot "$P"
ed_run merge "$Q" --dry-run --scenes "$Q/wire" --project "$P"
ed_expect 0 "merge --dry-run"
ed_expect_out "matched  \"Generic\" 5 -> 105" "dry run: Generic matched"
ed_expect_out "recoded  \"Q biceps\" 2 -> 301 (code 2 is \"Biceps\" here)" "dry run: the clash is recoded"
ed_expect_out "added    \"Fresh\" as code 300" "dry run: Fresh added"
ed_expect_out "kept     \"Calf\" code 6 (already here)" "dry run: Calf kept"
ed_expect_out "remap table: 2 entries (incoming code -> code here)" "dry run prints the remap table"
ed_expect_out "2 -> 301  \"Q biceps\"" "remap table entry for the clash"
ed_expect_out "5 -> 105  \"Generic\"" "remap table entry for the match"
ed_expect_out "shoulder 2 -> 301, elbow 5 -> 105" "dry run lists the scene joints"
ed_expect_out "dry run, nothing written" "dry run says nothing was written"
ed_expect_unchanged "$P" "merge --dry-run"
ed_run merge "$Q" --scenes "$Q/wire" --project "$P" --json
ed_expect 0 "merge --scenes --json"
ed_expect_out '"action": "recoded"' "merge --json lists the actions"
ed_expect_out '"from": 2' "merge --json has the remap"
grep -q '^bulge: "Q biceps" code: 301$' "$CAT" && ed_pass || ed_fail "the clash was added under 301"
grep -q '^bulge: "Fresh" code: 300$' "$CAT" && ed_pass || ed_fail "Fresh was added under 300"
[ "$(grep -c '^bulge: "Generic"' "$CAT")" = 1 ] && ed_pass || ed_fail "Generic is kept once"
ed_run refs --project "$P"
ed_expect 0 "refs after the merge"
ed_expect_out "wire/q_arm.gltf	shoulder	301	\"Q biceps\"" "the copied scene's shoulder is remapped"
ed_expect_out "wire/q_arm.gltf	elbow	105	\"Generic\"" "the copied scene's elbow is remapped"
ed_run refs --project "$Q"
ed_expect_out "wire/q_arm.gltf	shoulder	2	\"Q biceps\"" "the source scene is untouched"
ed_snapshot "$P"
ed_run merge "$Q" --scenes "$Q/wire" --project "$P"
ed_expect 0 "the same merge again"
ed_expect_out "already there, identical" "a scene copied before is identical"
ed_expect_unchanged "$P" "the same merge again"
# A different scene of the same name is never overwritten: the merge is refused.
ed_make_scene "$ED_WORK/other_wire/q_arm.gltf" 3 3
ed_snapshot "$P"
ed_run merge "$Q" --scenes "$ED_WORK/other_wire" --project "$P"
ed_expect 1 "merge refuses to overwrite a scene"
ed_expect_err "never overwritten" "merge says why"
ed_expect_unchanged "$P" "a refused merge"
ed_run merge "$ED_WORK/nowhere" --project "$P"
ed_expect 2 "merge of a missing source"
ed_run merge "$Q/misc_data/bulge_types" --project "$P"
ed_expect 0 "merge of a bulge_types file"
ed_expect_out "remap table: 2 entries" "merge of the file has the same remap"

ed_section "round trip: merging a project into a copy of itself"
cp -a "$P" "$ED_WORK/p_copy"
ed_snapshot "$P"
ed_run merge "$ED_WORK/p_copy" --scenes "$ED_WORK/p_copy/wire" --project "$P"
ed_expect 0 "merge into a copy of itself"
ed_expect_out "remap table: empty" "the round trip remaps nothing"
ed_expect_out ": 0 added, 0 recoded, 0 matched," "the round trip adds nothing"
ed_expect_unchanged "$P" "the round trip"
cmp -s "$CAT" "$ED_WORK/p_copy/misc_data/bulge_types" && ed_pass || ed_fail "the catalogues are still identical"

ed_section "copy"
ed_run copy 40 301 --to "$Q" --project "$P" --dry-run
ed_expect 0 "copy --dry-run"
ed_expect_out "added    \"Generic copy\" as code 40" "copy adds a free code"
ed_expect_out "matched  \"Q biceps\" 301 -> 2" "copy matches what Q already has"
ed_run copy 40 301 --to "$Q" --project "$P"
ed_expect 0 "copy"
grep -q '^bulge: "Generic copy" code: 40$' "$Q/misc_data/bulge_types" && ed_pass || ed_fail "copy wrote into Q"
ed_snapshot "$Q"
ed_run copy 40 41 --to "$Q" --project "$P"
ed_expect 1 "copy of a missing code"
ed_expect_err "no bulge with code 41" "copy names the missing code"
ed_expect_unchanged "$Q" "a refused copy"
ed_run copy 40 --to "$ED_WORK/not_a_project" --project "$P"
ed_expect 2 "copy to a folder that is not a project"

ed_section "errlog"
printf 'bulge: "Bad" code: 1\n' >"$ED_WORK/e_types"
mkdir -p "$ED_WORK/e/misc_data" "$ED_WORK/e/wire"
cp "$ED_WORK/e_types" "$ED_WORK/e/misc_data/bulge_types"
"$BULGE" refs --project "$ED_WORK/e" >/dev/null 2>&1
"$BULGE" refs --project "$ED_WORK/e" >/dev/null 2>&1
ed_run errlog --project "$ED_WORK/e"
ed_expect 0 "errlog"
ed_expect_out "error:" "errlog shows the load's errors"
[ "$(wc -l <"$ED_WORK/out")" -ge 2 ] && ed_pass || ed_fail "errlog has a line per load"
ed_run errlog --tail 1 --project "$ED_WORK/e"
ed_expect 0 "errlog --tail"
[ "$(wc -l <"$ED_WORK/out")" = 1 ] && ed_pass || ed_fail "errlog --tail 1 prints one line"
ed_run errlog --clear --project "$ED_WORK/e"
ed_expect 0 "errlog --clear"
[ -f "$ED_WORK/e/misc_data/errlog" ] && [ ! -s "$ED_WORK/e/misc_data/errlog" ] && ed_pass ||
  ed_fail "errlog --clear leaves an empty file"
ed_run errlog --catalogue "$ED_WORK/e_types"
ed_expect 2 "errlog of a catalogue outside misc_data/"

ed_section "help"
for command in add rename recode section keypoint rm refs merge copy errlog; do
  ed_run "$command" --help
  ed_expect 0 "$command --help"
  ed_expect_out "Example" "$command --help has an example"
done

ed_finish
