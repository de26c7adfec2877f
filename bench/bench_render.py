#!/usr/bin/env python3
"""Render benchmark: `meshlight render` at 1920x1080 with per-pixel Blinn-Phong.

    python3 bench/bench_render.py [--runs 5] [--bin OTHER_MESHLIGHT ...]

With --bin, the named binaries are timed too (a build from another commit,
to compare before and after a change in one run): their runs alternate with
this checkout's, so the machine's drift falls on all of them alike.

Inputs: the Stanford bunny from ../shared/corpus (69K triangles) and the 871K
and 7.2M-triangle tori that ../shared/bench/genmesh.py writes into the
git-ignored bench/data/. Each run is a whole `meshlight render` process
(load, normals, render, PNG) with `--timings json`; the table gives the
medians of render_ms (the rasterizer alone: vertices, binning, visibility,
shading) and of the whole process, and the largest peak RSS of the runs. The
anchor columns are the numbers the render issue measured on this kind of
machine for other renderers (Mesa llvmpipe through moderngl per frame, f3d 1.3
whole process).

Shadows (issue 17): the 7.2M mesh again under one directional light and
under one point light, each without and with `shadows = true` (scene files
written into bench/data), so each shadowed row stands beside its unshadowed
twin; `shadow_maps` is the time the depth maps took (a directional light's
are drawn beside the vertex, bin and raster stages, so it overlaps them; a
point light's after them). Every row runs once per
round, so the machine's drift falls on all rows alike; a last table gives
what shadows add, as the ratio of the medians and the median of each
round's own ratio.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "bench" / "data"
GENMESH = ROOT.parent / "shared" / "bench" / "genmesh.py"
BIN = ROOT / "target" / "release" / "meshlight"
INPUTS = {
    "bunny (69K)": (ROOT.parent / "shared" / "corpus" / "stanford" / "bun_zipper.ply", None),
    "871K": (DATA / "mid_le.ply", ["torus", "--triangles", "871K"]),
    "7.2M": (DATA / "big_le.ply", ["torus", "--triangles", "7.2M"]),
}
# (llvmpipe render ms, f3d whole-process ms) from the issue.
ANCHORS = {"bunny (69K)": (47, 609), "871K": (137, 954), "7.2M": (692, 3809)}


def ensure(path, args):
    if not path.exists():
        if args is None:
            sys.exit(f"missing {path}")
        DATA.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, str(GENMESH), *args, "--out", str(path)], check=True)
    return path


LIGHTS = {
    "directional": 'type = "directional"\ndirection = [0.45, -0.55, -0.7]\nspace = "camera"\n',
    "point": 'type = "point"\nposition = [1.5, 2.0, 2.5]\nspace = "camera"\nintensity = 1.0\n',
}


def scene(kind, shadows):
    """A scene file with one light of `kind`, casting or not."""
    path = DATA / f"bench_{kind}_{'shadow' if shadows else 'plain'}.toml"
    path.write_text(f"[[light]]\n{LIGHTS[kind]}ambient = 0.25\nshadows = {str(shadows).lower()}\n")
    return path


def run(path, out, binary=BIN, extra=()):
    """One whole process: (wall ms, timings, peak RSS MiB of that process)."""
    t = time.perf_counter()
    p = subprocess.Popen(
        [str(binary), "render", str(path), "-o", str(out), "--size", "1920x1080",
         "--shading", "phong", "--specular", "blinn-phong", "--timings", "json", *extra],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    err = p.stderr.read()
    _, status, usage = os.wait4(p.pid, 0)
    wall = (time.perf_counter() - t) * 1000
    if status != 0:
        sys.exit(f"meshlight failed on {path}:\n{err}")
    timings = json.loads(err.strip().splitlines()[-1])
    return wall, timings, usage.ru_maxrss / 1024


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--bin", action="append", default=[],
                    help="another meshlight binary to time beside this checkout's (repeatable)")
    args = ap.parse_args()
    binaries = [("this checkout", BIN)] + [(b, Path(b)) for b in args.bin]
    subprocess.run(["cargo", "build", "--quiet", "--release", "--locked", "-p", "meshlight-cli"],
                   cwd=ROOT, check=True)
    out = DATA / "bench_render.png"
    DATA.mkdir(parents=True, exist_ok=True)
    label = "| binary " if args.bin else ""
    print(f"| mesh {label}| render_ms | whole process ms | peak RSS MiB | llvmpipe render ms | f3d whole ms | stages (median ms) |")
    print("|---|" + ("---|" if args.bin else "") + "---|---|---|---|---|---|")
    rows = [(name, path, gen, ()) for name, (path, gen) in INPUTS.items()]
    big, big_gen = INPUTS["7.2M"]
    for kind in LIGHTS:
        for shadows in (False, True):
            label = f"7.2M, one {kind} light" + (", shadows" if shadows else "")
            rows.append((label, big, big_gen, ("--scene", str(scene(kind, shadows)))))
    # Round by round over every row (and binary), so that the machine's
    # drift falls on all of them alike: a shadowed row and its unshadowed
    # twin are compared within the same rounds.
    rows = [(name, ensure(path, gen), extra) for name, path, gen, extra in rows]
    results = {(name, b): [] for name, _, _ in rows for b, _ in binaries}
    for _ in range(args.runs):
        for name, path, extra in rows:
            for b, binary in binaries:
                results[(name, b)].append(run(path, out, binary, extra))
    for name, path, extra in rows:
        for b, _ in binaries:
            rs = results[(name, b)]
            rss = max(r[2] for r in rs)
            med = lambda k: statistics.median(r[1].get(k, 0.0) for r in rs)
            wall = statistics.median(r[0] for r in rs)
            stages = ", ".join(f"{k[:-3]} {med(k):.0f}" for k in
                               ["load_ms", "normals_ms", "render_vertex_ms", "render_bin_ms",
                                "render_raster_ms", "render_shade_ms", "render_shadow_maps_ms",
                                "encode_ms"] if med(k) > 0)
            llvm, f3d = ANCHORS.get(name, ("", ""))
            cell = f"| {b} " if args.bin else ""
            print(f"| {name} {cell}| {med('render_ms'):.0f} | {wall:.0f} | {rss:.0f} | {llvm} | {f3d} | {stages} |")
            sys.stdout.flush()
    # What shadows add (issue 17: at most 1.5x for a directional light, 2x
    # for a point light): the medians' ratio, and the median of the rounds'
    # own ratios (each shadowed run over its round's unshadowed one).
    print()
    print("| shadows, 7.2M | binary | render_ms ratio (medians) | median of per-round ratios | target |")
    print("|---|---|---|---|---|")
    for kind, target in (("directional", 1.5), ("point", 2.0)):
        plain = f"7.2M, one {kind} light"
        for b, _ in binaries:
            p = [r[1]["render_ms"] for r in results[(plain, b)]]
            q = [r[1]["render_ms"] for r in results[(plain + ", shadows", b)]]
            per = statistics.median(y / x for x, y in zip(p, q))
            print(f"| one {kind} light | {b} | {statistics.median(q) / statistics.median(p):.2f} | {per:.2f} | {target} |")


if __name__ == "__main__":
    main()
