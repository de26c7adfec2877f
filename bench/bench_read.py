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

# Both load into an (N, 3) float position array and an (M, 3) triangle array in
# memory, as meshlight does (plyfile's binary arrays are memory-map views until
# copied, so they are copied).
PLYFILE_LOAD = """
import numpy as np, plyfile, sys
binary = open(sys.argv[1], 'rb').read(64).find(b'binary') >= 0
kw = {'known_list_len': {'face': {'vertex_indices': 3}}} if binary else {}
d = plyfile.PlyData.read(sys.argv[1], **kw)
v = d['vertex'].data
pos = np.stack([v['x'], v['y'], v['z']], axis=1)
f = d['face']['vertex_indices']
tri = np.ascontiguousarray(f) if binary else np.vstack(f)
"""

TRIMESH_LOAD = """
import trimesh, sys
m = trimesh.load(sys.argv[1], process=False)
pos, tri = m.vertices, m.faces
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


def python_runs(code, path, runs):
    """Per run: (load seconds inside the process, whole-process seconds, peak RSS MiB)."""
    timed = (
        "import time\n_t0 = time.perf_counter()\n" + code +
        "\nimport sys\nsys.stderr.write('LOAD %.6f\\n' % (time.perf_counter() - _t0))\n"
    )
    out = []
    for _ in range(runs):
        t = time.perf_counter()
        p = subprocess.Popen([sys.executable, "-c", timed, str(path)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        err = p.stderr.read()
        _, status, usage = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t
        if status != 0:
            raise RuntimeError(err.strip().splitlines()[-1] if err.strip() else f"status {status}")
        load = float([line for line in err.splitlines() if line.startswith("LOAD ")][-1].split()[1])
        out.append((load, wall, usage.ru_maxrss / 1024.0))
    return out


def cell(times):
    return f"{statistics.median(times) * 1000:7.0f} ms (min {min(times) * 1000:.0f})"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--skip-python", action="store_true", help="time meshlight only")
    ap.add_argument("--python-runs", type=int, default=3, help="runs per Python cell (binary inputs)")
    ap.add_argument("--python-ascii-runs", type=int, default=1,
                    help="runs per Python cell on the ascii input (about a minute each)")
    ap.add_argument("--miniply", metavar="PERF",
                    help="miniply's extra/miniply-perf, built from github.com/vilya/miniply "
                         "(g++ -O3 -march=native miniply-perf.cpp miniply.cpp): timed as a whole process, "
                         "round by round with meshlight")
    args = ap.parse_args()
    if not BIN.exists():
        subprocess.run(["cargo", "build", "--release", "--locked"], cwd=ROOT, check=True)
    ensure_inputs()
    rows = []
    for label, name, _ in INPUTS:
        path = DATA / name
        runs, mini = [], []
        for _ in range(args.runs):
            runs.append(run_process([str(BIN), "info", "--json", str(path)]))
            if args.miniply:
                mini.append(run_process([args.miniply, str(path)]))
        rows.append((label, "meshlight info --json", "whole process",
                     cell([w for w, _ in runs]), f"{max(r for _, r in runs):6.0f} MiB"))
        if mini:
            ratio = statistics.median(w for w, _ in runs) / statistics.median(w for w, _ in mini)
            rows.append((label, "miniply-perf", "whole process",
                         cell([w for w, _ in mini]) + f" {ratio:.2f}x", f"{max(r for _, r in mini):6.0f} MiB"))
        if args.skip_python:
            continue
        py_runs = args.python_runs if "ascii" not in name else args.python_ascii_runs
        for tool, code in (("plyfile", PLYFILE_LOAD), ("trimesh", TRIMESH_LOAD)):
            try:
                res = python_runs(code, path, py_runs)
                rows.append((label, tool, "in-process", cell([r[0] for r in res]), ""))
                rows.append((label, tool, "whole process", cell([r[1] for r in res]),
                             f"{max(r[2] for r in res):6.0f} MiB"))
            except RuntimeError as e:
                rows.append((label, tool, "failed", str(e)[:40], ""))
    print(f"{'input':<16} {'reader':<22} {'timing':<14} {'time (median, min)':<24} {'peak RSS':>10}")
    print("-" * 90)
    for r in rows:
        print(f"{r[0]:<16} {r[1]:<22} {r[2]:<14} {r[3]:<24} {r[4]:>10}")
    print(f"\n{os.cpu_count()} cores; hot cache; meshlight {args.runs} runs per cell, "
          f"Python {args.python_runs} (ascii {args.python_ascii_runs})")


if __name__ == "__main__":
    main()
