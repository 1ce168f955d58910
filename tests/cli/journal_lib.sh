# Helpers of the journal tests (recode_crash, journal_faults, journal_race),
# sourced, never run alone. Every name starts with jl_. They build on
# tests/cli/lib.sh (fail) and tests/cli/editing_lib.sh (ed_make_scene).

source "$SOURCE_DIR/tests/cli/lib.sh"
source "$SOURCE_DIR/tests/cli/editing_lib.sh"

# jl_codes SCENE: every bulge_code in the scene, one per line, in file order.
jl_codes() {
  grep -oE '"bulge_code": ?[0-9]+' "$1" | grep -oE '[0-9]+$'
}

# jl_catalogue_code PROJECT NAME: the code of the definition NAME in the catalogue, or nothing.
jl_catalogue_code() {
  sed -nE "s/^bulge: \"$2\" code: ([0-9]+)\$/\1/p" "$1/misc_data/bulge_types"
}

# jl_no_leftovers PROJECT WHAT: no journal and no temporary file of any writer is left.
jl_no_leftovers() {
  local left
  left=$(find "$1/misc_data" "$1/wire" -name '.bulge_journal' -o -name '*bulge-journal*' \
    -o -name '*.tmp*' 2>/dev/null)
  [ -z "$left" ] || fail "$2: left over: $left"
}

# jl_scenes_on PROJECT PREFIX COUNT CODE WHAT: each of the COUNT scenes
# wire/PREFIX1.gltf .. wire/PREFIXCOUNT.gltf exists and references CODE on
# both joints. One grep for all of them: these machines are slow to fork.
jl_scenes_on() {
  local project=$1 prefix=$2 count=$3 code=$4 what=$5 i line
  local -A seen=()
  local files=()
  for ((i = 1; i <= count; i++)); do files+=("$project/wire/$prefix$i.gltf"); done
  while IFS= read -r line; do
    [[ "$line" =~ ^(.*):\"bulge_code\":\ ?([0-9]+)$ ]] || fail "$what: cannot read [$line]"
    [ "${BASH_REMATCH[2]}" = "$code" ] ||
      fail "$what: the catalogue has code $code, but ${BASH_REMATCH[1]#"$project/"} references ${BASH_REMATCH[2]}"
    seen[${BASH_REMATCH[1]}]=$((${seen[${BASH_REMATCH[1]}]:-0} + 1))
  done < <(grep -oHE '"bulge_code": ?[0-9]+' "${files[@]}" 2>&1)
  for file in "${files[@]}"; do
    [ "${seen[$file]:-0}" = 2 ] ||
      fail "$what: the catalogue has code $code, but ${file#"$project/"} has ${seen[$file]:-0} of its 2 joints on it"
  done
}

# jl_recode_agrees PROJECT COUNT WHAT: the catalogue holds "Generic" under 5
# or 105, and every one of the COUNT scenes wire/sNN.gltf references that code
# on both joints. Prints the code.
jl_recode_agrees() {
  local project=$1 count=$2 what=$3 code
  code=$(jl_catalogue_code "$project" Generic)
  [ "$code" = 5 ] || [ "$code" = 105 ] || fail "$what: the catalogue has Generic under [$code]"
  jl_scenes_on "$project" s "$count" "$code" "$what"
  echo "$code"
}

# jl_recode_project PROJECT COUNT: a project whose COUNT scenes wire/s1..sCOUNT.gltf
# have both bulged joints on code 5 ("Generic" in the default catalogue).
jl_recode_project() {
  local i
  "$BULGE" init "$1" >/dev/null || fail "bulge init $1"
  ed_make_scene "$1/wire/s1.gltf" 5 5
  for ((i = 2; i <= $2; i++)); do cp "$1/wire/s1.gltf" "$1/wire/s$i.gltf"; done
}

# jl_merge_source DIR COUNT: a project whose catalogue has "Q biceps" on code 2
# (which the default catalogue gives to "Biceps", so a merge remaps it) and
# COUNT scenes wire/qNN.gltf with both joints on 2.
jl_merge_source() {
  local i
  "$BULGE" init "$1" >/dev/null || fail "bulge init $1"
  printf 'bulge: "Q biceps" code: 2\nangle: 0\n0 0 0\n0.5 0.5 0.4\n1 1 0\n' >"$1/misc_data/bulge_types"
  ed_make_scene "$1/wire/q1.gltf" 2 2
  for ((i = 2; i <= $2; i++)); do cp "$1/wire/q1.gltf" "$1/wire/q$i.gltf"; done
}

# jl_merge_agrees PROJECT COUNT WHAT: either the merge did not happen (no
# "Q biceps" in the catalogue and no copied scene) or it did in full (every
# one of the COUNT copied scenes references the code "Q biceps" got). Prints
# "none" or "merged".
jl_merge_agrees() {
  local project=$1 count=$2 what=$3 code copied
  code=$(jl_catalogue_code "$project" "Q biceps")
  copied=$(find "$project/wire" -maxdepth 1 -name 'q*.gltf' | wc -l)
  if [ -z "$code" ]; then
    [ "$copied" = 0 ] || fail "$what: the catalogue has no \"Q biceps\", but $copied scenes were copied"
    echo none
    return
  fi
  [ "$code" != 2 ] || fail "$what: \"Q biceps\" kept code 2, which Biceps has"
  jl_scenes_on "$project" q "$count" "$code" "$what"
  echo merged
}

# jl_time_ms CMD...: runs CMD (output to $ED_WORK/out and $ED_WORK/err, exit
# status in $status) and sets $took to its duration in milliseconds, measured
# without starting any other process (they are slow on a loaded machine).
jl_time_ms() {
  local t0=${EPOCHREALTIME/./}
  "$@" >"$ED_WORK/out" 2>"$ED_WORK/err"
  status=$?
  took=$(((${EPOCHREALTIME/./} - t0) / 1000))
  out=$(<"$ED_WORK/out")
  err=$(<"$ED_WORK/err")
}
