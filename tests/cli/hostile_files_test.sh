#!/usr/bin/env bash
# Hostile files through the CLI (docs/security.md, "Files the tool reads and
# writes"): a FIFO, a device or a link where a catalogue or the errlog should
# be, private files kept private, and temporaries of killed writers cleaned.
# Every command runs under `timeout`: a command that blocks is killed and the
# check fails (exit 124), instead of hanging the suite.
set -u
: "${BULGE:?BULGE must name the bulge binary}" "${SOURCE_DIR:?}" "${WORK_ROOT:?}"
# shellcheck source=editing_lib.sh
source "$SOURCE_DIR/tests/cli/editing_lib.sh"
ed_setup hostile_files
W="$ED_WORK"

# hf_run ARGS...: bulge ARGS with a hang guard; like ed_run.
hf_run() {
  timeout 20 "$BULGE" "$@" >"$W/out" 2>"$W/err"
  ED_RC=$?
}
hf_fault() {
  local spec=$1
  shift
  BULGEKIT_FAULT=$spec timeout 20 "$BULGE" "$@" >"$W/out" 2>"$W/err"
  ED_RC=$?
}
# hf_device NAME MINOR: the path of a character device (memory major 1: 3 null,
# 5 zero) for the links below. As root, a node of our own in $W/dev, so that a
# regression that replaces the device replaces only that node and never the
# system's; otherwise the system's /dev/NAME, which a non-root user cannot
# replace.
hf_device() {
  if [ "$(id -u)" -eq 0 ]; then
    mkdir -p "$W/dev"
    [ -c "$W/dev/$1" ] || mknod -m 666 "$W/dev/$1" c 1 "$2" || ed_die "mknod $1 failed"
    echo "$W/dev/$1"
  else
    echo "/dev/$1"
  fi
}
not_hung() {
  if [ "$ED_RC" -eq 124 ]; then ed_fail "$1: the command blocked"; else ed_pass; fi
}

ed_section "a FIFO as the catalogue"
P="$W/fifo"
ed_init "$P"
rm "$P/misc_data/bulge_types" "$P/misc_data/.bulge_types.lock"
mkfifo "$P/misc_data/bulge_types"
hf_run check "$P/misc_data/bulge_types"
not_hung "check of a FIFO"
ed_expect 2 "check of a FIFO is an I/O error"
ed_expect_err "it is a FIFO, not a regular file" "check says what the file is"
# Two adds at once: the first must not hold the lock while waiting on the FIFO.
timeout 20 "$BULGE" add "First" --project "$P" >"$W/out1" 2>"$W/err1" &
first=$!
hf_run add "Second" --project "$P"
not_hung "a second add beside a first"
ed_expect 2 "add on a FIFO catalogue is an I/O error"
ed_expect_err "it is a FIFO, not a regular file" "add says what the file is"
wait "$first"
first_rc=$?
[ "$first_rc" -ne 124 ] && ed_pass || ed_fail "the first add blocked on the FIFO"
[ "$first_rc" -eq 2 ] && ed_pass || ed_fail "the first add fails too (exit $first_rc)"
grep -q "it is a FIFO, not a regular file" "$W/err1" && ed_pass || ed_fail "the first add says why"
[ -p "$P/misc_data/bulge_types" ] && ed_pass || ed_fail "the FIFO is left as it was"
[ ! -e "$P/misc_data/bulge_types.bak" ] && [ ! -e "$P/misc_data/.bulge_types.lock" ] && ed_pass ||
  ed_fail "nothing is created beside a FIFO catalogue (no .bak, no lock taken)"

ed_section "/dev/zero (through a link) as the catalogue"
P="$W/zero"
ed_init "$P"
ZERO=$(hf_device zero 5)
ln -sf "$ZERO" "$P/misc_data/bulge_types"
hf_run check "$P/misc_data/bulge_types"
not_hung "check of /dev/zero"
ed_expect 2 "check of /dev/zero"
ed_expect_err "it is a character device, not a regular file" "check says what it is"
hf_run add "Zero" --project "$P"
not_hung "add on /dev/zero"
ed_expect 2 "add to a project whose catalogue is /dev/zero"
ed_expect_err "it is a character device, not a regular file" "add says what it is"
# A regular file above the cap is refused before it is read (a sparse file: no disk used).
truncate -s 1100M "$W/huge"
hf_run check "$W/huge"
ed_expect 2 "a catalogue larger than the cap"
ed_expect_err "it is larger than" "the refusal names the cap"
rm -f "$W/huge"

