#!/usr/bin/env bash
# bulge rebake (docs/rebake.md): the provenance a bake records, checked against sha256sum and
# `bulge show`; which bakes are stale after each kind of change; a rebake killed halfway (SIGKILL,
# and the BULGEKIT_FAULT hook that exits with a temporary file written) and run again ends with
# every output fresh and valid; plans and tasks (docs/farm.md). BULGE, SOURCE_DIR and WORK_ROOT
# come from CTest.
set -uo pipefail
source "$SOURCE_DIR/tests/cli/lib.sh"
fresh_work rebake
validator="$SOURCE_DIR/tests/tools/validate_gltf.mjs"

# validates_all FILE...: each file, two validators at once (each takes seconds to start).
validates_all() {
  local f
  printf '%s\0' "$@" | xargs -0 -P 2 -I{} node "$validator" {} --warnings-are-errors \
    >"$work/validate.out" 2>&1 || fail "the Khronos validator rejects one of $*: $(grep -v ' 0 errors, 0 warnings' "$work/validate.out")"
  for f in "$@"; do
    grep -qF "$f: 0 errors, 0 warnings" "$work/validate.out" || fail "$f was not validated clean"
  done
}

# record FILE [JQ-PATH]: the output's asset.extras.bulgekit (or one field of it), read here
# with Python, not with bulgekit.
record() {
  python3 - "$1" "${2:-}" <<'EOF'
import json, struct, sys
data = open(sys.argv[1], 'rb').read()
if data[:4] == b'glTF':
    n = struct.unpack('<I', data[12:16])[0]
    doc = json.loads(data[20:20 + n])
else:
    doc = json.loads(data)
r = doc['asset']['extras']['bulgekit']
for key in filter(None, sys.argv[2].split('.')):
    r = r[int(key)] if isinstance(r, list) else r[key]
print(json.dumps(r) if not isinstance(r, str) else r)
EOF
}

# stale_scenes [ARGS]: the scene names that `rebake --dry-run --json` lists as stale, sorted.
stale_scenes() {
  run "$BULGE" rebake --dry-run --json "$@"
  [ "$status" -eq 0 ] || fail "rebake --dry-run --json failed: $err"
  python3 -c '
import json, os, sys
j = json.load(sys.stdin)
print(" ".join(sorted(os.path.basename(s["scene"]) for s in j["scenes"] if s["stale"])))' <<<"$out"
}

