#!/usr/bin/env bash
# `bulge recode` and `bulge merge --scenes` (with remapped codes) change the
# catalogue and 30 scenes as one journalled edit (docs/projects.md, "Edits
# that change several files"). Each is killed with SIGKILL at 20 random
# instants spread over its own measured duration; after each kill the next
# command (`bulge refs`) finishes or undoes the edit, and then the catalogue
# and all 30 scenes agree, and no journal or temporary file is left.
set -u
source "$SOURCE_DIR/tests/cli/journal_lib.sh"

SCENES=30
TRIALS=20
ed_setup recode_crash
W=$ED_WORK
# A kill -9 loses nothing that was written (the page cache survives the
# process), so the crashes are as real in memory; /dev/shm, where there is one,
# spares the test the flushes of a shared disk, which dominate its time.
if [ -d /dev/shm ] && [ -w /dev/shm ]; then
  W=$(mktemp -d /dev/shm/bulge_recode_crash.XXXXXX)
  trap 'rm -rf "$W"' EXIT
fi

# delays MS: TRIALS random delays in milliseconds, from 0 to 1.2 x MS, spread
# evenly (one per slice of the range, at a random place in it) so that every
# phase of the command is hit, the very start and the end included.
delays() {
  local span=$(($1 * 12 / 10 + 1)) i
  for ((i = 0; i < TRIALS; i++)); do
    echo $((span * i / TRIALS + RANDOM % (span / TRIALS + 1)))
  done
}

# A pipe nobody writes to: `read -t` on it waits without starting a process,
# which on a loaded machine would make every kill late.
exec {never}<> <(:)

# kill_after MS CMD...: starts CMD, kills it with SIGKILL after MS milliseconds
# (if it is still running), and waits for it.
kill_after() {
  local ms=$1
  shift
  "$@" >/dev/null 2>&1 &
  local pid=$!
  read -r -t "$(printf '%d.%03d' $((ms / 1000)) $((ms % 1000)))" -u "$never"
  kill -KILL "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
}

echo "== recode, killed"
P="$W/p"
jl_recode_project "$P" "$SCENES"
# The duration is the shortest of three runs: a loaded machine makes single runs slow.
duration=
for codes in "5 105" "105 5" "5 105"; do
  set -- $codes
  jl_time_ms "$BULGE" recode "$1" "$2" --yes --project "$P"
  assert_eq "$status" 0 "an uninterrupted recode succeeds ($err)"
  if [ -z "$duration" ] || [ "$took" -lt "$duration" ]; then duration=$took; fi
  assert_eq "$(jl_recode_agrees "$P" "$SCENES" "an uninterrupted recode")" "$2" "the recode went through"
  assert_eq "$(grep -c "^rewrote wire/s[0-9]*.gltf joint \(shoulder\|elbow\): code $1 -> $2\$" <<<"$out")" \
    $((2 * SCENES)) "an uninterrupted recode reports every joint it rewrote"
  jl_no_leftovers "$P" "an uninterrupted recode"
done
echo "recode of $SCENES scenes took $duration ms; killing it $TRIALS times within $((duration * 12 / 10)) ms"
old_state=0
new_state=0
finished=0
undone=0
trial=0
for delay in $(delays "$duration"); do
  trial=$((trial + 1))
  code=$(jl_catalogue_code "$P" Generic)
  other=$((code == 5 ? 105 : 5))
  kill_after "$delay" "$BULGE" recode "$code" "$other" --yes --project "$P"
  assert_exit 0 "$BULGE" refs --project "$P"
  case "$err" in *"finished the interrupted edit"*) finished=$((finished + 1)) ;; esac
  case "$err" in *"undid the interrupted edit"*) undone=$((undone + 1)) ;; esac
  now=$(jl_recode_agrees "$P" "$SCENES" "recode $code -> $other killed after $delay ms (trial $trial)")
  jl_no_leftovers "$P" "recode killed after $delay ms (trial $trial)"
  if [ "$now" = "$code" ]; then old_state=$((old_state + 1)); else new_state=$((new_state + 1)); fi
