#!/usr/bin/env bash
# The layers of docs/house-style.md ("Layers") look only down: the format and the deformer math
# include nothing of files, glTF, HTTP or pictures, and no library header
# includes the CLI. This test fails on the first include that looks up.
set -euo pipefail
root="$1"
cd "$root"

# Layer 1: format and math. Layer 2: files, projects, scenes, server, pictures.
lower=(diagnostic catalogue format catalogue_json rig profile deformer thread_pool embedded)
forbidden_for_lower='bulgekit/(file_io|project|scene|references|character|demo|server|plot|render|editing|merge)\.h|tiny_gltf|httplib|cairo|<fstream>|<filesystem>'

status=0
for name in "${lower[@]}"; do
  for file in "include/bulgekit/$name.h" "src/$name.cpp"; do
    [ -f "$file" ] || continue
    if grep -nE "#include.*($forbidden_for_lower)" "$file"; then
      echo "layering: $file is in the format/math layer but includes a higher layer (above)"
      status=1
    fi
  done
done
# No library code includes the CLI.
if grep -rnE '#include "(command|project_options|scene_options|progress)\.h"' include src; then
  echo "layering: library code includes a CLI header (above)"
  status=1
fi
# No third-party type in a public header: they are the library's own business.
if grep -nE '#include .*(tiny_gltf|httplib|cairo|nlohmann|Eigen|fmt/)' include/bulgekit/*.h; then
  echo "layering: a public header includes a third-party library (above)"
  status=1
fi
[ $status -eq 0 ] && echo "layering: ok"
exit $status
