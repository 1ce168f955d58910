#!/usr/bin/env bash
# Two processes each run 200 `bulge add` at the same time on one project:
# the catalogue ends with all 400 new definitions, every code unique, valid.
set -u
: "${BULGE:?BULGE must name the bulge binary}" "${SOURCE_DIR:?}" "${WORK_ROOT:?}"
# shellcheck source=editing_lib.sh
source "$SOURCE_DIR/tests/cli/editing_lib.sh"
ed_setup editing_concurrency

C="$ED_WORK/c"
ed_init "$C"
before=$(grep -c '^bulge:' "$CAT")

adder() {
  local i
  for i in $(seq 1 200); do
    "$BULGE" add "worker $1 number $i" --project "$C" >/dev/null 2>>"$ED_WORK/err.$1" ||
      echo "worker $1 add $i failed" >>"$ED_WORK/failures"
  done
}
adder 1 &
first=$!
adder 2 &
second=$!
wait "$first" "$second"

if [ -s "$ED_WORK/failures" ]; then
  ed_fail "some adds failed: $(head -n 5 "$ED_WORK/failures")"
  head -n 5 "$ED_WORK/err.1" "$ED_WORK/err.2" >&2
else ed_pass; fi
after=$(grep -c '^bulge:' "$CAT")
[ "$after" -eq $((before + 400)) ] && ed_pass || ed_fail "expected $((before + 400)) definitions, found $after"
for worker in 1 2; do
  n=$(grep -c "^bulge: \"worker $worker number [0-9]*\"" "$CAT")
  [ "$n" -eq 200 ] && ed_pass || ed_fail "worker $worker: expected 200 definitions, found $n"
done
duplicates=$(grep -o 'code: [0-9]*$' "$CAT" | sort | uniq -d)
[ -z "$duplicates" ] && ed_pass || ed_fail "duplicate codes: $duplicates"
ed_run check "$CAT"
ed_expect 0 "bulge check is clean after the concurrent adds"
if ls -A "$C/misc_data" | grep -q '^\.bulge_types\.tmp\.'; then
  ed_fail "temporary files were left behind"
else ed_pass; fi
[ ! -s "$C/misc_data/errlog" ] || ! grep -q "error" "$C/misc_data/errlog" && ed_pass ||
  ed_fail "the errlog records errors: $(head -n 3 "$C/misc_data/errlog")"

ed_finish
