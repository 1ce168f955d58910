#!/usr/bin/env bash
# bulge import against assimp itself, on the skinned, animated characters of
# Debian's assimp-testmodels: counts against `assimp info`, the Khronos
# validator, the bind pose against `assimp export -fglb2` of the same file, and
# the skinned pose at three instants of every animation, `bulge deform` on both.
# Then one import is bulged, baked and played in three.js. BULGE, SOURCE_DIR and
# WORK_ROOT come from CTest.
set -uo pipefail
source "$SOURCE_DIR/tests/cli/lib.sh"
fresh_work import_cli
models=/usr/share/assimp/models
compare="$SOURCE_DIR/tests/tools/compare_meshes.py"
validate() {  # validate FILE: no validator errors
  node "$SOURCE_DIR/tests/tools/validate_gltf.mjs" "$1" >"$work/validator" 2>&1 \
    || fail "$1 fails the Khronos validator: $(cat "$work/validator")"
}
json_field() {  # json_field FILE EXPRESSION (python over `j`)
  python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print($2)" "$1"
}

assert_exit 0 "$BULGE" init "$work/p"

# The skinned characters with animations that assimp can also export to glTF.
for model in FBX/huesitos.fbx FBX/animation_with_skeleton.fbx X/BCN_Epileptic.X X/Testwuson.X; do
  in="$models/$model"
  name=$(basename "$model")
  name=${name%.*}
  [ -f "$in" ] || fail "assimp-testmodels lacks $in (scripts/setup.sh installs it)"

  # --list writes nothing and counts what assimp counts (after -tri -jiv).
  before=$(find "$work" -type f | wc -l)
  assert_exit 0 "$BULGE" import --list "$in" --json
  printf '%s\n' "$out" >"$work/$name.list.json"
  assert_eq "$(find "$work" -type f | wc -l)" "$((before + 1))" "--list wrote a file for $name"
  info=$(assimp info "$in" -tri -jiv 2>&1)
  want_vertices=$(sed -n 's/^Vertices: *//p' <<<"$info")
  want_bones=$(sed -n 's/^Bones: *//p' <<<"$info")
  want_animations=$(sed -n 's/^Animations: *//p' <<<"$info")
  assert_eq "$(json_field "$work/$name.list.json" "sum(m['vertices'] for m in j['meshes'])")" \
    "$want_vertices" "$name: vertices against assimp info"
  assert_eq "$(json_field "$work/$name.list.json" "sum(s['bones'] for s in j['skeletons'])")" \
    "$want_bones" "$name: joints with weights against assimp info's bones"
  assert_eq "$(json_field "$work/$name.list.json" "len(j['animations'])")" "$want_animations" \
    "$name: animations against assimp info"
  assert_eq "$(json_field "$work/$name.list.json" "all(s['joints'] >= s['bones'] > 0 for s in j['skeletons'])")" \
    True "$name: every skeleton holds its bones"

  # The import at the source's own scale (1: assimp's export does not convert units).
  assert_exit 0 "$BULGE" import "$in" -o "$work/p/wire/$name.glb" --scale 1
  assert_contains "$out" "wrote $work/p/wire/$name.glb"
  validate "$work/p/wire/$name.glb"
  read -r vertices _ < <(python3 "$compare" counts "$work/p/wire/$name.glb")
  assert_eq "$vertices" "$want_vertices" "$name: vertices written"

  # assimp's own glTF export of the same file. It writes only JOINTS_0, cutting
  # the influences beyond four in bone order; -lbw keeps the four largest,
  # renormalised, which is the import's rule.
  assimp export "$in" "$work/$name.ref.glb" -fglb2 -lbw >/dev/null 2>&1 \
    || fail "assimp export $in failed"
  run python3 "$compare" rest "$work/p/wire/$name.glb" "$work/$name.ref.glb" 1e-4
  [ "$status" = 0 ] || fail "$name: the bind pose differs from assimp's export: $out"

  # The skinned pose at a quarter, half and three quarters of each animation.
  animations=$want_animations
  for ((a = 0; a < animations; a++)); do
    duration=$(json_field "$work/$name.list.json" "j['animations'][$a]['duration']")
    for fraction in 0.25 0.5 0.75; do
      t=$(python3 -c "print($duration * $fraction)")
      assert_exit 0 "$BULGE" deform "$work/p/wire/$name.glb" --animation "$a" --time "$t" \
        -o "$work/mine.obj"
      assert_exit 0 "$BULGE" deform "$work/$name.ref.glb" --project "$work/p" --animation "$a" \
        --time "$t" -o "$work/theirs.obj"
      run python3 "$compare" obj "$work/mine.obj" "$work/theirs.obj" 1e-4
      [ "$status" = 0 ] || fail "$name: animation $a at t = $t differs from assimp's export: $out"
    done
  done
done

