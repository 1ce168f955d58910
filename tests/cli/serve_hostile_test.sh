#!/usr/bin/env bash
# bulge serve against hostile clients (docs/serve.md "Slow and idle connections",
# docs/security.md "The editor server"): slow heads cannot starve real requests,
# a trickling head is cut at its total deadline, 500 concurrent requests are all
# answered, the Content-Type check is exact, and a preview whose positions are
# not finite is the 422 that `bulge deform` gives as an error. Loopback only.
set -euo pipefail
: "${BULGE:?}" "${SOURCE_DIR:?}" "${WORK_ROOT:?}"
. "$SOURCE_DIR/tests/cli/lib.sh"
. "$SOURCE_DIR/tests/cli/serve_lib.sh"
work="$WORK_ROOT/serve_hostile"
rm -rf "$work"
mkdir -p "$work"
make_project "$work/project"
trap stop_serve EXIT

start_serve "$work/project" "$work/serve.log"
base=${SERVE_URL%%/\?*}
token=${SERVE_URL##*token=}
port=${base##*:}
hostile() { python3 "$SOURCE_DIR/tests/cli/serve_hostile.py" "$port" "$token" "$1"; }

hostile slowloris || fail "slow connections starved real requests"
hostile deadline || fail "a trickling request head was not cut at its deadline"
hostile burst || fail "concurrent requests went unanswered"

# The Content-Type is application/json exactly, parameters allowed.
post_check() {
  curl -s -o "$work/body" -w '%{http_code}' -H "Authorization: Bearer $token" \
    -H "Content-Type: $1" --data '{"definition":{}}' "$base/api/check"
}
assert_eq "$(post_check 'application/jsonp')" 415 "application/jsonp is not JSON"
assert_eq "$(post_check 'application/json-seq')" 415 "application/json-seq is not JSON"
assert_eq "$(post_check 'text/plain; x=application/json')" 415 "a parameter is not the type"
for type in 'application/json' 'application/json; charset=utf-8' 'Application/JSON;charset=UTF-8'; do
  code=$(post_check "$type")
  # Past the type check: the empty definition is refused for its content.
  assert_eq "$code" 400 "Content-Type '$type' is JSON"
  assert_not_contains "$(cat "$work/body")" "Content-Type" "'$type' passed the type check"
done

# A definition with x = 1.797e308: deform refuses the scene, the preview says the same.
sed -i '0,/^0.450000 0.420000 0.075000$/s//0.450000 1.797e308 0.075000/' \
  "$work/project/misc_data/bulge_types"
grep -q '^0.450000 1.797e308 0.075000$' "$work/project/misc_data/bulge_types" ||
  fail "the test's Biceps keypoint was not found to edit"
run "$BULGE" deform "$work/project/wire/arm.gltf" --project "$work/project" --time 1 \
  -o "$work/deformed.obj"
assert_eq "$status" 2 "bulge deform refuses the non-finite result"
deform_message=$err
curl -s -H "Authorization: Bearer $token" "$base/api/bulges/2" -o "$work/biceps.json"
python3 - "$work/biceps.json" "$work/preview.json" <<'EOF'
import json, sys
definition = json.load(open(sys.argv[1]))["definition"]
json.dump({"code": 2, "definition": definition, "bend": 90, "format": "json"},
          open(sys.argv[2], "w"))
EOF
grep -q '1.797e+308\|1.797e308\|1.797e+308' "$work/preview.json" ||
  fail "the served definition lost the huge x: $(cat "$work/preview.json")"
code=$(curl -s -o "$work/body" -w '%{http_code}' -H "Authorization: Bearer $token" \
  -H 'Content-Type: application/json' --data @"$work/preview.json" "$base/api/preview")
assert_eq "$code" 422 "the non-finite preview is refused: $(head -c 200 "$work/body")"
preview_message=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["error"])' \
  "$work/body")
# deform: "bulge: PROJECT/wire/arm.gltf: arm[0]: MESSAGE"; preview: "wire/arm.gltf: arm[0]: MESSAGE".
assert_contains "$deform_message" "$preview_message" "the preview gives deform's message"
assert_contains "$preview_message" "arm[0]: " "the preview names the mesh"

kill -0 "$SERVE_PID" || fail "bulge serve died"
stop_serve
echo "serve hostile: ok"
