#!/usr/bin/env bash
# README command 1: installs what celwater needs, builds it, and renders examples/ocean.json end
# to end into out/ocean (USD stage, EXR maps, VDB height fields, rendered frames, previews).
# Another example: scripts/render-example.sh examples/caustics.json
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
job="${1:-$here/examples/ocean.json}"
bash "$here/scripts/build.sh"
name="$(basename "$job" .json)"
"${BUILD_DIR:-$here/build}/bin/celwater" render "$job" --out "$here/out/$name"
echo "Open $here/out/$name/$name.usda in usdview, Houdini (Solaris: Sublayer LOP) or Blender (File > Import > USD)."
