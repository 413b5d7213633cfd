#!/usr/bin/env bash
# Regenerates the two imported scenes of the suite from the Debian package assimp-testmodels
# (docs/import.md): scenes/imported-cube-usemtl.json, scenes/imported-teapots.json and their
# meshes in scenes/meshes/. Usage: scenes/import_scenes.sh [SHADEVAL] (default build/shadeval).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
SHADEVAL=${1:-$ROOT/build/shadeval}
MODELS=/usr/share/assimp/models
LICENCE="Licence: BSD-3-clause, Copyright 2006-2022 ASSIMP Development Team, as \
/usr/share/doc/assimp-testmodels/copyright states for the package's files (the model file \
carries no other notice)."

import() {  # MODEL SCENE DESCRIPTION [import options...]
    local model=$1 scene=$2 text=$3
    shift 3
    "$SHADEVAL" import "$MODELS/$model" -o "$ROOT/scenes/$scene.json" "$@"
    python3 - "$ROOT/scenes/$scene.json" "$text" <<'PY'
import json, sys
path, text = sys.argv[1], sys.argv[2]
with open(path) as f:
    scene = json.load(f)
scene["description"] = text + " " + scene["description"]
with open(path, "w") as f:
    json.dump(scene, f, indent=2)
    f.write("\n")
PY
}

import OBJ/cube_usemtl.obj imported-cube-usemtl \
    "Imported OBJ + MTL (shadeval import, --camera auto, --lights default): a cube whose \
faces use three MTL materials (Ks 0.05 with Ns 200, Ks 0.375 with Ns 16, and the default for \
an undefined usemtl), Blinn highlights from Ks/Ns, ka from Ka. Provenance: OBJ/cube_usemtl.obj \
and OBJ/cube_usemtl.mtl of the Debian package assimp-testmodels 5.2.5 (assimp's test/models). \
$LICENCE" --size 160x120 --spp 4
import Collada/teapot_instancenodes.DAE imported-teapots \
    "Imported COLLADA (shadeval import, --camera auto, --lights default): two instances of \
one teapot mesh (instance_node, 1024 triangles each, placed by their node transforms) with a \
<phong> effect (diffuse 0.109804 0.109804 0.694118, specular 1 1 1, shininess 10), smooth \
normals from the file; Phong highlights on curved surfaces. Provenance: \
Collada/teapot_instancenodes.DAE (author Yannick, 3dsMax 9 ColladaMax) of the Debian package \
assimp-testmodels 5.2.5 (assimp's test/models). $LICENCE" --size 240x160 --spp 4