ed_section "a catalogue linked to a device is refused, nothing beside the device"
P="$W/device"
ed_init "$P"
NULL_DEVICE=$(hf_device null 3)
DEVICE_DIR=$(dirname "$NULL_DEVICE")
ln -sf "$NULL_DEVICE" "$P/misc_data/bulge_types"
before=$(ls -A "$DEVICE_DIR" | grep -c '^\.\?null\.\|^\.null' || true)
for command in "add Fresh --project $P" "rm 5 --yes --project $P" "fmt $P/misc_data/bulge_types -i"; do
  # shellcheck disable=SC2086
  hf_run $command
  not_hung "$command on a device catalogue"
  [ "$ED_RC" -ne 0 ] && ed_pass || ed_fail "$command on a device catalogue must fail"
  ed_expect_err "not a regular file" "$command says the catalogue is not a regular file"
done
[ -c "$NULL_DEVICE" ] && ed_pass || ed_fail "$NULL_DEVICE is still a device"
[ -L "$P/misc_data/bulge_types" ] && ed_pass || ed_fail "the link is left as it was"
after=$(ls -A "$DEVICE_DIR" | grep -c '^\.\?null\.\|^\.null' || true)
[ "$before" = "$after" ] && [ ! -e "$NULL_DEVICE.bak" ] && [ ! -e "$DEVICE_DIR/.null.lock" ] &&
  ed_pass || ed_fail "a .bak, .lock or temporary appeared beside $NULL_DEVICE"

ed_section "a catalogue linked to a regular file elsewhere saves through the link"
P="$W/linked"
ed_init "$P"
mkdir -p "$W/shared"
mv "$P/misc_data/bulge_types" "$W/shared/bulge_types"
ln -s "$W/shared/bulge_types" "$P/misc_data/bulge_types"
cp "$W/shared/bulge_types" "$W/before"
hf_run add "Through the link" --project "$P"
ed_expect 0 "add through a link"
[ -L "$P/misc_data/bulge_types" ] && ed_pass || ed_fail "the link stays a link"
grep -q '^bulge: "Through the link"' "$W/shared/bulge_types" && ed_pass || ed_fail "the target holds the edit"
cmp -s "$W/shared/bulge_types.bak" "$W/before" && ed_pass || ed_fail "the .bak is beside the target"
[ ! -e "$P/misc_data/bulge_types.bak" ] && ed_pass || ed_fail "no .bak beside the link"
hf_run fmt "$P/misc_data/bulge_types" -i
ed_expect 0 "fmt -i through the link"
[ -L "$P/misc_data/bulge_types" ] && ed_pass || ed_fail "fmt -i keeps the link"

ed_section "an errlog link is never written through"
P="$W/errlog"
ed_init "$P"
printf 'precious\n' >"$W/precious"
rm -f "$P/misc_data/errlog"
ln -s "$W/precious" "$P/misc_data/errlog"
hf_run errlog --clear --project "$P"
ed_expect 2 "errlog --clear on a link"
ed_expect_err "it is a symbolic link" "the refusal says why"
[ "$(cat "$W/precious")" = precious ] && ed_pass || ed_fail "the link's target is not truncated"
hf_run errlog --project "$P"
ed_expect 2 "errlog on a link"
# A load with something to log (a skipped definition) reports the link and goes on.
printf 'bulge: "Broken" code: 7\nangle: 0\n0.5 0.5 0.1\n' >>"$P/misc_data/bulge_types"
hf_run list --project "$P"
[ "$(cat "$W/precious")" = precious ] && ed_pass || ed_fail "a load does not append to the link's target"
[ -L "$P/misc_data/errlog" ] && ed_pass || ed_fail "the link is left as it was"

