#!/usr/bin/env bash
# The three.js example page (examples/three/, docs/runtime.md) end to end: `bulge demo`
# writes the bake, the page, the runtime and three are served as the README says (the
# repository's layout, by python3 -m http.server on a free port), and
# tests/e2e/runtime_page.spec.mjs drives Debian's chromium through playwright-core.
# Screenshots are kept in $WORK_ROOT/artifacts/runtime_page (never committed).
set -uo pipefail
source "$SOURCE_DIR/tests/cli/lib.sh"
chromium=${CHROMIUM:-/usr/bin/chromium}
[ -x "$chromium" ] || fail "$chromium is missing: run scripts/setup.sh"
[ -d "$SOURCE_DIR/node_modules/playwright-core" ] || fail "node_modules/playwright-core is missing: run scripts/setup.sh"
work="$WORK_ROOT/runtime_page"
artifacts="$WORK_ROOT/artifacts/runtime_page"
rm -rf "$work" "$artifacts"
mkdir -p "$work/site" "$artifacts" || exit 1

assert_exit 0 "$BULGE" demo "$work/site/bulge-demo"
for part in examples runtime node_modules; do
  ln -s "$SOURCE_DIR/$part" "$work/site/$part" || fail "cannot link $part"
done

python3 -u -m http.server 0 --bind 127.0.0.1 --directory "$work/site" >"$work/http.log" 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null' EXIT
port=
for _ in $(seq 100); do
  port=$(sed -n 's/.*port \([0-9][0-9]*\).*/\1/p' "$work/http.log" | head -1)
  [ -n "$port" ] && break
  sleep 0.1
done
[ -n "$port" ] || fail "the HTTP server did not start: $(cat "$work/http.log")"
run curl -sf "http://127.0.0.1:$port/examples/three/index.html"
[ "$status" -eq 0 ] || fail "the page is not served: $err"

PAGE_URL="http://127.0.0.1:$port/examples/three/" ARTIFACTS="$artifacts" CHROMIUM="$chromium" \
  node "$SOURCE_DIR/tests/e2e/runtime_page.spec.mjs" || fail "the example page test failed (see $artifacts)"
[ -s "$artifacts/runtime_page.png" ] || fail "no screenshot kept"
echo "screenshots: $artifacts"
echo "PASS"
