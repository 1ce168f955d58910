#!/usr/bin/env bash
# bulge serve from a fresh checkout: starts, prints a URL with a token, serves
# the page and the API with the token, refuses the API without it, stops on SIGTERM.
set -euo pipefail
: "${BULGE:?}" "${SOURCE_DIR:?}" "${WORK_ROOT:?}"
. "$SOURCE_DIR/tests/cli/serve_lib.sh"
work="$WORK_ROOT/serve_smoke"
rm -rf "$work"
mkdir -p "$work/project/misc_data"
trap stop_serve EXIT

start_serve "$work/project" "$work/serve.log"
echo "url: $SERVE_URL"
[[ "$SERVE_URL" =~ ^http://127\.0\.0\.1:[0-9]+/\?token=[0-9a-f]{32}$ ]] || { echo "bad URL: $SERVE_URL"; exit 1; }
base=${SERVE_URL%%/\?*}
token=${SERVE_URL##*token=}

status() { curl -s -o "$work/body" -w '%{http_code}' "$@"; }

[ "$(status "$base/")" = 200 ] || { echo "GET / failed"; exit 1; }
grep -q '<html' "$work/body"
[ "$(status "$base/app.js")" = 200 ]
[ "$(status "$base/vendor/three.module.js")" = 200 ]
[ "$(status "$base/api/bulges?token=$token")" = 200 ] || { echo "GET /api/bulges failed"; cat "$work/body"; exit 1; }
grep -q '"name":"Generic","code":5' "$work/body"
[ "$(status -H "Authorization: Bearer $token" "$base/api/bulges")" = 200 ]
[ "$(status "$base/api/bulges")" = 401 ] || { echo "no token must be 401"; exit 1; }
grep -q '"error"' "$work/body"
[ "$(status "$base/api/bulges?token=0000")" = 401 ]
[ "$(status -H "Host: evil.example:80" "$base/api/bulges?token=$token")" = 403 ]
[ "$(status -H "Origin: http://evil.example" "$base/api/bulges?token=$token")" = 403 ]
# The default catalogue was installed on start.
[ -f "$work/project/misc_data/bulge_types" ]

stop_serve
if curl -s -o /dev/null "$base/" 2>/dev/null; then echo "still serving after SIGTERM"; exit 1; fi
echo "serve smoke: ok"
