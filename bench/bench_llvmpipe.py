#!/usr/bin/env python3
"""meshlight's CPU render against Mesa's llvmpipe in the same run (issue 37,
item 7): 1920x1080, per-pixel Blinn-Phong under one light, the bunny and
the 871K and 7.2M-triangle tori.

    python3 bench/bench_llvmpipe.py [--runs 5] [--frames 10]

meshlight: `meshlight render --timings json` (release), its render_ms (the
rasterizer alone: vertices, binning, visibility, shading), median of the
runs. llvmpipe: moderngl on an EGL context (Mesa's software rasterizer,
both cores), the mesh uploaded once as indexed triangles with area-weighted
vertex normals, then one draw per frame into a 1920x1080 RGBA8 + depth
framebuffer, cleared each frame, the view meshlight's (`--up y --azimuth 0
--elevation 0`: the bounding sphere framed 45 degrees high from +z), timed from the clear to `finish()`: the
median of `--frames` frames after two to warm up, per run. Rounds
alternate the two, so the machine's drift falls on both. Needs numpy,
plyfile and moderngl (pip); the meshes come from bench/bench_render.py's
inputs (made by ../shared/bench/genmesh.py on first use).
"""
import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
import bench_render  # noqa: E402  (the inputs, and how they are made)

W, H = 1920, 1080

VERT = """
#version 330
uniform mat4 mvp;
uniform mat4 model_view;
in vec3 in_pos;
in vec3 in_normal;
out vec3 v_pos;
out vec3 v_normal;
void main() {
    vec4 p = model_view * vec4(in_pos, 1.0);
    v_pos = p.xyz;
    v_normal = mat3(model_view) * in_normal;
    gl_Position = mvp * vec4(in_pos, 1.0);
}
"""

FRAG = """
#version 330
in vec3 v_pos;
in vec3 v_normal;
out vec4 colour;
void main() {
    vec3 n = normalize(v_normal);
    vec3 l = normalize(vec3(0.45, 0.55, 0.7));
    vec3 v = normalize(-v_pos);
    vec3 h = normalize(l + v);
    float d = max(dot(n, l), 0.0);
    float s = d > 0.0 ? pow(max(dot(n, h), 0.0), 32.0) : 0.0;
    vec3 c = vec3(0.25) * vec3(0.8) + d * vec3(0.8) + s * vec3(0.5);
    colour = vec4(pow(clamp(c, 0.0, 1.0), vec3(1.0 / 2.2)), 1.0);
}
"""


def mesh_arrays(path):
    import plyfile

    d = plyfile.PlyData.read(str(path))
    v = d["vertex"].data
    pos = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float32)
    faces = d["face"].data["vertex_indices"]
    tri = np.stack(faces).astype(np.uint32) if faces.dtype == object else np.asarray(faces, dtype=np.uint32)
    tri = tri.reshape(-1, 3)
    a, b, c = pos[tri[:, 0]], pos[tri[:, 1]], pos[tri[:, 2]]
    fn = np.cross(b - a, c - a)
    n = np.zeros_like(pos)
    for k in range(3):
        for j in range(3):
            n[:, j] += np.bincount(tri[:, k], weights=fn[:, j], minlength=len(pos)).astype(np.float32)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-20)
    return pos, n.astype(np.float32), tri


def perspective(fovy, aspect, near, far):
    f = 1.0 / np.tan(np.radians(fovy) / 2)
    return np.array([[f / aspect, 0, 0, 0], [0, f, 0, 0],
                     [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
                     [0, 0, -1, 0]], dtype=np.float32)


class Llvmpipe:
    """One mesh in an EGL context, drawn a frame at a time."""

    def __init__(self, ctx, path):
        pos, nrm, tri = mesh_arrays(path)
        centre = (pos.min(0) + pos.max(0)) / 2
        radius = float(np.linalg.norm(pos - centre, axis=1).max())
        self.ctx = ctx
        self.prog = ctx.program(vertex_shader=VERT, fragment_shader=FRAG)
        vbo = ctx.buffer(np.hstack([pos, nrm]).astype(np.float32).tobytes())
        ibo = ctx.buffer(tri.astype(np.uint32).tobytes())
        self.vao = ctx.vertex_array(self.prog, [(vbo, "3f 3f", "in_pos", "in_normal")], ibo)
        # The bounding sphere framed as meshlight frames it (45 degrees
        # high, seen from +z: `--up y --azimuth 0 --elevation 0`).
        dist = radius / np.sin(np.radians(22.5))
        view = np.eye(4, dtype=np.float32)
        view[:3, 3] = -centre - np.array([0, 0, dist], dtype=np.float32)
        proj = perspective(45, W / H, dist - radius * 1.01, dist + radius * 1.01)
        self.prog["mvp"].write((proj @ view).T.copy().tobytes())
        self.prog["model_view"].write(view.T.copy().tobytes())
        self.fbo = ctx.framebuffer(ctx.renderbuffer((W, H)), ctx.depth_renderbuffer((W, H)))

    def frame_ms(self):
        t = time.perf_counter()
        self.fbo.use()
        self.ctx.enable(self.ctx.DEPTH_TEST)
        self.fbo.clear(0.1, 0.1, 0.12, 1.0)
        self.vao.render()
        self.ctx.finish()
        return (time.perf_counter() - t) * 1000

    def median_ms(self, frames):
        for _ in range(2):
            self.frame_ms()
        return statistics.median(self.frame_ms() for _ in range(frames))


def meshlight_ms(path, out):
    p = subprocess.run(
        [str(bench_render.BIN), "render", str(path), "-o", str(out), "--size", f"{W}x{H}",
         "--shading", "phong", "--specular", "blinn-phong", "--up", "y", "--azimuth", "0",
         "--elevation", "0", "--timings", "json"],
        capture_output=True, text=True, check=True)
    return json.loads(p.stderr.strip().splitlines()[-1])["render_ms"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--frames", type=int, default=10)
    args = ap.parse_args()
    import moderngl

    subprocess.run(["cargo", "build", "--quiet", "--release", "--locked", "-p", "meshlight-cli"],
                   cwd=ROOT, check=True)
    ctx = moderngl.create_standalone_context(backend="egl")
    renderer = ctx.info["GL_RENDERER"]
    if "llvmpipe" not in renderer:
        sys.exit(f"not llvmpipe: {renderer}")
    out = bench_render.DATA / "bench_llvmpipe.png"
    rows = []
    for name, (path, gen) in bench_render.INPUTS.items():
        path = bench_render.ensure(path, gen)
        gl = Llvmpipe(ctx, path)
        ours, theirs = [], []
        for _ in range(args.runs):
            ours.append(meshlight_ms(path, out))
            theirs.append(gl.median_ms(args.frames))
        rows.append((name, statistics.median(ours), statistics.median(theirs), ours, theirs))
        gl.vao.release()
    print(f"llvmpipe: {renderer}")
    print("| mesh | meshlight render_ms | llvmpipe frame ms | ratio | goal |")
    print("|---|---|---|---|---|")
    for name, a, b, ours, theirs in rows:
        print(f"| {name} | {a:.0f} ({min(ours):.0f}-{max(ours):.0f}) | {b:.0f} ({min(theirs):.0f}-{max(theirs):.0f}) | {a / b:.2f}x | 0.5x |")


if __name__ == "__main__":
    main()
