# Shared by the serve tests (sourced, not run: it does not end in _test.sh).
# start_serve PROJECT LOG: starts `$BULGE serve` on a free port in the
# background and sets SERVE_PID and SERVE_URL (with the token).
start_serve() {
  local project=$1 log=$2
  "$BULGE" serve --project "$project" --port 0 >"$log" 2>"$log.err" &
  SERVE_PID=$!
  SERVE_URL=""
  for _ in $(seq 1 200); do
    SERVE_URL=$(grep -m1 '^http://' "$log" 2>/dev/null || true)
    [ -n "$SERVE_URL" ] && return 0
    if ! kill -0 "$SERVE_PID" 2>/dev/null; then
      echo "bulge serve exited early:" >&2
      cat "$log" "$log.err" >&2
      return 1
    fi
    sleep 0.1
  done
  echo "bulge serve printed no URL" >&2
  cat "$log" "$log.err" >&2
  return 1
}

# stop_serve: SIGTERM to the server started above, and wait for it.
stop_serve() {
  if [ -n "${SERVE_PID:-}" ] && kill -0 "$SERVE_PID" 2>/dev/null; then
    kill -TERM "$SERVE_PID"
    wait "$SERVE_PID" || true
  fi
  SERVE_PID=""
}

# make_project DIR: the project `bulge demo` makes, the default catalogue and
# the demo arm in wire/ referencing "Biceps" (code 2), with only that scene kept
# so the test knows every reference. Fails, with the tool's output, otherwise.
make_project() {
  local dir=$1
  if ! "$BULGE" demo "$dir" >"$dir.demo.log" 2>&1 || [ ! -f "$dir/wire/arm.gltf" ]; then
    echo "make_project: bulge demo made no wire/arm.gltf in $dir:" >&2
    cat "$dir.demo.log" >&2
    return 1
  fi
  find "$dir/wire" -type f ! -name arm.gltf ! -name '*.bin' -delete
}