done
echo "recode: $TRIALS kills; $old_state left on the old code, $new_state on the new one;" \
  "$finished finished and $undone undone by the next command"
# Random kills rarely land in the short stretch between the journal and its
# removal; these stop the command there on purpose (the fault hook exits as a
# kill would), after 0, 1 (the catalogue), 2 and every scene but one.
for n in 0 1 2 $SCENES; do
  code=$(jl_catalogue_code "$P" Generic)
  other=$((code == 5 ? 105 : 5))
  BULGEKIT_FAULT=journal_exit_after:$n assert_exit 75 "$BULGE" recode "$code" "$other" --yes --project "$P"
  [ -f "$P/misc_data/.bulge_journal" ] || fail "recode stopped after $n files left its journal"
  assert_exit 0 "$BULGE" refs --project "$P"
  assert_contains "$err" "finished the interrupted edit \"recode $code -> $other\"" \
    "the next command says it finished the recode stopped after $n files"
  assert_eq "$(jl_recode_agrees "$P" "$SCENES" "recode stopped after $n files")" "$other" \
    "the recode stopped after $n files is finished"
  jl_no_leftovers "$P" "recode stopped after $n files"
  finished=$((finished + 1))
done
# The next command said what it did, and the errlog has it.
if [ "$finished" -gt 0 ]; then
  grep -q 'misc_data/.bulge_journal: warning: finished the interrupted edit "recode' "$P/misc_data/errlog" ||
    fail "the errlog records the finished edit"
fi

echo "== merge --scenes with a remapped code, killed"
Q="$W/q"
jl_merge_source "$Q" "$SCENES"
P0="$W/p0"
"$BULGE" init "$P0" >/dev/null
M="$W/m"
cp -a "$P0" "$M"
duration=
for run in 1 2 3; do
  rm -rf "$M"
  cp -a "$P0" "$M"
  jl_time_ms "$BULGE" merge "$Q" --scenes "$Q/wire" --project "$M"
  assert_eq "$status" 0 "an uninterrupted merge succeeds ($err)"
  if [ -z "$duration" ] || [ "$took" -lt "$duration" ]; then duration=$took; fi
  assert_contains "$out" "2 -> " "the merge remaps code 2"
  assert_eq "$(jl_merge_agrees "$M" "$SCENES" "an uninterrupted merge")" merged "the merge went through"
  jl_no_leftovers "$M" "an uninterrupted merge"
done
echo "merge of $SCENES scenes took $duration ms; killing it $TRIALS times within $((duration * 12 / 10)) ms"
none=0
merged=0
trial=0
for delay in $(delays "$duration"); do
  trial=$((trial + 1))
  rm -rf "$M"
  cp -a "$P0" "$M"
  kill_after "$delay" "$BULGE" merge "$Q" --scenes "$Q/wire" --project "$M"
  assert_exit 0 "$BULGE" refs --project "$M"
  now=$(jl_merge_agrees "$M" "$SCENES" "merge killed after $delay ms (trial $trial)")
  jl_no_leftovers "$M" "merge killed after $delay ms (trial $trial)"
  if [ "$now" = none ]; then none=$((none + 1)); else merged=$((merged + 1)); fi
done
echo "merge: $TRIALS kills; $none left unmerged, $merged merged in full"
for n in 0 1 17; do
  rm -rf "$M"
  cp -a "$P0" "$M"
  BULGEKIT_FAULT=journal_exit_after:$n assert_exit 75 "$BULGE" merge "$Q" --scenes "$Q/wire" --project "$M"
  assert_exit 0 "$BULGE" refs --project "$M"
  assert_contains "$err" "finished the interrupted edit \"merge $Q/misc_data/bulge_types with its scenes\"" \
    "the next command says it finished the merge stopped after $n files"
  assert_eq "$(jl_merge_agrees "$M" "$SCENES" "merge stopped after $n files")" merged \
    "the merge stopped after $n files is finished"
  jl_no_leftovers "$M" "merge stopped after $n files"
done
echo "ok"
