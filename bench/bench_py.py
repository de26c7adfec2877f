#!/usr/bin/env python3
"""meshlight's Python package against its anchors, in one run; prints two
tables.

1. Read: `meshlight.read` of the 7.2M-triangle binary mesh against plyfile's
   fastest full load (`known_list_len`, arrays copied out), trimesh and
   Open3D (each when installed).
2. Thumbnails: `meshlight.render_files` over 200 bunny-sized files (the
   Stanford bunny, 69,451 triangles, as binary PLY) at 256x256, in files per
   second, against PyVista off-screen and trimesh's `save_image` (each when
   it is installed and runs here; they are timed on fewer files, one
   plotter reused, which favours them). Every round runs every tool once,
   and the table gives the median rate and the median of the rounds' own
   ratios.

    target/py-venv/bin/python bench/bench_py.py [--runs N] [--files 200] [--anchor-files 10]

Inputs: bench/data/big_le.ply, made by ../shared/bench/genmesh.py when it
is missing, and bench/data/thumbs/ (hard links to one binary bunny); both
git-ignored. Numbers compare only within one run.
"""

import argparse
import os
import shutil
import statistics
import tempfile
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
    ap.add_argument("--files", type=int, default=200)
    ap.add_argument("--anchor-files", type=int, default=10)
    ap.add_argument("--skip-read", action="store_true")
    args = ap.parse_args()
    if not args.skip_read:
        read_table(args)
    thumbs_table(args)


def read_table(args):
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
    print(f"{'reader (7.2M triangles)':48} {'best ms':>10} {'median ms':>10} {'x meshlight':>12}")
    for name, b, m in rows:
        print(f"{name:48} {b:10.1f} {m:10.1f} {b / rows[0][1]:12.2f}")
    print()


def thumbs_inputs(n):
    """n names for one binary bunny (hard links: no disk, no cache effects
    between tools)."""
    import meshlight

    bunny = ROOT.parent / "shared" / "corpus" / "stanford" / "bun_zipper.ply"
    d = DATA / "thumbs"
    d.mkdir(parents=True, exist_ok=True)
    first = d / "bunny000.ply"
    if not first.exists():
        meshlight.write(first, meshlight.read(bunny))
    paths = [first]
    for k in range(1, n):
        p = d / f"bunny{k:03d}.ply"
        if not p.exists():
            os.link(first, p)
        paths.append(p)
    return paths


def thumbs_table(args):
    """Each round times every tool once (meshlight's batch, then each
    anchor), so this machine's drift falls on all of them alike; the table
    gives the median rate over the rounds and the median of each round's
    own ratio."""
    import meshlight

    paths = thumbs_inputs(args.files)
    few = paths[: args.anchor_files]
    out = pathlib_tmp()

    def ml():
        recs = meshlight.render_files(paths, out / "ml", size=(256, 256))
        assert all(r["ok"] for r in recs)
        return len(paths)

    tools = [(f"meshlight.render_files ({len(paths)} files, {meshlight.get_num_threads()} threads)", ml)]
    notes = []
    try:
        import pyvista as pv

        pv.OFF_SCREEN = True
        t0 = time.perf_counter()
        pl = pv.Plotter(off_screen=True, window_size=(256, 256))
        pl.add_mesh(pv.read(str(few[0])), smooth_shading=True)
        pl.reset_camera()
        pl.screenshot(str(out / "pv-first.png"))
        first = time.perf_counter() - t0

        def pyvista():
            for k, p in enumerate(few):
                pl.clear()
                pl.add_mesh(pv.read(str(p)), smooth_shading=True)
                pl.reset_camera()
                pl.screenshot(str(out / f"pv{k}.png"))
            return len(few)

        # The rate after the first frame (its context set-up not counted),
        # which favours PyVista.
        tools.append((f"pyvista off-screen ({len(few)} files, after a first of {first:.2f} s)", pyvista))
    except Exception as e:  # not installed, or no off-screen context here
        notes.append(f"pyvista: {type(e).__name__}: {str(e)[:60]}")
    try:
        import trimesh

        def tm():
            for k, p in enumerate(few):
                png = trimesh.load(str(p), process=False).scene().save_image(resolution=(256, 256))
                (out / f"tm{k}.png").write_bytes(png)
            return len(few)

        tm_first = few[:1]
        trimesh.load(str(tm_first[0]), process=False).scene().save_image(resolution=(256, 256))
        tools.append((f"trimesh save_image ({len(few)} files)", tm))
    except Exception as e:
        notes.append(f"trimesh: {type(e).__name__}: {str(e)[:60]}")
    rates = [[] for _ in tools]
    for _ in range(args.runs):
        for k, (_, f) in enumerate(tools):
            t = time.perf_counter()
            n = f()
            rates[k].append(n / (time.perf_counter() - t))
    shutil.rmtree(out, ignore_errors=True)
    print(f"{'thumbnails at 256x256, ' + str(args.runs) + ' rounds':72} {'files/s':>10} {'meshlight x':>12} {'per round':>10}")
    ours = rates[0]
    for (name, _), r in zip(tools, rates):
        per_round = statistics.median(a / b for a, b in zip(ours, r))
        print(f"{name:72} {statistics.median(r):10.1f} {statistics.median(ours) / statistics.median(r):12.1f} {per_round:10.1f}")
    for n in notes:
        print(f"{n:72} {'nan':>10} {'nan':>12}")


def pathlib_tmp():
    return Path(tempfile.mkdtemp(prefix="meshlight-bench-"))


if __name__ == "__main__":
    main()
