#!/usr/bin/env bash
# The browser Lister and Section editor end to end: a project with a scene
# that references "Biceps", `bulge serve` on a free port, and
# tests/e2e/editor.spec.mjs driving Debian's chromium through playwright-core.
# Screenshots are kept in $WORK_ROOT/artifacts/serve_e2e (never committed).
set -euo pipefail
: "${BULGE:?}" "${SOURCE_DIR:?}" "${WORK_ROOT:?}"
. "$SOURCE_DIR/tests/cli/serve_lib.sh"
chromium=${CHROMIUM:-/usr/bin/chromium}
if [ ! -x "$chromium" ]; then
  echo "serve_e2e: $chromium is missing: run scripts/setup.sh" >&2
  exit 1
fi
if [ ! -d "$SOURCE_DIR/node_modules/playwright-core" ]; then
  echo "serve_e2e: node_modules/playwright-core is missing: run scripts/setup.sh" >&2
  exit 1
fi
work="$WORK_ROOT/serve_e2e"
artifacts="$WORK_ROOT/artifacts/serve_e2e"
rm -rf "$work" "$artifacts"
mkdir -p "$work" "$artifacts"
make_project "$work/project"
trap stop_serve EXIT

start_serve "$work/project" "$work/serve.log"
echo "url: ${SERVE_URL%%token=*}token=..."
BULGE="$BULGE" BULGE_URL="$SERVE_URL" BULGE_PROJECT_DIR="$work/project" ARTIFACTS="$artifacts" CHROMIUM="$chromium" \
  node "$SOURCE_DIR/tests/e2e/editor.spec.mjs"
kill -0 "$SERVE_PID"  # still up after the whole session
stop_serve
echo "screenshots: $artifacts"
