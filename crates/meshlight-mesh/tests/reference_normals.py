#!/usr/bin/env python3
"""Independent reference for area-weighted vertex normals: a plain numpy sum of
triangle cross products (float64), written as one "nx ny nz" line per vertex.

    python3 reference_normals.py IN.ply OUT.txt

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
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    n = np.cross(b - a, c - a)
    acc = np.zeros_like(verts)
    for k in range(3):
        np.add.at(acc, tris[:, k], n)
    length = np.linalg.norm(acc, axis=1)
    ok = length > 0
    acc[ok] /= length[ok][:, None]
    np.savetxt(sys.argv[2], acc, fmt="%.9f")


if __name__ == "__main__":
    main()
