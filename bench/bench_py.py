#!/usr/bin/env python3
"""meshlight's Python read against plyfile (and trimesh / Open3D when they
are installed) on the 7.2M-triangle binary mesh, in one run; prints a table.

    target/py-venv/bin/python bench/bench_py.py [--runs N]

Input: bench/data/big_le.ply, made by ../shared/bench/genmesh.py when it is
missing (git-ignored). The anchors run in the same process, so their numbers
are comparable with meshlight's only within one run.
"""

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "bench" / "data"
GENMESH = ROOT.parent / "shared" / "bench" / "genmesh.py"


def ensure():
    path = DATA / "big_le.ply"
    if not path.exists():
        DATA.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, str(GENMESH), "torus", "--triangles", "7.2M", "--out", str(path)], check=True)
    return path


def best(f, runs):
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        f()
        times.append((time.perf_counter() - t) * 1000)
    return min(times), statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    path = ensure()
    rows = []

    import meshlight

    def ml():
        m = meshlight.read(path)
        return m.positions, m.faces

    rows.append(("meshlight.read (positions, faces)", *best(ml, args.runs)))
    try:
        import plyfile

        def pf():
            d = plyfile.PlyData.read(str(path), known_list_len={"face": {"vertex_indices": 3}})
            v = d["vertex"]
            p = np.stack([v["x"], v["y"], v["z"]], axis=1)
            f = np.ascontiguousarray(d["face"]["vertex_indices"])
            return p, f

        rows.append(("plyfile (known_list_len, arrays copied out)", *best(pf, args.runs)))
    except ImportError:
        rows.append(("plyfile", float("nan"), float("nan")))
    for name, load in (("trimesh", "trimesh"), ("open3d", "open3d")):
        try:
            mod = __import__(load)
        except ImportError:
            continue
        if name == "trimesh":
            rows.append(("trimesh.load", *best(lambda: mod.load(str(path), process=False), args.runs)))
        else:
            rows.append(("open3d read_triangle_mesh", *best(lambda: mod.io.read_triangle_mesh(str(path)), args.runs)))
    print(f"{'reader':48} {'best ms':>10} {'median ms':>10}")
    for name, b, m in rows:
        print(f"{name:48} {b:10.1f} {m:10.1f}")


if __name__ == "__main__":
    main()
