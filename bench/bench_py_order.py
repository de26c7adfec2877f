#!/usr/bin/env python3
"""`meshlight.read` of the 7.2M-triangle binary mesh in every call order
that made it slow before (issue 37, item 7), against plyfile's full load
in the same run:

1. the first call in a fresh process (one process per run);
2. right after a plyfile load, in the same process;
3. while another mesh read by meshlight is still alive.

    target/py-venv/bin/python bench/bench_py_order.py [--runs 5]

plyfile's full load is `known_list_len` with the arrays copied out, the
fastest way it has (as bench/bench_py.py times it). Each cell is the
median over the runs, and the ratio is meshlight's over plyfile's median.
The goal is at most 0.5x in every order. Input: bench/data/big_le.ply
(made by ../shared/bench/genmesh.py when missing).
"""
import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PATH = ROOT / "bench" / "data" / "big_le.ply"
GENMESH = ROOT.parent / "shared" / "bench" / "genmesh.py"


def meshlight_read():
    import meshlight

    t = time.perf_counter()
    m = meshlight.read(PATH)
    _ = (m.positions, m.faces)
    return (time.perf_counter() - t) * 1000, m


def plyfile_read():
    import numpy as np
    import plyfile

    t = time.perf_counter()
    d = plyfile.PlyData.read(str(PATH), known_list_len={"face": {"vertex_indices": 3}})
    v = d["vertex"].data
    np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float32)
    np.ascontiguousarray(d["face"]["vertex_indices"]).astype(np.uint32)
    return (time.perf_counter() - t) * 1000


def child(order, runs):
    """Runs in a child process; prints the times, one per line."""
    if order == "first":
        print(meshlight_read()[0])
    elif order == "after plyfile":
        for _ in range(runs):
            print("plyfile", plyfile_read())
            ms, m = meshlight_read()
            del m
            print(ms)
    elif order == "another mesh alive":
        _, keep = meshlight_read()
        for _ in range(runs):
            ms, m = meshlight_read()
            del m
            print(ms)
        del keep


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child, args.runs)
        return
    if not PATH.exists():
        subprocess.run([sys.executable, str(GENMESH), "torus", "--triangles", "7.2M", "--out", str(PATH)], check=True)
    times = {}
    plyfile_ms = []
    for _ in range(args.runs):
        for order in ("first", "after plyfile", "another mesh alive"):
            out = subprocess.run([sys.executable, __file__, "--child", order, "--runs", "1"],
                                 capture_output=True, text=True, check=True).stdout.split("\n")
            for line in filter(None, out):
                if line.startswith("plyfile"):
                    plyfile_ms.append(float(line.split()[1]))
                else:
                    times.setdefault(order, []).append(float(line))
    pf = statistics.median(plyfile_ms)
    print(f"plyfile full load: {pf:.0f} ms (median of {len(plyfile_ms)})")
    print("| call order | meshlight.read ms | range | ratio to plyfile | goal |")
    print("|---|---|---|---|---|")
    for order, ms in times.items():
        m = statistics.median(ms)
        print(f"| {order} | {m:.0f} | {min(ms):.0f}-{max(ms):.0f} | {m / pf:.2f}x | 0.5x |")


if __name__ == "__main__":
    main()