ed_section "fmt -i keeps a private file private"
F="$W/private.bulge_types"
printf 'bulge: "A" code: 1\nangle: 0\n0 0 0\n1 1 0.5\n' >"$F"
chmod 600 "$F"
hf_run fmt "$F" -i
ed_expect 0 "fmt -i"
[ "$(stat -c %a "$F")" = 600 ] && ed_pass || ed_fail "fmt -i made a 0600 file $(stat -c %a "$F")"
[ "$(stat -c %a "$F.bak")" = 600 ] && ed_pass || ed_fail "the .bak of a 0600 file is $(stat -c %a "$F.bak")"

ed_section "a scene's temporary and .bak are never more readable than the scene"
P="$W/scene"
ed_init "$P"
ed_make_scene "$P/wire/arm.gltf" - -
chmod 600 "$P/wire/arm.gltf"
hf_fault exit_after_create assign "$P/wire/arm.gltf" elbow 5
ed_expect 76 "the writer stopped right after creating its temporary"
temporary=$(ls -A "$P/wire" | grep '\.tmp\.' | head -n 1)
[ -n "$temporary" ] && ed_pass || ed_fail "the stopped writer left its temporary"
[ -n "$temporary" ] && [ "$(stat -c %a "$P/wire/$temporary")" = 600 ] && ed_pass ||
  ed_fail "the temporary of a 0600 scene's write was not 0600"
hf_run assign "$P/wire/arm.gltf" elbow 5
ed_expect 0 "assign"
[ "$(stat -c %a "$P/wire/arm.gltf")" = 600 ] && ed_pass || ed_fail "the scene stays 0600"
[ "$(stat -c %a "$P/wire/arm.gltf.bak")" = 600 ] && ed_pass || ed_fail "its .bak is 0600"
[ -z "$(ls -A "$P/wire" | grep '\.tmp\.')" ] && ed_pass ||
  ed_fail "the next run cleaned the stopped writer's temporary: $(ls -A "$P/wire")"

ed_section "a temporary left by a killed process is cleaned by the next run"
F="$W/killed.bulge_types"
printf 'bulge: "A" code: 1\nangle: 0\n0 0 0\n1 1 0.5\n' >"$F"
cp "$F" "$W/killed.before"
hf_fault exit_after_temp fmt "$F" -i
ed_expect 75 "fmt -i killed after writing its temporary"
cmp -s "$F" "$W/killed.before" && ed_pass || ed_fail "the killed write left the file as it was"
left=$(ls -A "$W" | grep -c '^\.killed\.bulge_types\.tmp\.' || true)
[ "$left" = 1 ] && ed_pass || ed_fail "the killed write left one temporary ($left)"
hf_run fmt "$F" -i
ed_expect 0 "the next fmt -i"
left=$(ls -A "$W" | grep -c '^\.killed\.bulge_types\.tmp\.' || true)
[ "$left" = 0 ] && ed_pass || ed_fail "the next run removed the temporary ($left left)"
# The same for a picture.
P="$W/killed_plot"
ed_init "$P"
hf_fault exit_after_temp plot --project "$P" Generic -o "$W/plot.png"
ed_expect 75 "plot killed after writing its temporary"
[ -n "$(ls -A "$W" | grep '^\.plot\.png\.tmp\.')" ] && ed_pass || ed_fail "plot left its temporary"
hf_run plot --project "$P" Generic -o "$W/plot.png"
ed_expect 0 "the next plot"
[ -z "$(ls -A "$W" | grep '^\.plot\.png\.tmp\.')" ] && ed_pass || ed_fail "the next plot cleaned it"

ed_section "an output that is a device or a FIFO is refused, never replaced"
mkfifo "$W/out_fifo.png"
hf_run plot --project "$W/linked" Generic -o "$W/out_fifo.png"
not_hung "plot into a FIFO"
[ "$ED_RC" -ne 0 ] && ed_pass || ed_fail "plot into a FIFO must fail"
ed_expect_err "refusing to replace it" "the refusal says why"
[ -p "$W/out_fifo.png" ] && ed_pass || ed_fail "the FIFO is left as it was"

ed_finish
