#!/usr/bin/env python3
"""Writes testdata/formats/assimp.tsv: a verdict for each OBJ, STL, OFF and glTF
file of Debian's assimp-testmodels, with the triangle count of an
independent reader (trimesh 4.x/5.x, `process=False`) beside meshlight's.

    python3 scripts/formats-manifest.py target/debug/meshlight > testdata/formats/assimp.tsv

The test `crates/meshlight-formats/tests/assimp_corpus.rs` reads it: a file
marked `load` must load with `triangles` triangles, one marked `refuse` must
be refused with an error naming `reason`. Where trimesh disagrees or
cannot read a file, `reference` says what the count was checked against."""

import json
import subprocess
import sys
from pathlib import Path

import trimesh

ROOT = Path("/usr/share/assimp/models")
binary = sys.argv[1]
files = subprocess.run(["dpkg", "-L", "assimp-testmodels"], capture_output=True, text=True).stdout.split()
files = sorted(f for f in files if f.lower().endswith((".obj", ".stl", ".off", ".gltf", ".glb")))

# Counts checked by hand where trimesh cannot read a file or reads it otherwise.
HAND = {
    "glTF2/glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_05.gltf":
        "2 by hand: a triangle fan of 4 vertices (trimesh reads no fans)",
    "glTF2/glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_12.gltf":
        "2 by hand: an indexed triangle fan of 4 vertices (trimesh reads no fans)",
    "glTF2/IncorrectVertexArrays/Cube.gltf":
        "46 by hand: triangle lists of 36, 35 (11 whole), 36 and 35 corners; the line primitives left out",
}

print("# path\tverdict\ttriangles\treference\treason")
for f in files:
    rel = str(Path(f).relative_to(ROOT))
    try:
        loaded = trimesh.load(f, process=False)
        if isinstance(loaded, trimesh.Scene):
            # Every instance of a geometry in the scene graph counts.
            geoms = [loaded.geometry[loaded.graph[n][1]] for n in loaded.graph.nodes_geometry]
        else:
            geoms = [loaded]
        ref = str(sum(len(g.faces) for g in geoms if hasattr(g, "faces")))
    except Exception as e:  # noqa: BLE001
        ref = f"trimesh fails: {type(e).__name__}"
    ref = HAND.get(rel, ref)
    r = subprocess.run([binary, "info", "--json", f], capture_output=True, text=True)
    if r.returncode == 0:
        tri = json.loads(r.stdout)["mesh"]["triangles"]
        print(f"{rel}\tload\t{tri}\t{ref}\t")
    else:
        reason = r.stderr.strip().removeprefix("error: ").removeprefix(f + ": ").replace("\t", " ")
        # Keep the words, not the numbers that might shift.
        print(f"{rel}\trefuse\t\t{ref}\t{reason}")
