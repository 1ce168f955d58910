# Helpers of the editing CLI tests (editing_*_test.sh), sourced, never run
# alone. Every name starts with ed_ so that they sit beside tests/cli/lib.sh.
# Each check counts; ed_finish exits 1 when any failed.

# The editing tests use lib.sh's assertions beside their own counted checks.
# shellcheck source=lib.sh
source "$SOURCE_DIR/tests/cli/lib.sh"

unset BULGE_PROJECT BULGEKIT_FAULT

ED_FAILURES=0
ED_CHECKS=0
ED_RC=0

# ed_setup NAME: a fresh scratch folder $ED_WORK under $WORK_ROOT.
ed_setup() {
  ED_WORK="$WORK_ROOT/$1"
  chmod -R u+w "$ED_WORK" 2>/dev/null
  rm -rf "$ED_WORK"
  mkdir -p "$ED_WORK" || exit 2
}

ed_die() { echo "FATAL: $*" >&2; exit 2; }

# ed_init DIR: a new project at DIR (bulge init); $CAT is its catalogue.
ed_init() {
  "$BULGE" init "$1" >/dev/null || ed_die "bulge init failed"
  CAT="$1/misc_data/bulge_types"
}
ed_section() { echo "== $*"; }
ed_pass() { ED_CHECKS=$((ED_CHECKS + 1)); }
ed_fail() {
  ED_CHECKS=$((ED_CHECKS + 1))
  ED_FAILURES=$((ED_FAILURES + 1))
  echo "FAIL: $*" >&2
}
ed_show() {
  echo "  exit: $ED_RC" >&2
  sed 's/^/  out: /' "$ED_WORK/out" >&2
  sed 's/^/  err: /' "$ED_WORK/err" >&2
}

# ed_run ARGS...: runs $BULGE ARGS, stdout in $ED_WORK/out, stderr in $ED_WORK/err.
ed_run() {
  "$BULGE" "$@" >"$ED_WORK/out" 2>"$ED_WORK/err"
  ED_RC=$?
}

# ed_pty ANSWER ARGS...: runs $BULGE ARGS on a pseudo-terminal (script(1)),
# typing ANSWER and Enter; everything the terminal showed is in $ED_WORK/out.
ed_pty() {
  local answer=$1
  shift
  local command
  command=$(printf '%q ' "$BULGE" "$@")
  printf '%s\n' "$answer" | script -qec "$command" /dev/null >"$ED_WORK/out" 2>"$ED_WORK/err"
  ED_RC=$?
  tr -d '\r' <"$ED_WORK/out" >"$ED_WORK/out.tmp" && mv "$ED_WORK/out.tmp" "$ED_WORK/out"
}
ed_have_script() { command -v script >/dev/null 2>&1; }

ed_expect() {
  if [ "$ED_RC" -eq "$1" ]; then ed_pass; else
    ed_fail "$2: exit $ED_RC, expected $1"
    ed_show
  fi
}
ed_expect_out() {
  if grep -qF -- "$1" "$ED_WORK/out"; then ed_pass; else
    ed_fail "$2: stdout lacks: $1"
    ed_show
  fi
}
ed_expect_no_out() {
  if grep -qF -- "$1" "$ED_WORK/out"; then
    ed_fail "$2: stdout has: $1"
    ed_show
  else ed_pass; fi
}
ed_expect_err() {
  if grep -qF -- "$1" "$ED_WORK/err"; then ed_pass; else
    ed_fail "$2: stderr lacks: $1"
    ed_show
  fi
}
ed_expect_out_exact() {
  if [ "$(cat "$ED_WORK/out")" = "$1" ]; then ed_pass; else
    ed_fail "$2: stdout is not exactly: $1"
    ed_show
  fi
}

# ed_snapshot DIR, then ed_expect_unchanged DIR DESC: every file in DIR is
# byte for byte as it was (the lock file aside: it exists once anyone locked).
ed_snapshot() {
  rm -rf "$ED_WORK/snapshot"
  cp -a "$1" "$ED_WORK/snapshot"
}
ed_expect_unchanged() {
  local differences
  differences=$(diff -r -x '.bulge_types.lock' "$ED_WORK/snapshot" "$1" 2>&1)
  if [ -z "$differences" ] && cmp -s "$ED_WORK/snapshot/misc_data/bulge_types" "$1/misc_data/bulge_types"; then
    ed_pass
  else
    ed_fail "$2: files changed"
    echo "$differences" | head -20 | sed 's/^/  diff: /' >&2
  fi
}

# ed_refused DESC RULE ARGS...: the edit is refused (exit 1), names RULE, says
# nothing was changed, and leaves $P byte for byte as it was.
ed_refused() {
  local description=$1 rule=$2
  shift 2
  ed_snapshot "$P"
  ed_run "$@"
  ed_expect 1 "$description"
  ed_expect_err "$rule" "$description names the rule"
  ed_expect_err "nothing was changed" "$description says nothing was changed"
  ed_expect_unchanged "$P" "$description"
}

# ed_make_scene PATH SHOULDER_CODE ELBOW_CODE: a minimal skinned glTF (one
# triangle, joints shoulder -> elbow -> wrist); "-" gives a joint no bulge.
ed_make_scene() {
  local path=$1 shoulder=$2 elbow=$3
  local shoulder_extras='{}' elbow_extras='{}'
  [ "$shoulder" != - ] && shoulder_extras="{\"bulge_code\":$shoulder,\"bulge_factor\":1.5}"
  [ "$elbow" != - ] && elbow_extras="{\"bulge_code\":$elbow}"
  mkdir -p "$(dirname "$path")"
  cat >"$path" <<EOF
{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,1]}],
"nodes":[{"name":"arm","mesh":0,"skin":0},
{"name":"shoulder","children":[2],"extras":$shoulder_extras},
{"name":"elbow","translation":[0.3,0,0],"children":[3],"extras":$elbow_extras},
{"name":"wrist","translation":[0.26,0,0]}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0,"JOINTS_0":1,"WEIGHTS_0":2}}]}],
"skins":[{"joints":[1,2,3],"inverseBindMatrices":3}],
"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
{"bufferView":1,"componentType":5121,"count":3,"type":"VEC4"},
{"bufferView":2,"componentType":5126,"count":3,"type":"VEC4"},
{"bufferView":3,"componentType":5126,"count":3,"type":"MAT4"}],
"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":12},
{"buffer":0,"byteOffset":48,"byteLength":48},{"buffer":0,"byteOffset":96,"byteLength":192}],
"buffers":[{"byteLength":288,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAEAAAECAAABAAAAAAAAPwAAAD8AAAAAAAAAAAAAAD8AAAA/AAAAAAAAAAAAAIA/AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAAAAAAIA/AAAAAAAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAAAAAAAAACAPwAAgD8AAAAAAAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAAAAAAIA/AAAAAJqZmb4AAAAAAAAAAAAAgD8AAIA/AAAAAAAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAAAAAAAAACAPwAAAAApXA+/AAAAAAAAAAAAAIA/"}]}
EOF
}

ed_finish() {
  echo "$ED_CHECKS checks, $ED_FAILURES failed"
  [ "$ED_FAILURES" -eq 0 ]
  exit $?
}
