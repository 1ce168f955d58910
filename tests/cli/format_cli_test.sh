#!/usr/bin/env bash
# The format commands through the real binary: check, list, show and fmt, their
# exit codes (0 good, 1 faulty input, 2 usage or I/O), their messages in
# FILE:LINE:COL form, `-` for stdin, the JSON shapes, and fmt -i's promises.
# BULGE, SOURCE_DIR and WORK_ROOT come from CTest.
set -euo pipefail
: "${BULGE:?BULGE must name the bulge binary}" "${SOURCE_DIR:?}" "${WORK_ROOT:?}"
# shellcheck source=lib.sh
source "$SOURCE_DIR/tests/cli/lib.sh"

work="$WORK_ROOT/format_cli"
rm -rf "$work"
mkdir -p "$work"
cd "$work"
corpus="$SOURCE_DIR/tests/data/format"
default="$SOURCE_DIR/data/bulge_types"

json() {  # json EXPRESSION: evaluates a Python expression over the JSON on stdin ($j)
  python3 -c "import json, sys; j = json.load(sys.stdin); print($1)"
}

# --- check ---------------------------------------------------------------------

assert_exit 0 "$BULGE" check "$default"
assert_eq "$err" "" "a valid file is checked in silence"

assert_exit 1 "$BULGE" check "$corpus/invalid/recovery.bulge_types"
f="$corpus/invalid/recovery.bulge_types"
assert_eq "$err" "$f:1:1: error: text before the first 'bulge:' belongs to no bulge definition
$f:7:18: error: expected an integer code, found 'x'
$f:14:5: error: 'nan' is not a finite number; keypoint values are finite decimal numbers
$f:20:8: error: expected a bulge name in double quotes after 'bulge:', found 'bulge:'" \
  "check prints every fault as FILE:LINE:COL: error: MESSAGE"

cp "$corpus/invalid/duplicate_name.bulge_types" names.bulge_types
assert_exit 0 "$BULGE" check names.bulge_types
assert_eq "$err" "names.bulge_types:6:8: warning: bulge name \"Biceps\" is also used by the bulge at line 1" \
  "warnings alone leave the exit status 0"

assert_exit 1 "$BULGE" check - <"$corpus/invalid/p_1_5.bulge_types"
assert_eq "$err" "<stdin>:4:1: error: keypoint p = 1.5 is outside [0, 1] (0 is the joint, 1 the child joint)" \
  "- reads standard input and calls it <stdin>"

assert_exit 0 "$BULGE" check - </dev/null
assert_eq "$err" "" "an empty file is a valid, empty catalogue"

# I/O errors: exit 2 and one clear line, never a crash.
assert_exit 2 "$BULGE" check "$work/missing"
assert_eq "$err" "bulge: cannot read '$work/missing': No such file or directory" "a missing file"
mkdir -p folder
assert_exit 2 "$BULGE" check folder
assert_eq "$err" "bulge: cannot read 'folder': it is a folder" "a folder"
assert_exit 2 "$BULGE" check names.bulge_types/child
assert_eq "$err" "bulge: cannot read 'names.bulge_types/child': Not a directory" "a path through a file"
if [ "$(id -u)" != 0 ]; then  # root reads every file, whatever its mode
  cp "$default" unreadable
  chmod 000 unreadable
  assert_exit 2 "$BULGE" check unreadable
  assert_eq "$err" "bulge: cannot read 'unreadable': Permission denied" "an unreadable file"
  chmod 644 unreadable
fi

# Usage errors: exit 2.
# Without FILE, the project's catalogue (docs/format.md): here there is none.
assert_exit 2 "$BULGE" check
assert_contains "$err" "bulge init" "check without a file, outside a project"
assert_exit 2 "$BULGE" check "$default" extra
assert_exit 2 "$BULGE" check --bogus "$default"
assert_exit 2 "$BULGE" nosuchcommand
assert_exit 2 "$BULGE"

# check --json: a summary on stdout, the diagnostics still on stderr.
assert_exit 1 "$BULGE" check "$corpus/invalid/recovery.bulge_types" --json
assert_contains "$err" ":7:18: error:" "--json keeps the diagnostics on stderr"
assert_eq "$(json 'list(j.keys()), j["definitions"], j["skipped"], len(j["diagnostics"])' <<<"$out")" \
  "['file', 'definitions', 'skipped', 'diagnostics'] 3 4 4" "check --json shape"
