#!/usr/bin/env python3
"""Load benchmark of the other formats (issue 39): meshlight's readers
against trimesh's `load(process=False)` and meshlight's own PLY reader, in
the same run, hot cache.

    python3 bench/bench_formats.py            # makes the inputs on first use
    python3 bench/bench_formats.py --runs 3

Inputs (bench/data/, git-ignored): the 7.2M-triangle torus of
../shared/bench/genmesh.py as binary and ascii PLY, written here as binary
STL and OBJ (numpy), and a 1M-triangle torus as GLB (trimesh). meshlight
is timed in-process by `examples/formats_bench.rs` (read_mesh: the file
mapped, parsed and welded or indexed into the mesh view); trimesh in this
process. Each cell is the median of the runs. Needs numpy and trimesh.
"""
import argparse
import json
import statistics
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "bench" / "data"
GENMESH = ROOT.parent / "shared" / "bench" / "genmesh.py"


def torus(name, triangles, fmt):
    out = DATA / name
    if not out.exists():
        subprocess.run([sys.executable, str(GENMESH), "torus", "--triangles", triangles, "--format", fmt, "--out", str(out)], check=True)
    return out


def arrays(ply):
    import plyfile

    d = plyfile.PlyData.read(str(ply), known_list_len={"face": {"vertex_indices": 3}})
    v = d["vertex"].data
    pos = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float32)
    tri = np.ascontiguousarray(d["face"]["vertex_indices"]).astype(np.uint32)
    return pos, tri


def write_stl(path, pos, tri):
    rec = np.zeros(len(tri), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = pos[tri]
    with open(path, "wb") as f:
        f.write(b"binary STL for bench_formats".ljust(80, b" "))
        f.write(struct.pack("<I", len(tri)))
        f.write(rec.tobytes())


def write_obj(path, pos, tri):
    with open(path, "w") as f:
        np.savetxt(f, pos, fmt="v %.7g %.7g %.7g")
        np.savetxt(f, tri + 1, fmt="f %d %d %d")


def write_glb(path, pos, tri):
    import trimesh

    trimesh.Trimesh(pos, tri, process=False).export(str(path))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    a = ap.parse_args()
    DATA.mkdir(parents=True, exist_ok=True)
    big = torus("big_le.ply", "7.2M", "binary_little_endian")
    big_ascii = torus("big_ascii.ply", "7.2M", "ascii")
    mid = torus("1m_le.ply", "1M", "binary_little_endian")
    stl, obj, glb = DATA / "big.stl", DATA / "big.obj", DATA / "1m.glb"
    if not (stl.exists() and obj.exists()):
        pos, tri = arrays(big)
        write_stl(stl, pos, tri)
        write_obj(obj, pos, tri)
    if not glb.exists():
        pos, tri = arrays(mid)
        write_glb(glb, pos, tri)
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "meshlight-formats", "--example", "formats_bench"], cwd=ROOT, check=True)
    exe = ROOT / "target" / "release" / "examples" / "formats_bench"
    files = [stl, obj, big_ascii, big, glb]
    ours = {}
    for line in subprocess.run([str(exe), "--runs", str(a.runs), *map(str, files)], capture_output=True, text=True, check=True).stdout.splitlines():
        r = json.loads(line)
        ours[r["file"]] = r
    import trimesh

    def trimesh_ms(path):
        times = []
        for _ in range(a.runs):
            t = time.perf_counter()
            m = trimesh.load(str(path), process=False)
            times.append((time.perf_counter() - t) * 1000)
            del m
        return statistics.median(times)

    rows = [
        ("7.2M torus, binary STL", stl, "trimesh", trimesh_ms(stl), "0.3x"),
        ("7.2M torus, OBJ", obj, "meshlight ascii PLY", ours[str(big_ascii)]["median_ms"], "1.5x"),
        ("7.2M torus, ascii PLY", big_ascii, "-", None, ""),
        ("7.2M torus, binary PLY", big, "-", None, ""),
        ("1M torus, GLB", glb, "trimesh", trimesh_ms(glb), "0.3x"),
    ]
    print(f"| input | meshlight ms (median) | anchor | anchor ms | ratio | goal |")
    print("|---|---|---|---|---|---|")
    for name, path, anchor, anchor_ms, goal in rows:
        m = ours[str(path)]["median_ms"]
        ratio = f"{m / anchor_ms:.2f}x" if anchor_ms else ""
        am = f"{anchor_ms:.0f}" if anchor_ms else ""
        print(f"| {name} | {m:.0f} | {anchor} | {am} | {ratio} | {goal} |")


if __name__ == "__main__":
    main()
