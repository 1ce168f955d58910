#!/usr/bin/env bash
# The layers of the library (README.md, "Layers") look only down. Every header,
# public (include/bulgekit/) and internal (src/), is in the table below; every
# source file is in the layer of its header of the same name, else in the layer
# of the CMake target that compiles it (the BULGEKIT_*_SOURCES lists of
# CMakeLists.txt). The test fails on a header in no layer, on an include of a
# higher or sibling layer, on a third-party library outside the layer that
# links it, and on a public header that bulgekit/bulgekit.h leaves out.
set -euo pipefail
root="$1"
cd "$root"

# The layer of every header: adding a header is one line here.
declare -A header_layer=(
  [bulgekit.h]=all
  [catalogue.h]=format
  [catalogue_json.h]=format
  [diagnostic.h]=format
  [status.h]=format
  [editing.h]=format
  [embedded.h]=format
  [format.h]=format
  [format_reader.h]=format
  [profile.h]=format
  [rig.h]=format
  [thread_pool.h]=format
  [deformer.h]=deformer
  [deformer_bind.h]=deformer
  [deformer_buffer.h]=deformer
  [deformer_internal.h]=deformer
  [deformer_kernels.h]=deformer
  [deformer_triangles.h]=deformer
  [linear_algebra.h]=format
  [file_io.h]=files
  [posix_file.h]=files
  [project.h]=files
  [project_files.h]=files
  [quoting.h]=files
  [bake_runtime.h]=scene
  [character.h]=scene
  [provenance.h]=scene
  [rebake.h]=scene
  [journal.h]=scene
  [journal_impl.h]=scene
  [naming.h]=format
  [merge.h]=scene
  [references.h]=scene
  [scene.h]=scene
  [scene_impl.h]=scene
  [scene_read.h]=scene
  [scene_uri.h]=scene
  [scene_write.h]=scene
  [demo.h]=pictures
  [picture_common.h]=pictures
  [plot.h]=pictures
  [plot_internal.h]=pictures
  [render.h]=pictures
  [render_internal.h]=pictures
  [scene_render.h]=pictures
  [server.h]=server
  [server_api.h]=server
  [server_catalogue.h]=server
  [server_gate.h]=server
  [server_http.h]=server
  [import.h]=import
  [import_impl.h]=import
)
# The layers each layer may include (itself among them).
declare -A allowed=(
  [format]="format"
  [deformer]="format deformer"
  [files]="format files"
  [scene]="format deformer files scene"
  [pictures]="format deformer files scene pictures"
  [server]="format deformer files scene server"
  [import]="format deformer files scene import"
  [all]="format deformer files scene pictures server import"
)
# The CMake target of each layer (files are compiled into bulgekit::format).
declare -A target_layer=([FORMAT]=files [DEFORMER]=deformer [SCENE]=scene [PICTURES]=pictures
  [SERVER]=server [IMPORT]=import)
# Third-party libraries, each confined to the layers whose targets link it.
declare -A third_party=(
  ['tiny_gltf']="scene import"
  ['httplib']="server"
  ['cairo']="pictures"
  ['assimp']="import"
  ['Eigen/']="deformer"
)

status=0
complain() {
  echo "layering: $*"
  status=1
}

# Every header is in the table.
for file in include/bulgekit/*.h src/*.h; do
  [ -n "${header_layer[$(basename "$file")]:-}" ] || complain "$file is in no layer: add it to header_layer in $0"
done

# The layer of every source file.
declare -A source_target=()
current=""
while IFS= read -r line; do
  if [[ $line =~ ^set\(BULGEKIT_([A-Z]+)_SOURCES ]]; then
    current=${BASH_REMATCH[1]}
  elif [[ $line == ")" ]]; then
    current=""
  elif [ -n "$current" ] && [[ $line =~ ^[[:space:]]+(src/[A-Za-z0-9_]+\.cpp)$ ]]; then
    source_target[${BASH_REMATCH[1]}]=${target_layer[$current]:-}
  fi
done <CMakeLists.txt

layer_of() {
  local file=$1 base
  base=$(basename "$file")
  if [[ $file == *.cpp ]]; then
    local header="${base%.cpp}.h"
    if [ -n "${header_layer[$header]:-}" ]; then
      echo "${header_layer[$header]}"
    else
      echo "${source_target[$file]:-}"
    fi
  else
    echo "${header_layer[$base]:-}"
  fi
}

for file in include/bulgekit/*.h src/*.h src/*.cpp; do
  layer=$(layer_of "$file")
  if [ -z "$layer" ]; then
    [[ $file == *.cpp ]] && complain "$file is in no CMake layer (BULGEKIT_*_SOURCES) and has no header in a layer"
    continue
  fi
  while IFS= read -r included; do
    name=$(basename "$included")
    to=${header_layer[$name]:-}
    [ -n "$to" ] || continue  # the CLI's headers and the standard library are checked below
    if [[ " ${allowed[$layer]} " != *" $to "* ]]; then
      complain "$file ($layer) includes $included ($to), which is not below it"
    fi
  done < <(sed -nE 's/^#include "((bulgekit\/)?[A-Za-z0-9_]+\.h)".*/\1/p' "$file")
  for lib in "${!third_party[@]}"; do
    if grep -qE "#include [<\"]$lib" "$file" && [[ " ${third_party[$lib]} " != *" $layer "* ]]; then
      complain "$file ($layer) includes $lib, which only the layers ${third_party[$lib]} link"
    fi
  done
  if [[ $layer == format || $layer == deformer ]] && grep -nE '#include <(fstream|filesystem)>' "$file"; then
    complain "$file is in the format/math layer but touches files (above)"
  fi
done

# No library code includes the CLI.
if grep -rnE '#include "(command|project_options|scene_options|progress|edit_support)\.h"' include src; then
  complain "library code includes a CLI header (above)"
fi
# No third-party type in a public header: they are the library's own business.
if grep -nE '#include .*(tiny_gltf|httplib|cairo|nlohmann|Eigen|fmt/|assimp)' include/bulgekit/*.h; then
  complain "a public header includes a third-party library (above)"
fi
# The umbrella header includes every public header.
for file in include/bulgekit/*.h; do
  name=$(basename "$file")
  [ "$name" = bulgekit.h ] && continue
  grep -q "#include \"bulgekit/$name\"" include/bulgekit/bulgekit.h ||
    complain "include/bulgekit/bulgekit.h does not include bulgekit/$name"
done
# The README's layer list names every public header.
for file in include/bulgekit/*.h; do
  grep -q "\`$(basename "$file")\`" README.md || complain "README.md's layer list does not name $(basename "$file")"
done
[ $status -eq 0 ] && echo "layering: ok"
exit $status
