#!/usr/bin/env bash
# `bulge assign` and `bulge recode` on the same scene at the same time, many
# times: scene saves take the project's lock and refuse a scene that changed on
# disk since it was read (docs/projects.md), so no update is lost. Each round,
# recode moves "Generic" (on the shoulder) between 5 and 105 while assign gives
# the elbow another code; afterwards the shoulder has the catalogue's code, and
# the elbow has the assigned code when assign said it succeeded, or, when it
# was refused with exit 1 as stale, the code it had before.
set -u
source "$SOURCE_DIR/tests/cli/journal_lib.sh"

ROUNDS=30
ed_setup journal_race
P="$ED_WORK/p"
"$BULGE" init "$P" >/dev/null
ed_make_scene "$P/wire/a.gltf" 5 6
# More scenes, so that the recode takes long enough to overlap with assign.
for i in 1 2 3 4 5 6 7 8; do ed_make_scene "$P/wire/b$i.gltf" 5 5; done

saved=0
stale=0
for ((round = 1; round <= ROUNDS; round++)); do
  code=$(jl_catalogue_code "$P" Generic)
  other=$((code == 5 ? 105 : 5))
  elbow_before=$(jl_codes "$P/wire/a.gltf" | sed -n 2p)
  elbow_wanted=$((elbow_before == 6 ? 2 : 6))
  "$BULGE" recode "$code" "$other" --yes --project "$P" >"$ED_WORK/recode.out" 2>"$ED_WORK/recode.err" &
  recode_pid=$!
  # Started at slightly different moments each round, to meet the recode at various points.
  sleep "0.0$((RANDOM % 10))"
  "$BULGE" assign "$P/wire/a.gltf" elbow "$elbow_wanted" >"$ED_WORK/assign.out" 2>"$ED_WORK/assign.err"
  assign_status=$?
  wait "$recode_pid"
  recode_status=$?
  [ "$recode_status" = 0 ] || fail "round $round: recode exit $recode_status: $(cat "$ED_WORK/recode.err")"
  assert_eq "$(jl_catalogue_code "$P" Generic)" "$other" "round $round: the catalogue has the recoded code"
  codes=$(jl_codes "$P/wire/a.gltf" | tr '\n' ' ')
  case "$assign_status" in
    0)
      saved=$((saved + 1))
      assert_eq "$codes" "$other $elbow_wanted " "round $round: both the recode and the assign are in the scene"
      ;;
    1)
      stale=$((stale + 1))
      assert_contains "$(cat "$ED_WORK/assign.err")" "changed on disk since it was read" \
        "round $round: a refused assign says the scene was stale"
      assert_eq "$codes" "$other $elbow_before " "round $round: the recode is in the scene, the refused assign is not"
      ;;
    *) fail "round $round: assign exit $assign_status: $(cat "$ED_WORK/assign.err")" ;;
  esac
done
jl_no_leftovers "$P" "after the races"
echo "$ROUNDS rounds: assign saved $saved times, was refused as stale $stale times; no update lost"
echo "ok"
