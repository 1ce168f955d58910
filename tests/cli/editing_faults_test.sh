#!/usr/bin/env bash
# Saves never lose data (docs/projects.md, "Saving: never losing data"), through the CLI: a read-only folder, a
# write that fails halfway (the project layer's BULGEKIT_FAULT hook, see
# docs/projects.md) after which the old file and its .bak are intact, a
# failed flush, a stale temporary file left by a killed save, and a file
# changed on disk between a confirmation and the save.
set -u
: "${BULGE:?BULGE must name the bulge binary}" "${SOURCE_DIR:?}" "${WORK_ROOT:?}"
# shellcheck source=editing_lib.sh
source "$SOURCE_DIR/tests/cli/editing_lib.sh"
ed_setup editing_faults

P="$ED_WORK/p"
ed_init "$P"
ed_make_scene "$P/wire/arm.gltf" 2 5
ed_run add "First" --project "$P"
ed_expect 0 "a first save, so that a .bak exists"
[ -f "$CAT.bak" ] && ed_pass || ed_fail "the first save kept bulge_types.bak"

# ed_fault SPEC ARGS...: bulge with BULGEKIT_FAULT=SPEC.
ed_fault() {
  local spec=$1
  shift
  BULGEKIT_FAULT=$spec "$BULGE" "$@" >"$ED_WORK/out" 2>"$ED_WORK/err"
  ED_RC=$?
}
no_temporaries() {
  if ls -A "$P/misc_data" | grep -q '^\.bulge_types\.tmp\.'; then
    ed_fail "$1: a temporary file was left behind"
  else ed_pass; fi
}

ed_section "a write that fails halfway through the new file"
ed_snapshot "$P"
ed_fault write_fail_after:100 add "Second" --project "$P"
ed_expect 2 "a short write is a system error"
ed_expect_err "No space left on device" "the error carries the system's reason"
ed_expect_err "the old file and its .bak are unchanged" "the error says the old file is intact"
ed_expect_unchanged "$P" "a failed write (bulge_types and bulge_types.bak)"
no_temporaries "a failed write"

ed_section "a write that fails while keeping the .bak"
size=$(stat -c %s "$CAT")
ed_snapshot "$P"
# The budget covers the new text (size + one definition) and then the copy
# that becomes the .bak: twice the old size ends inside the .bak.
ed_fault "write_fail_after:$((size * 2))" add "Third" --project "$P"
ed_expect 2 "a failed .bak write"
ed_expect_unchanged "$P" "a failed .bak write"
no_temporaries "a failed .bak write"

ed_section "a failed flush"
ed_snapshot "$P"
ed_fault fsync_fail section 1 --angle 90 --keypoints "0 0 0; 1 1 0.1" --project "$P"
ed_expect 2 "a failed fsync"
ed_expect_err "Input/output error" "the error names the failed flush"
ed_expect_unchanged "$P" "a failed fsync"

ed_section "a folder that cannot be flushed after the rename"
ed_fault folder_fsync_fail add "Flushed" --project "$P"
ed_expect 0 "a failed folder flush still saves"
ed_expect_err "warning: wrote" "the warning says the file was written"
ed_expect_err "flushing the folder" "the warning names the failed folder flush"
if grep -qF "Flushed" "$CAT"; then ed_pass; else ed_fail "a failed folder flush: not saved"; fi

ed_section "a read-only misc_data/"
ed_snapshot "$P"
ed_fault readonly rm 1 --project "$P"
ed_expect 2 "a read-only file system (the hook)"
ed_expect_err "Read-only file system" "the error says read-only"
ed_expect_unchanged "$P" "a read-only file system"
chmod a-w "$P/misc_data"
ran_readonly=no
if [ "$(id -u)" -ne 0 ]; then
  ed_run rm 1 --project "$P"
  ran_readonly=yes