# The project: three scenes whose joint uses code 2 (Biceps), one whose joint uses code 5.
assert_exit 0 "$BULGE" demo "$work/demo"
mkdir -p proj
assert_exit 0 "$BULGE" init proj
for name in a b c d; do cp "$work/demo/wire/arm.gltf" "proj/wire/$name.gltf"; done
assert_exit 0 "$BULGE" assign proj/wire/d.gltf shoulder 5
rm -f proj/wire/*.bak
cd proj

# Nothing baked yet: every output is missing.
assert_exit 0 "$BULGE" rebake --dry-run
assert_contains "$out" "wire/a.gltf -> out/a_bulged.glb" "dry run names scene and output"
assert_contains "$out" "no bake at" "a missing output is why"
assert_contains "$out" "4 of 4 bakes are stale" "dry run counts"
[ ! -e out/a_bulged.glb ] || fail "--dry-run baked"
assert_eq "$(stale_scenes)" "a.gltf b.gltf c.gltf d.gltf" "every scene is stale before the first bake"

assert_exit 0 "$BULGE" rebake
assert_contains "$out" "rebaked 4 of 4 stale bakes" "first rebake bakes all four"
validates_all out/a_bulged.glb out/b_bulged.glb out/c_bulged.glb out/d_bulged.glb

# The record, checked by hand: the scene's SHA-256 is sha256sum's, the definition's is the
# SHA-256 of its canonical text as `bulge show` prints it, the options and version are as asked.
assert_eq "$(record out/a_bulged.glb scene_sha256)" "$(sha256sum wire/a.gltf | cut -d' ' -f1)" \
  "scene_sha256 is the SHA-256 of the scene file"
assert_eq "$(record out/a_bulged.glb definitions.0.code)" "2" "a's bake used code 2"
assert_eq "$(record out/a_bulged.glb definitions.0.sha256)" \
  "$("$BULGE" show 2 | sha256sum | cut -d' ' -f1)" "definition hash is of its canonical text"
assert_eq "$(record out/d_bulged.glb definitions.0.code)" "5" "d's bake used code 5"
assert_eq "$(record out/a_bulged.glb options)" '{"fps": 0.0, "quantize": false, "tolerance": 0.001}' \
  "options recorded"
assert_eq "bulge $(record out/a_bulged.glb tool_version)" "$("$BULGE" --version)" \
  "the recorded tool version is bulge --version"
assert_eq "$(record out/a_bulged.glb version)" "1" "record version"

assert_exit 0 "$BULGE" rebake
assert_contains "$out" "nothing to rebake: 4 bakes are fresh" "second rebake does nothing"
assert_eq "$(stale_scenes)" "" "nothing stale after a rebake"

# A whitespace-only edit of definition 2 (two spaces between numbers, a trailing blank) leaves
# its canonical text, so no bake goes stale.
cp misc_data/bulge_types "$work/bulge_types.orig"
sed -i '11s/ /  /; 12s/$/   /' misc_data/bulge_types
[ "$(cmp -s misc_data/bulge_types "$work/bulge_types.orig"; echo $?)" = 1 ] || fail "sed changed nothing"
assert_exit 0 "$BULGE" check misc_data/bulge_types
assert_eq "$(stale_scenes)" "" "a whitespace-only edit makes nothing stale"

# A change of definition 2's values makes exactly the three scenes that use it stale.
sed -i '12s/0.200000 0.190000 0.020000/0.200000 0.190000 0.030000/' misc_data/bulge_types
assert_exit 0 "$BULGE" show 2
assert_contains "$out" "0.200000 0.190000 0.030000" "the edit is in definition 2"
assert_eq "$(stale_scenes)" "a.gltf b.gltf c.gltf" "dry run lists exactly the three scenes of code 2"
assert_exit 0 "$BULGE" rebake --dry-run
assert_contains "$out" 'definition 2 ("Biceps") changed' "dry run says which definition changed"
assert_not_contains "$out" "d.gltf" "d (code 5) is not listed"
run "$BULGE" rebake --dry-run --json
python3 -c '
import json, sys
j = json.load(sys.stdin)
stale = [s for s in j["scenes"] if s["stale"]]
assert j["stale"] == 3 and j["fresh"] == 1, j
for s in stale:
    assert [(r["cause"], r.get("code")) for r in s["reasons"]] == [("definition_changed", 2)], s
' <<<"$out" || fail "--json says why: definition_changed, code 2: $out"
d_before=$(sha256sum out/d_bulged.glb)
assert_exit 0 "$BULGE" rebake
assert_contains "$out" "rebaked 3 of 3 stale bakes" "rebake bakes the three"
assert_not_contains "$out" "d.gltf" "d is not rebaked"
assert_eq "$(sha256sum out/d_bulged.glb)" "$d_before" "d's bake is untouched"
assert_eq "$(record out/b_bulged.glb definitions.0.sha256)" \
  "$("$BULGE" show 2 | sha256sum | cut -d' ' -f1)" "b's record holds the new definition"
validates_all out/a_bulged.glb out/b_bulged.glb out/c_bulged.glb
assert_exit 0 "$BULGE" rebake
assert_contains "$out" "nothing to rebake" "the next rebake does nothing"

# Other causes, one at a time.
assert_exit 0 "$BULGE" assign wire/a.gltf shoulder 2 --factor 1.5
rm -f wire/*.bak
assert_eq "$(stale_scenes)" "a.gltf" "a changed scene is stale"
assert_exit 0 "$BULGE" rebake --dry-run
assert_contains "$out" "changed since the bake" "a scene change is named"
rm out/b_bulged.glb
assert_eq "$(stale_scenes)" "a.gltf b.gltf" "a missing output is stale"
assert_eq "$(stale_scenes --quantize)" "a.gltf b.gltf c.gltf d.gltf" "other options make all stale"
assert_exit 0 "$BULGE" rebake --dry-run --fps 30
assert_contains "$out" "baked with --tolerance 0.001, asked for --fps 30" "options named"
printf 'not a glb' >out/c_bulged.glb
assert_exit 0 "$BULGE" rebake --dry-run
assert_contains "$out" "c_bulged.glb' is not glTF" "an unreadable output is stale, and why"
# A scene with external buffers: a change of the .bin alone makes it stale.
mkdir -p "$work/ext" && cp "$work/demo/wire/arm.gltf" "$work/ext/e.gltf"
python3 - "$work/ext/e.gltf" <<'EOF'
import base64, json, sys
p = sys.argv[1]
doc = json.load(open(p))
buf = doc['buffers'][0]
data = base64.b64decode(buf['uri'].split(',', 1)[1])
open(p[:-5] + '.bin', 'wb').write(data)
buf['uri'] = 'e.bin'
json.dump(doc, open(p, 'w'))
EOF
cp "$work/ext/e.gltf" "$work/ext/e.bin" wire/
assert_exit 0 "$BULGE" rebake
assert_eq "$(record out/e_bulged.glb resources.0.sha256)" "$(sha256sum wire/e.bin | cut -d' ' -f1)" \
  "an external buffer's SHA-256 is recorded"
assert_eq "$(stale_scenes)" "" "all fresh"
printf '\0' | dd of=wire/e.bin bs=1 seek=100 conv=notrunc status=none
assert_eq "$(stale_scenes)" "e.gltf" "a changed buffer file makes its scene stale"
assert_exit 0 "$BULGE" rebake --dry-run
assert_contains "$out" "'e.bin', which 'e.gltf' names, changed since the bake" "the buffer is named"
assert_exit 0 "$BULGE" rebake
rm wire/e.gltf wire/e.bin out/e_bulged.glb

# Where outputs go: --output-pattern; an unknown placeholder is refused.
assert_exit 0 "$BULGE" rebake --dry-run --output-pattern 'baked/{name}.glb'
assert_contains "$out" "wire/a.gltf -> baked/a.glb" "a relative pattern is taken from the project"
assert_exit 2 "$BULGE" rebake --dry-run --output-pattern '{project}/out/{scene}.glb'
assert_contains "$err" "'{scene}', which is not {project} or {name}" "unknown placeholder"
# Two scenes that would share an output are refused, not baked over each other.
cp wire/a.gltf wire/a.glb 2>/dev/null || true
assert_exit 2 "$BULGE" rebake --dry-run
assert_contains "$err" "would both be baked to" "clashing outputs"
rm wire/a.glb

# Killed halfway (SIGKILL) with many scenes, then run again: every output ends fresh and valid.
for i in $(seq -w 1 10); do cp wire/b.gltf "wire/k$i.gltf"; done
sed -i '12s/0.200000 0.190000 0.030000/0.200000 0.190000 0.040000/' misc_data/bulge_types
"$BULGE" rebake -j 2 >"$work/killed.out" 2>"$work/killed.err" &
pid=$!
for _ in $(seq 1 600); do
  grep -q '^\[2/' "$work/killed.out" 2>/dev/null && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.02
done
kill -KILL "$pid" 2>/dev/null
wait "$pid" 2>/dev/null
done_before=$(grep -c '^\[' "$work/killed.out")
[ "$done_before" -ge 2 ] || fail "the rebake did not get to two bakes before the kill"
left=$(stale_scenes | wc -w)
[ "$left" -gt 0 ] || fail "the kill came too late: nothing was left stale ($(cat "$work/killed.out"))"
echo "killed after $done_before bakes; $left left stale"
# Each output is either the old bake or the new one: all valid.
validates_all out/*_bulged.glb
sha256sum out/*_bulged.glb >"$work/after_kill.sha"
assert_exit 0 "$BULGE" rebake
assert_contains "$out" "rebaked $left of $left stale bakes" "the next run does what was left"
assert_eq "$(stale_scenes)" "" "every bake is fresh after the second run"
# Those the second run wrote are validated too; the others were, just above.
sha256sum out/*_bulged.glb >"$work/after_rerun.sha"
mapfile -t rewritten < <(comm -13 <(sort "$work/after_kill.sha") <(sort "$work/after_rerun.sha") |
  sed 's/^[0-9a-f]*  //')
[ "${#rewritten[@]}" -eq "$left" ] || fail "expected $left outputs rewritten, got ${#rewritten[@]}"
validates_all "${rewritten[@]}"
[ -z "$(find out -name '.*tmp*')" ] || fail "temporary files left: $(ls -a out)"

# The same with the fault hook: the process exits right after writing its first temporary file.
sed -i '12s/0.200000 0.190000 0.040000/0.200000 0.190000 0.050000/' misc_data/bulge_types
BULGEKIT_FAULT=exit_after_temp run "$BULGE" rebake -j 1
assert_eq "$status" 75 "the fault hook ended the rebake inside a write"
[ -n "$(find out -name '.*tmp*')" ] || fail "the fault left no temporary file"
validates_all out/a_bulged.glb out/k01_bulged.glb
assert_exit 0 "$BULGE" rebake
assert_eq "$(stale_scenes)" "" "fresh after the interrupted write"
[ -z "$(find out -name '.*tmp*')" ] || fail "temporary files left after the rerun: $(ls -a out)"

# Plans and tasks (docs/farm.md).
sed -i '12s/0.200000 0.190000 0.050000/0.200000 0.190000 0.060000/' misc_data/bulge_types
assert_exit 0 "$BULGE" rebake --plan "$work/plan"
tasks=$(wc -l <"$work/plan")
assert_eq "$tasks" "$(stale_scenes | wc -w)" "one task per stale bake"
assert_contains "$out" "wrote $work/plan: $tasks tasks" "plan written"
assert_exit 0 "$BULGE" rebake --plan "$work/plan" --task 1
assert_contains "$out" "task 1 of $tasks: baked" "task 1 bakes"
assert_exit 0 "$BULGE" rebake --plan "$work/plan" --task 1
assert_contains "$out" "already fresh" "a task run twice only checks"
assert_exit 2 "$BULGE" rebake --plan "$work/plan" --task $((tasks + 1))
assert_contains "$err" "there is no task $((tasks + 1)): the plan has $tasks" "task out of range"
assert_exit 2 "$BULGE" rebake --task 1
assert_contains "$err" "give the plan with --plan FILE" "--task needs --plan"
for n in $(seq 2 "$tasks"); do "$BULGE" rebake --plan "$work/plan" --task "$n" >/dev/null || fail "task $n"; done
assert_eq "$(stale_scenes)" "" "all tasks run: nothing stale"

# A project named on the command line, from elsewhere; a folder that is not a project.
cd "$work"
assert_exit 0 "$BULGE" rebake proj
assert_contains "$out" "nothing to rebake" "rebake PROJECT"
assert_exit 2 "$BULGE" rebake "$work/demo/wire"
assert_contains "$err" "misc_data" "a folder that is not a project is an error"
echo "rebake_cli_test: ok"
