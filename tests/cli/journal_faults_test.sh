#!/usr/bin/env bash
# A full disk during `bulge recode` and `bulge merge --scenes`: the edit fails
# with exit 2 and says what happened, and the catalogue and every scene agree
# (all as they were), with no journal or temporary left; "rewrote" is printed
# only for a scene whose save succeeded. The disk is filled for real in a small
# tmpfs when this machine lets the test mount one, and through the
# BULGEKIT_FAULT hook (docs/projects.md) always.
set -u
source "$SOURCE_DIR/tests/cli/journal_lib.sh"

SCENES=12
ed_setup journal_faults
W=$ED_WORK

echo "== the 7th scene cannot be written (BULGEKIT_FAULT=scene_write_fail:7)"
P="$W/p"
jl_recode_project "$P" "$SCENES"
cp -a "$P" "$W/p_before"
BULGEKIT_FAULT=scene_write_fail:7 assert_exit 2 "$BULGE" recode 5 105 --yes --project "$P"
# Scenes are written in name order: s1, s10, s11, s12, s2, s3, s4 is the 7th.
assert_contains "$err" "cannot write '$P/wire/s4.gltf': No space left on device; nothing was changed" \
  "the failure names the scene and the reason"
assert_not_contains "$out" "rewrote" "no scene is reported as rewritten when none was"
assert_not_contains "$out" "recoded bulge" "the recode is not reported as done"
assert_eq "$(jl_recode_agrees "$P" "$SCENES" "after a failed scene write")" 5 "everything stays on code 5"
diff -r -x .bulge_types.lock -x errlog "$W/p_before" "$P" >/dev/null ||
  fail "a failed recode changed files: $(diff -r -x .bulge_types.lock -x errlog "$W/p_before" "$P" | head -5)"
jl_no_leftovers "$P" "after a failed scene write"

echo "== the catalogue cannot be replaced (BULGEKIT_FAULT=catalogue_write_fail)"
BULGEKIT_FAULT=catalogue_write_fail assert_exit 2 "$BULGE" recode 5 105 --yes --project "$P"
assert_contains "$err" "No space left on device" "the failure gives the reason"
assert_contains "$err" "undone: the catalogue and every scene are as they were before the edit" \
  "the failure says the edit was undone"
assert_not_contains "$out" "rewrote" "nothing is reported as rewritten"
assert_eq "$(jl_recode_agrees "$P" "$SCENES" "after a failed catalogue write")" 5 "everything stays on code 5"
jl_no_leftovers "$P" "after a failed catalogue write"
grep -q 'misc_data/.bulge_journal: warning: the edit "recode 5 -> 105" failed' "$P/misc_data/errlog" ||
  fail "the errlog records the failed edit"

echo "== then the same recode goes through, and says rewrote for each joint"
assert_exit 0 "$BULGE" recode 5 105 --yes --project "$P"
assert_eq "$(grep -c '^rewrote wire/s[0-9]*.gltf joint \(shoulder\|elbow\): code 5 -> 105$' <<<"$out")" \
  $((2 * SCENES)) "every joint rewritten is reported"
assert_eq "$(jl_recode_agrees "$P" "$SCENES" "after the recode")" 105 "everything is on code 105"

echo "== merge: the 3rd copied scene cannot be written"
Q="$W/q"
jl_merge_source "$Q" "$SCENES"
M="$W/m"
"$BULGE" init "$M" >/dev/null
BULGEKIT_FAULT=scene_write_fail:3 assert_exit 2 "$BULGE" merge "$Q" --scenes "$Q/wire" --project "$M"
assert_contains "$err" "No space left on device; nothing was changed" "the merge says what happened"
assert_eq "$(jl_merge_agrees "$M" "$SCENES" "after a failed merge")" none "nothing was merged"
jl_no_leftovers "$M" "after a failed merge"
BULGEKIT_FAULT=catalogue_write_fail assert_exit 2 "$BULGE" merge "$Q" --scenes "$Q/wire" --project "$M"
assert_contains "$err" "undone" "the merge says it was undone"
assert_eq "$(jl_merge_agrees "$M" "$SCENES" "after a failed merge")" none "nothing was merged"
jl_no_leftovers "$M" "after a failed merge"
assert_exit 0 "$BULGE" merge "$Q" --scenes "$Q/wire" --project "$M"
assert_eq "$(jl_merge_agrees "$M" "$SCENES" "after the merge")" merged "then the merge goes through"

echo "== a real full disk: a small tmpfs"
T="$W/tmpfs"
mkdir -p "$T"
if [ "$(id -u)" = 0 ] && mount -t tmpfs -o size=4m tmpfs "$T" 2>/dev/null; then
  trap 'umount "$T" 2>/dev/null' EXIT
  P="$T/p"
  jl_recode_project "$P" "$SCENES"
  Q="$T/q"
  jl_merge_source "$Q" "$SCENES"
  # Fill the disk, then free room for the journal and a few scenes, not all.
  dd if=/dev/zero of="$T/filler" bs=4096 2>/dev/null
  truncate -s -$((6 * 4096)) "$T/filler"
  run "$BULGE" recode 5 105 --yes --project "$P"
  assert_eq "$status" 2 "a recode on a full disk fails (stderr: $err)"
  assert_contains "$err" "No space left on device" "the recode on a full disk gives the reason"
  assert_not_contains "$out" "rewrote" "nothing is reported as rewritten on a full disk"
  assert_eq "$(jl_recode_agrees "$P" "$SCENES" "after a recode on a full disk")" 5 "everything stays on code 5"
  jl_no_leftovers "$P" "after a recode on a full disk"
  run "$BULGE" merge "$Q" --scenes "$Q/wire" --project "$P"
  assert_eq "$status" 2 "a merge on a full disk fails (stderr: $err)"
  assert_contains "$err" "No space left on device" "the merge on a full disk gives the reason"
  assert_eq "$(jl_merge_agrees "$P" "$SCENES" "after a merge on a full disk")" none "nothing was merged"
  jl_no_leftovers "$P" "after a merge on a full disk"
  rm -f "$T/filler"
  assert_exit 0 "$BULGE" recode 5 105 --yes --project "$P"
  assert_eq "$(jl_recode_agrees "$P" "$SCENES" "after the disk was freed")" 105 "with room, the recode goes through"
  assert_exit 0 "$BULGE" merge "$Q" --scenes "$Q/wire" --project "$P"
  assert_eq "$(jl_merge_agrees "$P" "$SCENES" "after the disk was freed")" merged "with room, the merge goes through"
  umount "$T"
  trap - EXIT
else
  echo "note: no tmpfs can be mounted here (not root, or no CAP_SYS_ADMIN); the real full disk was not tried, the fault hook above was"
fi
echo "ok"
