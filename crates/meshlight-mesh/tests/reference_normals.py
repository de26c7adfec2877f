#!/usr/bin/env python3
"""Independent reference for weighted vertex normals, in float64 numpy, written
as one "nx ny nz" line per vertex:

- area: the plain sum of triangle cross products (each is twice the area
  times the unit normal);
- angle: unit triangle normals times the corner angle at the vertex
  (atan2 of the edges' cross and dot products);
- uniform: the plain sum of unit triangle normals.

    python3 reference_normals.py IN.ply OUT.txt [area|angle|uniform]

Reads ascii PLY files with float x y z first and a `list uchar int` face element
after the vertices, which is what the Stanford bunny is; it shares no code with meshlight.
"""
import sys

import numpy as np


def read_ascii_ply(path):
    with open(path, "rb") as f:
        lines = f.read().decode("ascii").splitlines()
    counts, props, body = {}, [], 0
    for i, line in enumerate(lines):
        words = line.split()
        if words[:1] == ["element"]:
            counts[words[1]] = int(words[2])
            current = words[1]
        elif words[:1] == ["property"] and current == "vertex":
            props.append(words[-1])
        elif words[:1] == ["end_header"]:
            body = i + 1
            break
    nv, nf = counts["vertex"], counts["face"]
    verts = np.array([l.split()[:3] for l in lines[body:body + nv]], dtype=np.float64)
    faces = [l.split() for l in lines[body + nv:body + nv + nf]]
    tris = np.array([[int(x) for x in f[1:4]] for f in faces if f[0] == "3"], dtype=np.int64)
    return verts, tris


def main():
    verts, tris = read_ascii_ply(sys.argv[1])
    weighting = sys.argv[3] if len(sys.argv) > 3 else "area"
    corners = [verts[tris[:, k]] for k in range(3)]
    a, b, c = corners
    n = np.cross(b - a, c - a)
    acc = np.zeros_like(verts)
    if weighting == "area":
        for k in range(3):
            np.add.at(acc, tris[:, k], n)
    else:
        length = np.linalg.norm(n, axis=1)
        unit = np.zeros_like(n)
        ok = length > 0
        unit[ok] = n[ok] / length[ok][:, None]
        for k in range(3):
            if weighting == "uniform":
                w = np.ones(len(tris))
            elif weighting == "angle":
                here = corners[k]
                e1 = corners[(k + 1) % 3] - here
                e2 = corners[(k + 2) % 3] - here
                w = np.arctan2(np.linalg.norm(np.cross(e1, e2), axis=1), np.einsum("ij,ij->i", e1, e2))
            else:
                raise SystemExit(f"unknown weighting {weighting!r}")
            np.add.at(acc, tris[:, k], unit * w[:, None])
    length = np.linalg.norm(acc, axis=1)
    ok = length > 0
    acc[ok] /= length[ok][:, None]
    np.savetxt(sys.argv[2], acc, fmt="%.9f")


if __name__ == "__main__":
    main()
