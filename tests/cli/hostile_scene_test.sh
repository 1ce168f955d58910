#!/usr/bin/env bash
# Hostile scenes through the real binary (docs/security.md, "Scenes and the files they name"):
# the hand-written corpus in tests/data/hostile/ is refused with the rule each file breaks, and
# scenes made here from the demo arm, whose buffers and images name files outside their project,
# a link to outside and /dev/zero, are refused by `bake` and `deform` without any outside file
# being opened (strace) or any outside byte reaching an output. BULGE, SOURCE_DIR and WORK_ROOT
# come from CTest.
set -euo pipefail
# shellcheck source=/dev/null
source "$SOURCE_DIR/tests/cli/lib.sh"
work="$WORK_ROOT/hostile_scene"
rm -rf "$work" && mkdir -p "$work"
work=$(cd "$work" && pwd -P)
command -v strace >/dev/null || fail "strace is not installed (scripts/setup.sh installs it)"
hostile="$SOURCE_DIR/tests/data/hostile"

# --- the hand-written corpus -------------------------------------------------------------------

proj="$work/proj"
"$BULGE" init "$proj" >/dev/null
declare -A expected=(
  [buffer_traversal]="buffer 0: uri '../../../../etc/passwd' is refused: it leads outside the scene's folder"
  [buffer_traversal_encoded]="buffer 0: uri '..%2F..%2F..%2F..%2Fetc%2Fpasswd' is refused: it leads outside the scene's folder"
  [buffer_absolute]="buffer 0: uri '/etc/passwd' is refused: it is an absolute path, and a scene may only name files by a path relative to its own folder"
  [buffer_file_uri]="buffer 0: uri 'file:///etc/passwd' is refused: a file: URI is an absolute path"
  [image_traversal]="image 0: uri '../../secret' is refused: it leads outside the scene's folder"
  [skin_joint_2p32]="skin 0: 'joints[1]' is 4294967297, more than the largest value bulgekit reads (2147483647)"
  [node_mesh_2p32]="node 0: 'mesh' is 4294967296, more than the largest value bulgekit reads (2147483647)"
  [sparse_count_2p32]="accessor 0 sparse: 'count' is 4294967299, more than the largest value bulgekit reads (2147483647)"
  [data_uri_length]="buffer 0: its data: URI holds 3 bytes, but its byteLength is 1000000"
  [buffer_view_zero]="bufferView 0 has byteLength 0"
)
count=0
for file in "$hostile"/*.gltf; do
  name=$(basename "$file" .gltf)
  [ -n "${expected[$name]:-}" ] || fail "tests/data/hostile/$name.gltf has no expected message here"
  scene="$proj/wire/$name.gltf"
  cp "$file" "$scene"
  for command in deform bake; do
    assert_exit 1 "$BULGE" "$command" "$scene" -o "$work/$name.glb"
    assert_contains "$err" "$scene: error: ${expected[$name]}" "$command $name.gltf"
    # The file is named once per line, in front.
    while IFS= read -r line; do
      rest=${line#"$scene: "}
      assert_not_contains "$rest" "$scene" "$command $name.gltf names the scene twice"
    done <<<"$err"
    [ ! -e "$work/$name.glb" ] || fail "$command $name.gltf wrote an output"
  done
  count=$((count + 1))
done
[ "$count" -ge 10 ] || fail "only $count hostile scenes in tests/data/hostile"

# Absolute paths and file: URIs of a file that exists say why, not "File not found".
echo "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef" | head -c 64 >"$work/real.bin"
for uri in "$work/real.bin" "file://$work/real.bin"; do
  printf '{"asset":{"version":"2.0"},"buffers":[{"byteLength":64,"uri":"%s"}]}' "$uri" \
    >"$proj/wire/abs.gltf"
  assert_exit 1 "$BULGE" deform "$proj/wire/abs.gltf" -o "$work/abs.obj"
  assert_contains "$err" "is an absolute path, and a scene may only name files by a path relative"
  assert_not_contains "$err" "not found"
done

# A FIFO as the scene: an error at once, not a wait for a writer.
mkfifo "$proj/wire/fifo.gltf"
run timeout 20 "$BULGE" bake "$proj/wire/fifo.gltf" -o "$work/fifo.glb"
[ "$status" != 124 ] || fail "bake of a FIFO scene waited"
assert_contains "$err" "fifo.gltf"
rm -f "$proj/wire/fifo.gltf"

# --- scenes made from the demo arm ---------------------------------------------------------------
#
# demo/ is the project (its catalogue holds the arm's codes); outside/ is beside it. The secret
# files are real buffer bytes with a marker after them, so that a scene naming them loads when its
# uri is followed, and the marker shows whether they reached an output.

demo="$work/demo"
outside="$work/outside"
outdir="$work/out"
mkdir -p "$outside" "$outdir"
"$BULGE" demo "$demo" >/dev/null
marker="BULGEKIT-OUTSIDE-SECRET-5d1c9e"
python3 - "$demo/wire" "$outside" "$marker" <<'EOF'
import base64, json, sys
wire, outside, marker = sys.argv[1], sys.argv[2], sys.argv[3].encode()
arm = json.load(open(f"{wire}/arm.gltf"))
uri = arm["buffers"][0]["uri"]
data = base64.b64decode(uri[uri.index(",") + 1:])
secret = data + marker + b"\0" * (-(len(data) + len(marker)) % 4)
open(f"{outside}/secret.bin", "wb").write(secret)
open(f"{outside}/secret.png", "wb").write(b"\x89PNG\r\n\x1a\n" + marker)
open(f"{wire}/arm.bin", "wb").write(data)
open(f"{wire}/texture.png", "wb").write(b"\x89PNG\r\n\x1a\nINSIDE-TEXTURE")

def scene(name, buffer_uri, length, image_uri=None):
    j = json.loads(json.dumps(arm))
    j["buffers"][0] = {"byteLength": length, "uri": buffer_uri}
    if image_uri is not None:
        j["images"] = [{"uri": image_uri, "mimeType": "image/png"}]
    json.dump(j, open(f"{wire}/{name}.gltf", "w"))

scene("traversal", "../../outside/secret.bin", len(secret))
scene("traversal_encoded", "..%2F..%2Foutside%2Fsecret.bin", len(secret))
scene("linked", "linked.bin", len(secret))
scene("image_secret", "arm.bin", len(data), "../../outside/secret.png")
scene("image_linked", "arm.bin", len(data), "linked.png")
scene("image_zero", "arm.bin", len(data), "zero.png")
scene("inside", "arm.bin", len(data), "texture.png")
EOF
ln -s "$outside/secret.bin" "$demo/wire/linked.bin"
ln -s "$outside/secret.png" "$demo/wire/linked.png"
ln -s /dev/zero "$demo/wire/zero.png"

# leaks FILE: whether the marker is in FILE, as bytes or inside any base64 data: URI of its JSON.
leaks() {
  python3 - "$1" "$marker" <<'EOF'
import base64, json, re, struct, sys
raw = open(sys.argv[1], "rb").read()
marker = sys.argv[2].encode()
if marker in raw:
    sys.exit(0)
text = raw[20:20 + struct.unpack("<I", raw[12:16])[0]] if raw[:4] == b"glTF" else raw
for match in re.finditer(rb'"data:[^",]*;base64,([A-Za-z0-9+/=]*)"', text):
    if marker in base64.b64decode(match.group(1) + b"=" * (-len(match.group(1)) % 4)):
        sys.exit(0)
sys.exit(1)
EOF
}

# opened_outside TRACE: prints each path the traced run opened outside the project and out/
# (a path in the test's tree) or that is /dev/zero or /etc/passwd. ($out is taken by run.)
opened_outside() {
  python3 - "$1" "$work" "$demo" "$outdir" <<'EOF'
import os, re, sys
trace, work, demo, out = sys.argv[1:]
pattern = re.compile(r'\bopen(?:at)?\((?:AT_FDCWD, )?"((?:[^"\\]|\\.)*)"')
for line in open(trace, errors="replace"):
    m = pattern.search(line)
    if not m:
        continue
    path = os.path.normpath(os.path.join(demo, m.group(1)))
    inside = any(path == root or path.startswith(root + "/") for root in (demo, out))
    if path in ("/dev/zero", "/etc/passwd") or (path.startswith(work + "/") and not inside):
        print(path)
EOF
}

# The positive control: a texture inside the project is embedded, so the checks below can see one.
assert_exit 0 "$BULGE" bake "$demo/wire/inside.gltf" -o "$outdir/inside.glb"
python3 - "$outdir/inside.glb" <<'EOF' || fail "the inside texture was not embedded by bake"
import base64, json, struct, sys
raw = open(sys.argv[1], "rb").read()
doc = json.loads(raw[20:20 + struct.unpack("<I", raw[12:16])[0]])
uri = doc["images"][0]["uri"]
sys.exit(0 if b"INSIDE-TEXTURE" in base64.b64decode(uri[uri.index(",") + 1:]) else 1)
EOF

cd "$demo"
for name in traversal traversal_encoded linked image_secret image_linked image_zero; do
  scene="$demo/wire/$name.gltf"
  for command in bake deform; do
    output="$outdir/$name.$command.gltf"
    [ "$command" = bake ] && output="$outdir/$name.$command.glb"
    trace="$work/$name.$command.trace"
    # timeout only guards against a run that never ends (the /dev/zero image once did).
    # Under the sanitizer build, LeakSanitizer cannot stop the world of a
    # process strace already traces; leaks are checked by the runs without it.
    run timeout 120 env ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0" \
      strace -f -qq -e trace=open,openat -o "$trace" "$BULGE" "$command" "$scene" -o "$output"
    [ "$status" != 124 ] || fail "$command $name.gltf did not finish"
    [ "$status" = 1 ] || fail "$command $name.gltf exited $status, expected 1; stderr: [$err]"
    assert_contains "$err" "$scene: error: " "$command $name.gltf"
    assert_contains "$err" "is refused" "$command $name.gltf"
    outside_opens=$(opened_outside "$trace")
    assert_eq "$outside_opens" "" "files $command $name.gltf opened outside the project"
    grep -q "arm\|$name" "$trace" || fail "the trace of $command $name.gltf shows no scene file"
    for file in "$output" "$outdir"/*; do
      [ -f "$file" ] || continue
      if leaks "$file"; then fail "$file holds bytes of the outside secret"; fi
    done
    assert_not_contains "$out" "$marker" "$command $name.gltf printed the secret"
    assert_not_contains "$err" "$marker" "$command $name.gltf printed the secret"
  done
done
cd "$work"

# The messages name the rule each scene breaks.
assert_exit 1 "$BULGE" bake "$demo/wire/linked.gltf" -o "$outdir/x.glb"
assert_contains "$err" "buffer 0: uri 'linked.bin' is refused: it resolves (through a symbolic link) to '$outside/secret.bin', outside the scene's folder '$demo/wire' and its project '$demo'"
assert_exit 1 "$BULGE" deform "$demo/wire/image_zero.gltf" -o "$outdir/x.obj"
assert_contains "$err" "image 0: uri 'zero.png' is refused: it resolves (through a symbolic link) to '/dev/zero'"
assert_exit 1 "$BULGE" bake "$demo/wire/traversal_encoded.gltf" -o "$outdir/x.glb"
assert_contains "$err" "buffer 0: uri '..%2F..%2Foutside%2Fsecret.bin' is refused: it leads outside the scene's folder '$demo/wire' and its project '$demo'"

# A buffer file larger than its byteLength is refused before it is read in full.
head -c 1000000 /dev/zero >"$demo/wire/big.bin"
python3 - "$demo/wire" <<'EOF'
import json, sys
j = json.load(open(f"{sys.argv[1]}/inside.gltf"))
j["buffers"][0]["uri"] = "big.bin"
json.dump(j, open(f"{sys.argv[1]}/big.gltf", "w"))
EOF
assert_exit 1 "$BULGE" bake "$demo/wire/big.gltf" -o "$outdir/big.glb"
assert_contains "$err" "buffer 0: uri 'big.bin' is refused: the file is 1000000 bytes, more than the"
echo "hostile_scene: all passed"