# The FBX says 1 unit = 1 cm: by default the import is in metres.
assert_exit 0 "$BULGE" import "$models/FBX/huesitos.fbx" -o "$work/p/wire/huesitos_m.glb"
assert_contains "$out" "0.01 m per unit"
assert_contains "$out" "not imported: 1 camera"
assert_contains "$out" "not imported: 1 light"
validate "$work/p/wire/huesitos_m.glb"
cm=$(python3 "$compare" size "$work/p/wire/huesitos.glb")
m=$(python3 "$compare" size "$work/p/wire/huesitos_m.glb")
python3 -c "import sys; a,b=float(sys.argv[1]),float(sys.argv[2]); sys.exit(0 if abs(b-a*0.01)<=1e-6*a else 1)" \
  "$cm" "$m" || fail "huesitos in metres is $m across, wanted 0.01 x $cm"

# More influences than kept: the warning says how many vertices lost weight.
assert_exit 0 "$BULGE" import "$models/FBX/animation_with_skeleton.fbx" -o "$work/p/wire/aws4.glb"
assert_contains "$err" "vertices had more than 4 joint influences"
assert_exit 0 "$BULGE" import "$models/FBX/animation_with_skeleton.fbx" -o "$work/p/wire/aws8.glb" \
  --max-influences 8
assert_not_contains "$err" "more than 8 joint influences" "eight influences are enough here"
validate "$work/p/wire/aws8.glb"

# COLLADA (assimp's own glTF export crashes on it) and B3D (the shipped one has
# no skin): imported, counted and valid.
assert_exit 0 "$BULGE" import "$models/Collada/box_nested_animation.dae" -o "$work/p/wire/box.glb"
assert_contains "$out" "1 skeleton"
assert_contains "$out" "1 animation"
validate "$work/p/wire/box.glb"
assert_exit 0 "$BULGE" import "$models/B3D/WusonBlitz.b3d" -o "$work/p/wire/wuson_b3d.glb"
read -r vertices _ < <(python3 "$compare" counts "$work/p/wire/wuson_b3d.glb")
assert_eq "$vertices" "$(assimp info "$models/B3D/WusonBlitz.b3d" -tri -jiv | sed -n 's/^Vertices: *//p')" \
  "B3D vertices against assimp info"
validate "$work/p/wire/wuson_b3d.glb"

# Textures are copied beside the scene (its folder made when missing), named
# after its stem, and the validator finds them there.
assert_exit 0 "$BULGE" import "$models/IQM/mrfixit.iqm" -o "$work/new/folder/fixit.glb"
assert_contains "$out" "2 textures"
cmp -s "$work/new/folder/fixit_Body.jpg" "$models/IQM/Body.jpg" || fail "Body.jpg was not copied as it is"
cmp -s "$work/new/folder/fixit_Head.jpg" "$models/IQM/Head.jpg" || fail "Head.jpg was not copied as it is"
validate "$work/new/folder/fixit.glb"
grep -q '"uri":"fixit_Body.jpg"' <(python3 -c "import json,sys,struct; b=open(sys.argv[1],'rb').read(); l=struct.unpack('<I',b[12:16])[0]; print(json.dumps(json.loads(b[20:20+l]),separators=(',',':')))" "$work/new/folder/fixit.glb") \
  || fail "the scene does not reference fixit_Body.jpg beside it"

# Joint names are kept: assign, bake, and play the bake in three.js.
assert_exit 0 "$BULGE" assign "$work/p/wire/huesitos_m.glb" Bone.002 5 --factor 1 --angle 45
assert_exit 0 "$BULGE" bake "$work/p/wire/huesitos_m.glb" -o "$work/huesitos_baked.glb"
assert_contains "$out" "1 morph target"
validate "$work/huesitos_baked.glb"
assert_exit 0 node "$SOURCE_DIR/tests/tools/play_gltf.mjs" "$work/huesitos_baked.glb" 0
assert_contains "$out" "bones=11"
weight=$(sed -n 's/^max_weight=//p' <<<"$out")
python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) > 0.1 else 1)" "$weight" \
  || fail "three.js plays no bulge: $out"

# Bad input: a clear error naming the file, never a crash, nothing written.
printf 'not a model' >"$work/junk.fbx"
assert_exit 1 "$BULGE" import "$work/junk.fbx" -o "$work/junk.glb"
assert_contains "$err" "junk.fbx"
[ -e "$work/junk.glb" ] && fail "a failed import wrote its output"
assert_exit 2 "$BULGE" import "$work/missing.fbx" -o "$work/x.glb"
assert_contains "$err" "missing.fbx"
mkfifo "$work/fifo.fbx"
assert_exit 2 timeout 20 "$BULGE" import "$work/fifo.fbx" -o "$work/x.glb"
assert_contains "$err" "FIFO"
assert_exit 2 "$BULGE" import "$work" -o "$work/x.glb"
assert_contains "$err" "directory"
assert_exit 2 "$BULGE" import "$models/FBX/huesitos.fbx" -o "$work/x.stl"
assert_exit 2 "$BULGE" import "$models/FBX/huesitos.fbx"
assert_exit 1 "$BULGE" import "$models/FBX/huesitos.fbx" -o "$work/x.glb" --scale -2
assert_contains "$err" "scale"
assert_exit 1 "$BULGE" import "$models/FBX/huesitos.fbx" -o "$work/x.glb" --max-influences 5
assert_contains "$err" "influences"
"$BULGE" import --help >"$work/help" 2>&1 || fail "import --help failed"
grep -q "Example" "$work/help" || fail "import --help has no example"
echo "import_cli: all passed"