weird='we"ird\name.bulge_types'
cp "$default" "$weird"
assert_exit 0 "$BULGE" check "$weird" --json
assert_eq "$(json 'j["file"]' <<<"$out")" "$weird" "check --json escapes the file name"

# --- list ----------------------------------------------------------------------

assert_exit 0 "$BULGE" list "$default"
assert_contains "$out" "CODE  NAME" "list prints a table with a header"
assert_contains "$out" "$(printf '%10s  %-12s  %8s  %-20s  %s' 5 Generic 2 "0 180" "3 2")" \
  "list shows code, name, sections, their angles and the keypoints per section"
assert_contains "$out" "11 definitions" "list counts the definitions"

assert_exit 0 "$BULGE" list "$default" --json
assert_eq "$(json 'list(j.keys())' <<<"$out")" "['bulges', 'diagnostics']" "list --json top level"
assert_eq "$(json 'len(j["bulges"]), j["diagnostics"]' <<<"$out")" "11 []" "list --json counts"
assert_eq "$(json 'next(b for b in j["bulges"] if b["code"] == 5)' <<<"$out")" \
  "{'name': 'Generic', 'code': 5, 'sections': [{'angle': 0, 'keypoints': [[0, 0, 0.008335], [0.5, 0.5, 0.25], [1, 1, 0]]}, {'angle': 180, 'keypoints': [[0, 0, 0], [1, 1, 0]]}]}" \
  "list --json holds Generic as the seed has it"
assert_eq "$(json 'all(list(b.keys()) == ["name", "code", "sections"] and all(list(s.keys()) == ["angle", "keypoints"] and all(len(k) == 3 for k in s["keypoints"]) for s in b["sections"]) for b in j["bulges"])' <<<"$out")" \
  "True" "every bulge has name, code and sections of angle and [p, x, y] keypoints"

assert_exit 1 "$BULGE" list "$corpus/invalid/duplicate_code_skipped_max.bulge_types" --json
assert_contains "$err" ":12:8: error: angle 400 is out of range" "list prints diagnostics on stderr"
assert_eq "$(json '[b["code"] for b in j["bulges"]]' <<<"$out")" "[5, 21]" "the duplicate takes the new code"
assert_eq "$(json 'j["diagnostics"]' <<<"$out")" \
  "[{'severity': 'warning', 'line': 6, 'column': 18, 'message': 'bulge code 5 is already used by \"A\" (line 1); \"B\" gets the new code 21', 'bulge': 'B', 'code': 5}, {'severity': 'error', 'line': 12, 'column': 8, 'message': 'angle 400 is out of range; an angle is an integer from 0 to 360', 'bulge': 'C', 'code': 20}]" \
  "list --json diagnostics shape"
assert_exit 1 "$BULGE" list "$corpus/invalid/text_before_first_bulge.bulge_types" --json
assert_eq "$(json '[(d["bulge"], d["code"]) for d in j["diagnostics"]]' <<<"$out")" "[(None, None)]" \
  "nothing read is null"
assert_exit 2 "$BULGE" list "$work/missing" --json
assert_eq "$out" "" "no JSON when the file cannot be read"

# --- show ----------------------------------------------------------------------

generic='bulge: "Generic" code: 5
angle: 0
0.000000 0.000000 0.008335
0.500000 0.500000 0.250000
1.000000 1.000000 0.000000

angle: 180
0.000000 0.000000 0.000000
1.000000 1.000000 0.000000'
assert_exit 0 "$BULGE" show "$default" 5
assert_eq "$out" "$generic" "show by code prints the canonical form"
assert_exit 0 "$BULGE" show "$default" Generic
assert_eq "$out" "$generic" "show by name"
assert_exit 0 "$BULGE" show "$default" "Elbow Crease"
assert_contains "$out" 'bulge: "Elbow Crease" code: 11' "show by a name with a space"
assert_exit 0 "$BULGE" show - 5 <"$corpus/valid/one_token_per_line.bulge_types"
assert_eq "$out" "$generic" "show reads stdin and writes the canonical form"
assert_exit 0 "$BULGE" show "$default" 5 --json
assert_eq "$(json 'j["name"], j["code"], [s["angle"] for s in j["sections"]]' <<<"$out")" \
  "Generic 5 [0, 180]" "show --json"
