#!/usr/bin/env python3
"""Mesh benchmark: meshlight's normals and tessellation against trimesh and Open3D.

    python3 bench/bench_mesh.py [--runs 5]

Inputs (made by ../shared/bench/genmesh.py into bench/data/, git-ignored): the
7.2M-triangle torus and the same surface as 3.6M quads. meshlight is timed
in-process by `cargo run --release -p meshlight-mesh --example mesh_bench`;
trimesh and Open3D are timed in-process around the normal computation only
(median of the runs). trimesh averages unit face normals (not area-weighted);
Open3D's compute_vertex_normals is area-weighted. Open3D is optional
(pip install open3d; it needs libusb-1.0-0 from apt).
"""
import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "bench" / "data"
GENMESH = ROOT.parent / "shared" / "bench" / "genmesh.py"
INPUTS = {
    "tris": ("big_le.ply", ["torus", "--triangles", "7.2M"]),
    "quads": ("big_quads.ply", ["torus", "--triangles", "7.2M", "--quads"]),
}


def ensure(name):
    file, args = INPUTS[name]
    path = DATA / file
    if not path.exists():
        DATA.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, str(GENMESH), *args, "--out", str(path)], check=True)
    return path


def median_ms(f, runs):
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        f()
        times.append((time.perf_counter() - t) * 1000)
    return statistics.median(times)


def meshlight(path, runs):
    out = subprocess.run(
        ["cargo", "run", "--quiet", "--release", "--locked", "-p", "meshlight-mesh", "--example", "mesh_bench",
         "--", str(path), str(runs)],
        cwd=ROOT, check=True, capture_output=True, text=True).stdout
    return {k: float(v) for k, v in (l.split("\t") for l in out.splitlines()[1:]) if k != "threads"}


def trimesh_normals(path, runs):
    try:
        import trimesh
        m = trimesh.load(str(path), process=False)

        def run():
            m._cache.clear()
            return m.vertex_normals

        return median_ms(run, runs)
    except Exception as e:  # trimesh needs scipy for vertex normals
        return f"unavailable ({type(e).__name__})"


def open3d_normals(path, runs):
    try:
        import open3d as o3d
    except Exception as e:  # not installed, or its shared libraries are missing
        return f"unavailable ({type(e).__name__})"
    mesh = o3d.io.read_triangle_mesh(str(path))
    return median_ms(lambda: mesh.compute_vertex_normals(), runs)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    tris, quads = ensure("tris"), ensure("quads")
    ours = meshlight(tris, args.runs)
    ours_quads = meshlight(quads, args.runs)
    rows = [
        ("area-weighted vertex normals, 7.2M triangles", "meshlight", ours["vertex_normals_area"]),
        ("", "Open3D compute_vertex_normals", open3d_normals(tris, args.runs)),
        ("", "trimesh vertex_normals (unit-face average)", trimesh_normals(tris, args.runs)),
        ("angle-weighted vertex normals, 7.2M triangles", "meshlight", ours["vertex_normals_angle"]),
        ("crease 30 degrees (split + normals), 7.2M triangles", "meshlight, from scratch", ours["crease_30"]),
        ("", "meshlight CreaseSetup (once per mesh)", ours["crease_setup"]),
        ("", "meshlight slider: a new angle on the setup", ours["crease_slider_30"]),
        ("", "  + the split mesh copied out (viewer)", ours["slider_mesh_30"]),
        ("tessellation, 3.6M quads -> 7.2M triangles", "meshlight", ours_quads["tessellate"]),
        ("area-weighted vertex normals, 3.6M quads", "meshlight", ours_quads["vertex_normals_area"]),
    ]
    print(f"{'task':<52} {'implementation':<44} {'ms (median)':>12}")
    print("-" * 110)
    for task, who, ms in rows:
        cell = f"{ms:12.1f}" if isinstance(ms, float) else f"{ms:>12}"
        print(f"{task:<52} {who:<44} {cell}")
    print(f"\nin-process, {args.runs} runs per cell, 2 cores; targets: normals <= 60 ms, crease < 250 ms, "
          "quad tessellation < 100 ms")
    print("a slider's recompute is a new angle on a CreaseSetup made once (the viewer does this); "
          "`crease_normals` from scratch is what `convert --crease` runs")


if __name__ == "__main__":
    main()
