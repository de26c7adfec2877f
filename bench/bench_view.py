#!/usr/bin/env python3
"""Viewer benchmark: `meshlight view` frame times under Xvfb.

    python3 bench/bench_view.py [--runs 3] [--panel] [--shading flat|gouraud|phong]

Inputs as in bench_render.py: the Stanford bunny (69K triangles, an open
scan) and the 871K and 7.2M-triangle tori (closed) that ../shared/bench/
genmesh.py writes into the git-ignored bench/data/. Each run opens a window
of the given size on its own Xvfb (started with -displayfd and -noreset),
draws 10 frames of the loaded mesh and exits (`--screenshot-after 10`); the
number is `view_mean_frame_ms` from `--timings json`: the mean of frames 2-10
(the first frame uploads the mesh), present included. The table gives the
best run of each, at 1280x800 and 1920x1080, beside the anchor the viewer
issue measured: Mesa llvmpipe through moderngl, one draw per frame, 1920x1080.
The side panel is hidden unless --panel is given. --shading renders with a
scene file that sets only that mode (the default scene shades per pixel).

Needs Xvfb and a Vulkan driver (Mesa's lavapipe on a machine without a GPU).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_render import BIN, DATA, INPUTS, ensure  # noqa: E402

ANCHORS = {"bunny (69K)": None, "871K": 137, "7.2M": 692}
SIZES = ["1280x800", "1920x1080"]


def xvfb():
    """An Xvfb big enough for the largest window: (process, DISPLAY)."""
    p = subprocess.Popen(
        ["Xvfb", "-displayfd", "1", "-screen", "0", "2000x1200x24", "-nolisten", "tcp", "-noreset"],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    n = p.stdout.readline().strip()
    if not n:
        sys.exit("Xvfb did not start")
    return p, f":{n}"


def frame_ms(path, size, display, panel, shading):
    env = dict(os.environ, DISPLAY=display)
    env.setdefault("XDG_RUNTIME_DIR", tempfile.mkdtemp())
    with tempfile.TemporaryDirectory() as d:
        args = [str(BIN), "--timings", "json", "view", str(path), "--size", size,
                "--screenshot-after", "10", str(Path(d) / "shot.png")]
        if not panel:
            args.append("--no-panel")
        if shading:
            scene = Path(d) / "scene.toml"
            scene.write_text(f'[render]\nshading = "{shading}"\n')
            args += ["--scene", str(scene)]
        r = subprocess.run(args, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"meshlight view failed on {path}:\n{r.stderr}")
    return json.loads(r.stderr.strip().splitlines()[-1])["view_mean_frame_ms"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--panel", action="store_true")
    ap.add_argument("--shading", choices=["flat", "gouraud", "phong"])
    args = ap.parse_args()
    subprocess.run(["cargo", "build", "--quiet", "--release", "--locked", "-p", "meshlight-cli"],
                   cwd=ROOT, check=True)
    DATA.mkdir(parents=True, exist_ok=True)
    server, display = xvfb()
    try:
        print("| mesh | " + " | ".join(f"{s} ms" for s in SIZES)
              + " | llvmpipe via moderngl, 1920x1080 |")
        print("|---|" + "---|" * len(SIZES) + "---|")
        for name, (path, gen) in INPUTS.items():
            path = ensure(path, gen)
            cells = [f"{min(frame_ms(path, s, display, args.panel, args.shading) for _ in range(args.runs)):.0f}"
                     for s in SIZES]
            anchor = ANCHORS[name]
            print(f"| {name} | " + " | ".join(cells) + f" | {anchor if anchor else '-'} |")
    finally:
        server.kill()


if __name__ == "__main__":
    main()
