#!/usr/bin/env python3
"""Read benchmark: meshlight against plyfile and trimesh, on the classic scan sizes.

    python3 bench/bench_read.py            # generates the inputs on first use
    python3 bench/bench_read.py --runs 10  # more runs per cell

Inputs are made by ../shared/bench/genmesh.py into bench/data/ (git-ignored):
the 7.2M-triangle torus as binary_little_endian and as ascii, and the 871K one.

meshlight is timed over the whole process of `meshlight info --json FILE`
(read, parse, mesh view, summary, JSON), hot cache. plyfile and trimesh are
timed in-process (load only) and over a whole `python -c` process. Each cell is
the median of the runs, with the minimum beside it; peak RSS is the largest
ru_maxrss of the runs. Needs numpy, plyfile and trimesh (pip install plyfile trimesh).
"""
import argparse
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

INPUTS = [
    ("7.2M binary LE", "big_le.ply", ["torus", "--triangles", "7.2M"]),
    ("7.2M ascii", "big_ascii.ply", ["torus", "--triangles", "7.2M", "--format", "ascii"]),
    ("871K binary LE", "mid_le.ply", ["torus", "--triangles", "871K"]),
]

PLYFILE_LOAD = """
import plyfile, sys
binary = open(sys.argv[1], 'rb').read(64).find(b'binary') >= 0
kw = {'known_list_len': {'face': {'vertex_indices': 3}}} if binary else {}
d = plyfile.PlyData.read(sys.argv[1], **kw)
v = d['vertex']; f = d['face']
n = len(v.data), len(f.data)
"""

TRIMESH_LOAD = """
import trimesh, sys
m = trimesh.load(sys.argv[1], process=False)
n = len(m.vertices), len(m.faces)
"""


def ensure_inputs():
    DATA.mkdir(parents=True, exist_ok=True)
    for _, name, args in INPUTS:
        path = DATA / name
        if not path.exists():
            print(f"generating {path} ...", file=sys.stderr)
            subprocess.run([sys.executable, str(GENMESH), *args, "--out", str(path)], check=True)


def run_process(cmd):
    """Wall seconds and peak RSS (MiB) of one child process."""
    t = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t
    if status != 0:
        raise RuntimeError(f"{cmd} failed with status {status}")
    return wall, usage.ru_maxrss / 1024.0


def in_process(code, path, runs):
    """Median and min seconds of the load itself, inside one Python process per run."""
    timer = (
        "import time, sys\nt = time.perf_counter()\n" + code +
        "\nprint(time.perf_counter() - t)\n"
    )
    times = []
    for _ in range(runs):
        out = subprocess.run([sys.executable, "-c", timer, str(path)], check=True,
                             capture_output=True, text=True).stdout
        times.append(float(out.strip().splitlines()[-1]))
    return times


def cell(times):
    return f"{statistics.median(times) * 1000:7.0f} ms (min {min(times) * 1000:.0f})"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--skip-python", action="store_true", help="time meshlight only")
    args = ap.parse_args()
    if not BIN.exists():
        subprocess.run(["cargo", "build", "--release", "--locked"], cwd=ROOT, check=True)
    ensure_inputs()
    rows = []
    for label, name, _ in INPUTS:
        path = DATA / name
        runs = [run_process([str(BIN), "info", "--json", str(path)]) for _ in range(args.runs)]
        rows.append((label, "meshlight info --json", "whole process",
                     cell([w for w, _ in runs]), f"{max(r for _, r in runs):6.0f} MiB"))
        if args.skip_python:
            continue
        for tool, code in (("plyfile", PLYFILE_LOAD), ("trimesh", TRIMESH_LOAD)):
            try:
                rows.append((label, tool, "in-process", cell(in_process(code, path, args.runs)), ""))
                procs = [run_process([sys.executable, "-c", code, str(path)]) for _ in range(args.runs)]
                rows.append((label, tool, "whole process", cell([w for w, _ in procs]),
                             f"{max(r for _, r in procs):6.0f} MiB"))
            except (RuntimeError, subprocess.CalledProcessError) as e:
                rows.append((label, tool, "failed", str(e)[:40], ""))
    print(f"{'input':<16} {'reader':<22} {'timing':<14} {'time (median, min)':<24} {'peak RSS':>10}")
    print("-" * 90)
    for r in rows:
        print(f"{r[0]:<16} {r[1]:<22} {r[2]:<14} {r[3]:<24} {r[4]:>10}")
    print(f"\n{os.cpu_count()} cores; hot cache; {args.runs} runs per cell")


if __name__ == "__main__":
    main()