assert_exit 1 "$BULGE" show "$default" 999
assert_eq "$err" "bulge: no bulge with the code or name '999' in $default" "show of a code not in the file"
assert_exit 1 "$BULGE" show "$default" Nobody
assert_exit 1 "$BULGE" show "$corpus/invalid/recovery.bulge_types" A
assert_contains "$out" 'bulge: "A" code: 1' "show still shows what could be read"
assert_contains "$err" ":7:18: error:" "and reports the faults"
assert_exit 2 "$BULGE" show "$default"

# --- fmt -----------------------------------------------------------------------

assert_exit 0 "$BULGE" fmt "$default"
"$BULGE" fmt "$default" >default.out
cmp "$default" default.out || fail "bulge fmt of data/bulge_types is not byte-identical to it"
assert_exit 0 "$BULGE" fmt --check "$default"
assert_eq "$err" "" "a canonical file passes fmt --check"

for name in number_forms crlf bom keypoints_spread; do
  assert_exit 1 "$BULGE" fmt --check "$corpus/valid/$name.bulge_types"
  assert_eq "$err" "bulge: $corpus/valid/$name.bulge_types is not in canonical form (bulge fmt -i rewrites it)" \
    "fmt --check of $name"
  "$BULGE" fmt "$corpus/valid/$name.bulge_types" >"$name.out"
  sed '0,/^=== catalogue$/d' "$corpus/valid/$name.expected" >"$name.want"
  cmp "$name.out" "$name.want" || fail "fmt of $name is not its expected canonical text"
done
assert_exit 1 "$BULGE" fmt --check "$corpus/invalid/recovery.bulge_types"
assert_contains "$err" "bulge: $corpus/invalid/recovery.bulge_types is not in canonical form: 4 definitions could not be read" \
  "fmt --check names the skipped definitions as the reason"
assert_exit 0 "$BULGE" fmt --check - <"$default"
assert_exit 2 "$BULGE" fmt --check -i "$default"

# fmt to stdout keeps skipped definitions verbatim in place, and exits 1.
assert_exit 1 "$BULGE" fmt "$corpus/invalid/one_keypoint.bulge_types"
assert_eq "$out" 'bulge: "A" code: 1
angle: 0
0 0 0

bulge: "B" code: 6
angle: 0
0.000000 0.000000 0.000000
1.000000 1.000000 0.000000' "fmt writes a skipped definition back as it was"

# fmt -i rewrites, keeping the previous file as FILE.bak.
cp "$corpus/valid/number_forms.bulge_types" forms
assert_exit 0 "$BULGE" fmt -i forms
assert_eq "$out$err" "" "fmt -i is silent when it succeeds"
cmp forms number_forms.want || fail "fmt -i did not write the canonical form"
cmp forms.bak "$corpus/valid/number_forms.bulge_types" || fail "fmt -i did not keep the previous file as FILE.bak"
assert_exit 0 "$BULGE" fmt --check forms
cp forms canonical_before
rm forms.bak
assert_exit 0 "$BULGE" fmt -i forms
cmp forms canonical_before || fail "fmt -i changed a canonical file"
[ ! -e forms.bak ] || fail "fmt -i of a canonical file wrote a backup"

# fmt -i refuses when a definition could not be read, names it, and leaves the file alone.
cp "$corpus/invalid/recovery.bulge_types" broken
assert_exit 1 "$BULGE" fmt -i broken
assert_contains "$err" "bulge: not rewriting broken: 4 definitions could not be read, and -i does not drop them; fix them first:" \
  "fmt -i refuses"
assert_contains "$err" '  broken:7:18: "B": expected an integer code' "the refusal names B"
assert_contains "$err" '  broken:14:5: "C" (code 3): ' "the refusal names C and its code"
assert_contains "$err" '  broken:1:1: a definition whose name was not read: text before' "and the stray text"
cmp broken "$corpus/invalid/recovery.bulge_types" || fail "a refused fmt -i changed the file"
[ ! -e broken.bak ] || fail "a refused fmt -i wrote a backup"
assert_exit 2 "$BULGE" fmt -i - <"$default"
assert_eq "$err" "bulge: -i needs a file, not standard input" "fmt -i of stdin"
assert_exit 2 "$BULGE" fmt -i "$work/missing"

# --- help ----------------------------------------------------------------------

for command in check list show fmt; do
  assert_exit 0 "$BULGE" "$command" --help
  assert_contains "$out" "Example:" "$command --help shows an example"
  assert_contains "$out" "bulge $command " "$command --help example uses the command"
done

echo "format_cli: all passed"
