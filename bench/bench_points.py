#!/usr/bin/env python3
"""Point-cloud benchmark: `meshlight render` of coloured clouds at 1920x1080,
beside the 7.2M-triangle mesh in the same run, and normal estimation.

    python3 bench/bench_points.py [--runs 3]

Inputs (git-ignored bench/data/, written by ../shared/bench/genmesh.py when
missing): cloud10m.ply (10M points, colours), cloud1m.ply (1M, colours),
cloud1m_n.ply (1M, exact normals and colours) and big_le.ply (the 7.2M
torus of bench_render.py). The table gives medians of render_ms, of the
whole process and of the estimation stages, and the largest peak RSS;
the targets are the point-cloud issue's.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_render import BIN, DATA, ROOT, ensure  # noqa: E402

INPUTS = {
    "cloud10m": (DATA / "cloud10m.ply", ["cloud", "--points", "10M", "--colors"]),
    "cloud1m": (DATA / "cloud1m.ply", ["cloud", "--points", "1M", "--colors"]),
    "cloud1m_n": (DATA / "cloud1m_n.ply", ["cloud", "--points", "1M", "--normals", "--colors"]),
    "mesh7m": (DATA / "big_le.ply", ["torus", "--triangles", "7.2M"]),
}


def run(args):
    """One whole process: (wall ms, timings, peak RSS MiB)."""
    t = time.perf_counter()
    p = subprocess.Popen([str(BIN), "--timings=json", *args],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    err = p.stderr.read()
    _, status, usage = os.wait4(p.pid, 0)
    wall = (time.perf_counter() - t) * 1000
    if status != 0:
        sys.exit(f"meshlight {' '.join(args)} failed:\n{err}")
    return wall, json.loads(err.strip().splitlines()[-1]), usage.ru_maxrss / 1024


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    subprocess.run(["cargo", "build", "--quiet", "--release", "--locked", "-p", "meshlight-cli"],
                   cwd=ROOT, check=True)
    paths = {k: ensure(p, g) for k, (p, g) in INPUTS.items()}
    out = DATA / "bench_points.png"
    ply = DATA / "bench_points.ply"
    jobs = [
        ("10M points, render 1920x1080", ["render", str(paths["cloud10m"]), "-o", str(out), "--size", "1920x1080"], "render_ms <= 150"),
        ("1M points, render 1920x1080", ["render", str(paths["cloud1m"]), "-o", str(out), "--size", "1920x1080"], "whole <= 200 ms"),
        ("7.2M triangles, render 1920x1080", ["render", str(paths["mesh7m"]), "-o", str(out), "--size", "1920x1080"], "(reference)"),
        ("1M points, estimate normals (convert)", ["convert", str(paths["cloud1m_n"]), str(ply), "--normals", "estimate"], "knn+pca+orient <= 1000 ms"),
    ]
    print("| job | render_ms | normals knn / pca / orient ms | whole process ms | peak RSS MiB | target |")
    print("|---|---|---|---|---|---|")
    for name, cmd, target in jobs:
        rs = [run(cmd) for _ in range(args.runs)]
        med = lambda k: statistics.median(r[1].get(k, 0.0) for r in rs)
        est = f"{med('normals_knn_ms'):.0f} / {med('normals_pca_ms'):.0f} / {med('normals_orient_ms'):.0f}" \
            if "estimate" in cmd else ""
        render = f"{med('render_ms'):.0f}" if cmd[0] == "render" else ""
        wall = statistics.median(r[0] for r in rs)
        print(f"| {name} | {render} | {est} | {wall:.0f} | {max(r[2] for r in rs):.0f} | {target} |")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