elif command -v setpriv >/dev/null 2>&1 &&
  setpriv --reuid=65534 --regid=65534 --clear-groups test -r "$CAT" 2>/dev/null; then
  # root writes anywhere; an unprivileged user meets the folder's permissions.
  setpriv --reuid=65534 --regid=65534 --clear-groups "$BULGE" rm 1 --project "$P" \
    >"$ED_WORK/out" 2>"$ED_WORK/err"
  ED_RC=$?
  ran_readonly=yes
fi
if [ "$ran_readonly" = yes ]; then
  ed_expect 2 "a read-only folder"
  ed_expect_err "Permission denied" "the error says why"
  ed_expect_err "unchanged" "the error says the old file is intact"
  ed_expect_unchanged "$P" "a read-only folder"
  ed_run refs --project "$P"
  ed_expect 0 "a read-only project can still be read"
else
  ed_fail "running as root without setpriv: the read-only folder is tested through the hook only"
fi
chmod u+w "$P/misc_data"

ed_section "a stale temporary file from a killed save"
ed_snapshot "$P"
ed_fault exit_after_temp add "Killed" --project "$P"
ed_expect 75 "the save was killed after writing its temporary file"
cmp -s "$CAT" "$ED_WORK/snapshot/misc_data/bulge_types" && ed_pass || ed_fail "the killed save left bulge_types as it was"
cmp -s "$CAT.bak" "$ED_WORK/snapshot/misc_data/bulge_types.bak" && ed_pass || ed_fail "the killed save left the .bak as it was"
stale=$(ls -A "$P/misc_data" | grep '^\.bulge_types\.tmp\.' | head -n 1)
[ -n "$stale" ] && ed_pass || ed_fail "the killed save left its temporary file"
# Files that were never ours stay.
echo "mine" >"$P/misc_data/.bulge_types.tmp.notes"
echo "mine" >"$P/misc_data/notes.txt"
ed_run add "After the crash" --project "$P"
ed_expect 0 "the next edit works"
ed_expect_err "removed $P/misc_data/$stale, left over from an interrupted save" "the user is told the temporary file was removed"
[ ! -e "$P/misc_data/$stale" ] && ed_pass || ed_fail "the stale temporary file was cleaned"
[ -f "$P/misc_data/.bulge_types.tmp.notes" ] && [ -f "$P/misc_data/notes.txt" ] && ed_pass ||
  ed_fail "files that were never ours are untouched"
grep -q "left over from an interrupted save" "$P/misc_data/errlog" && ed_pass || ed_fail "the errlog records the cleaning"
grep -q '^bulge: "Killed"' "$CAT" && ed_fail "the killed edit must not appear" || ed_pass
grep -q '^bulge: "After the crash"' "$CAT" && ed_pass || ed_fail "the next edit was saved"
ed_run check "$CAT"
ed_expect 0 "the catalogue is valid after the crash"

ed_section "the file changed on disk after the confirmation"
if ed_have_script; then
  ed_snapshot "$P"
  command=$(printf '%q ' "$BULGE" rename 5 "Generic renamed" --project "$P")
  # The answer comes after someone else's edit of the same bulge.
  : >"$ED_WORK/out"
  # Waits for the prompt rather than a fixed time: a sanitizer build is slow to get there.
  { for _ in $(seq 600); do grep -q "Go ahead" "$ED_WORK/out" 2>/dev/null && break; sleep 0.1; done
    sed -i 's/^bulge: "Generic" code: 5$/bulge: "Generic by someone" code: 5/' "$CAT"; echo y; } |
    script -qec "$command" /dev/null >"$ED_WORK/out" 2>"$ED_WORK/err"
  ED_RC=$?
  ed_expect 1 "a save after a concurrent change is refused"
  ed_expect_out "changed on disk after the change was confirmed" "the refusal says why"
  grep -q '^bulge: "Generic by someone" code: 5$' "$CAT" && ed_pass || ed_fail "the other edit is not overwritten"
  cmp -s "$CAT.bak" "$ED_WORK/snapshot/misc_data/bulge_types.bak" && ed_pass || ed_fail "the .bak is untouched"
else
  ed_fail "script(1) from util-linux is missing (scripts/setup.sh installs it)"
fi

ed_finish
