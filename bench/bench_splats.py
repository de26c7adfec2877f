#!/usr/bin/env python3
"""Splat scene benchmark (issue 38, item 8), against its anchors in the same run.

    python3 bench/bench_splats.py [--runs 3] [--big 6M] [--no-view]

Inputs (written into the git-ignored bench/data/ by ../shared/bench/genmesh.py):
a 1M-splat SH3 scene (`gaussians --splats 1M --sh 3`, 248 MB), the
7.2M-triangle torus, and a --big scene (6M splats, 1.5 GB). Rows, round by
round so the machine's drift falls on all of them alike:

- load: meshlight's `load_ms` (read, activation) in `render --timings json`,
  against plyfile 1.x's full load of the same file in one process
  (`PlyData.read`, and every vertex column summed, so every byte is read). Goal: at most 0.5x.
- render: `render_ms` of the 1M scene at 1920x1080 on the CPU, against the
  7.2M-triangle mesh's render_ms at that size. Goal: no more.
- peak memory: the 1M render process's peak RSS over the file's size.
  Goal: at most 1.5x.
- the --big scene: `render` at 1920x1080 and `view` (under Xvfb, through
  `--screenshot-after`) finish, with their peak RSS.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "bench" / "data"
GENMESH = ROOT.parent / "shared" / "bench" / "genmesh.py"
BIN = ROOT / "target" / "release" / "meshlight"
PY = ROOT / "target" / "py-venv" / "bin" / "python"


def ensure(path, args):
    if not path.exists():
        DATA.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, str(GENMESH), *args, "--out", str(path)], check=True)
    return path


def run(cmd):
    """(wall ms, stdout, stderr) of one process, which must succeed."""
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"failed: {' '.join(map(str, cmd))}\n{p.stderr}")
    return (time.perf_counter() - t) * 1000, p.stdout, p.stderr


def peak_rss(cmd, env=None):
    """(wall ms, stderr, peak RSS MiB) through wait4, which reports the child's own peak."""
    t = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    err = p.stderr.read()
    p.stdout.read()
    _, status, usage = os.wait4(p.pid, 0)
    wall = (time.perf_counter() - t) * 1000
    if status != 0:
        sys.exit(f"failed ({status}): {' '.join(map(str, cmd))}\n{err}")
    return wall, err, usage.ru_maxrss / 1024


def render(path, out, extra=()):
    wall, err, rss = peak_rss([str(BIN), "render", str(path), "-o", str(out), "--size", "1920x1080",
                               "--timings", "json", *extra])
    return wall, json.loads(err.strip().splitlines()[-1]), rss


PLYFILE = """
import sys, time
import numpy as np
import plyfile
t = time.perf_counter()
# Its default read (a map: mmap=False took 163 s here), every column summed.
d = plyfile.PlyData.read(sys.argv[1])
v = d["vertex"]
s = 0.0
for p in v.properties:
    s += float(np.asarray(v[p.name]).sum())
print((time.perf_counter() - t) * 1000)
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--big", default="6M", help="splats of the big scene (genmesh's --splats)")
    ap.add_argument("--no-view", action="store_true", help="skip `view` of the big scene")
    args = ap.parse_args()
    subprocess.run(["cargo", "build", "--quiet", "--release", "--locked", "-p", "meshlight-cli"],
                   cwd=ROOT, check=True)
    g1m = ensure(DATA / "g1m_sh3.ply", ["gaussians", "--splats", "1M", "--sh", "3"])
    mesh = ensure(DATA / "big_le.ply", ["torus", "--triangles", "7.2M"])
    out = DATA / "bench_splats.png"
    py = str(PY if PY.exists() else sys.executable)
    rows = {"splat load": [], "plyfile load": [], "splat render": [], "mesh render": [], "splat rss": []}
    for _ in range(args.runs):
        _, t, rss = render(g1m, out)
        rows["splat load"].append(t["load_ms"])
        rows["splat render"].append(t["render_ms"])
        rows["splat rss"].append(rss)
        _, t, _ = render(mesh, out, ("--shading", "phong", "--specular", "blinn-phong"))
        rows["mesh render"].append(t["render_ms"])
        _, ms, _ = run([py, "-c", PLYFILE, str(g1m)])
        rows["plyfile load"].append(float(ms.strip()))
    med = {k: statistics.median(v) for k, v in rows.items()}
    size_mib = g1m.stat().st_size / 2**20
    print(f"1M SH3 splats ({size_mib:.0f} MiB), 1920x1080, medians of {args.runs} rounds:")
    print()
    print("| measure | meshlight | anchor | ratio | goal |")
    print("|---|---:|---:|---:|---|")
    print(f"| load ms (meshlight read + activation / plyfile full load) | {med['splat load']:.0f} | "
          f"{med['plyfile load']:.0f} | {med['splat load'] / med['plyfile load']:.2f}x | at most 0.5x |")
    print(f"| CPU render ms (1M SH3 splats / 7.2M-triangle mesh, Phong) | {med['splat render']:.0f} | "
          f"{med['mesh render']:.0f} | {med['splat render'] / med['mesh render']:.2f}x | at most 1x |")
    print(f"| peak RSS MiB of the render process / file MiB | {max(rows['splat rss']):.0f} | "
          f"{size_mib:.0f} | {max(rows['splat rss']) / size_mib:.2f}x | at most 1.5x |")
    sys.stdout.flush()
    big = ensure(DATA / f"g{args.big.lower()}_sh3.ply", ["gaussians", "--splats", args.big, "--sh", "3"])
    big_mib = big.stat().st_size / 2**20
    wall, t, rss = render(big, out)
    print()
    print(f"| {args.big} SH3 splats ({big_mib:.0f} MiB) | whole ms | load ms | render ms | peak RSS MiB | RSS / file |")
    print("|---|---:|---:|---:|---:|---:|")
    print(f"| render 1920x1080 | {wall:.0f} | {t['load_ms']:.0f} | {t['render_ms']:.0f} | {rss:.0f} | {rss / big_mib:.2f}x |")
    if not args.no_view:
        with tempfile.TemporaryDirectory() as tmp:
            xvfb = subprocess.Popen(["Xvfb", "-displayfd", "1", "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                                    stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
            display = ":" + xvfb.stdout.readline().strip()
            env = dict(os.environ, DISPLAY=display, XDG_RUNTIME_DIR=tmp)
            try:
                wall, err, rss = peak_rss([str(BIN), "view", str(big), "--size", "1280x720", "--no-panel",
                                           "--screenshot-after", "3", str(Path(tmp) / "shot.png"),
                                           "--timings", "json"], env)
            finally:
                xvfb.kill()
            t = json.loads(err.strip().splitlines()[-1])
            print(f"| view 1280x720, 3 frames | {wall:.0f} | {t.get('load_ms', 0):.0f} | "
                  f"{t.get('view_mean_frame_ms', 0):.0f} (mean frame) | {rss:.0f} | {rss / big_mib:.2f}x |")


if __name__ == "__main__":
    main()
