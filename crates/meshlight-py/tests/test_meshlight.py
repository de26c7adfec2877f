"""The Python package against plyfile, the CLI and its own promises: arrays
that are the Rust buffers, errors with their place, the same PNG bytes as
`meshlight render`, the GIL released while rendering."""

import gc
import os
import pathlib
import subprocess
import threading
import time

import numpy as np
import pytest

import meshlight

ROOT = pathlib.Path(__file__).resolve().parents[3]
CORPUS = pathlib.Path(os.environ.get("MESHLIGHT_CORPUS", ROOT.parent / "shared" / "corpus"))
BUNNY = CORPUS / "stanford" / "bun_zipper.ply"


def cli():
    """The `meshlight` binary the test command built."""
    exe = os.environ.get("MESHLIGHT_BIN")
    if exe:
        return exe
    for profile in ("debug", "release"):
        p = ROOT / "target" / profile / "meshlight"
        if p.exists():
            return str(p)
    pytest.fail("no meshlight binary: build it (cargo build -p meshlight-cli) or set MESHLIGHT_BIN")


def test_the_corpus_is_there():
    assert (CORPUS / "MANIFEST.tsv").is_file(), f"the PLY corpus is missing at {CORPUS}"


def test_arrays_are_the_rust_buffers_read_only_and_outlive_the_mesh():
    mesh = meshlight.read(BUNNY)
    p, f = mesh.positions, mesh.faces
    assert p.dtype == np.float32 and p.shape == (35947, 3)
    assert f.dtype == np.uint32 and f.shape == (69451, 3)
    # Not copies: numpy does not own them (the Rust buffer does), and every
    # access is the same memory.
    assert not p.flags.owndata and not f.flags.owndata
    assert np.shares_memory(p, mesh.positions)
    assert not p.flags.writeable
    with pytest.raises(ValueError):
        p[0, 0] = 1.0
    want = p.copy()
    del mesh
    gc.collect()
    assert np.array_equal(p, want)
    assert f.max() < 35947


def test_values_match_plyfile_bit_for_bit():
    plyfile = pytest.importorskip("plyfile")
    for name in ["stanford/bun_zipper.ply", "burkardt/cow.ply", "burkardt/airplane.ply"]:
        ref = plyfile.PlyData.read(str(CORPUS / name))
        v = ref["vertex"]
        xyz = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float32)
        mesh = meshlight.read(CORPUS / name)
        assert np.array_equal(mesh.positions.view(np.uint32), xyz.view(np.uint32)), name
        faces = ref["face"].data[ref["face"].data.dtype.names[0]]
        if mesh.polygons is None:
            assert np.array_equal(mesh.faces, np.stack(faces).astype(np.uint32)), name
        else:
            offsets, indices = mesh.polygons
            assert np.array_equal(np.diff(offsets), [len(x) for x in faces]), name
            assert np.array_equal(indices, np.concatenate(faces)), name


def test_bytes_read_like_a_path():
    a = meshlight.read(BUNNY.read_bytes())
    b = meshlight.read(str(BUNNY))
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.faces, b.faces)


def test_a_bad_file_is_a_ply_error_with_its_place():
    bad = CORPUS / "malformed" / "plyodine_ply_ascii_entry_bad_float.ply"
    with pytest.raises(meshlight.PlyError) as e:
        meshlight.read(bad)
    err = e.value
    assert isinstance(err, ValueError)
    assert err.kind == "BadNumber"
    assert err.line == 6
    assert err.element == "vertex"
    assert err.property == "l"
    # The bad value, "z", right after the header.
    data = bad.read_bytes()
    assert err.byte_offset == data.index(b"end_header\r\n") + len(b"end_header\r\n")
    assert data[err.byte_offset : err.byte_offset + 1] == b"z"
    assert "plyodine_ply_ascii_entry_bad_float.ply" in str(err)


def test_every_malformed_corpus_file_raises_and_nothing_crashes():
    # In a subprocess, so that a crash would show as one.
    code = (
        "import meshlight, pathlib, sys\n"
        f"d = pathlib.Path({str(CORPUS / 'malformed')!r})\n"
        "n = 0\n"
        "for f in sorted(d.glob('*.ply')):\n"
        "    try:\n"
        "        meshlight.read(f, strict=True)\n"
        "    except (meshlight.PlyError, OSError):\n"
        "        n += 1\n"
        "print(n)\n"
    )
    r = subprocess.run([os.sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout) >= 70


@pytest.mark.parametrize(
    "name, flags, overrides",
    [
        ("stanford/bun_zipper.ply", ["--size", "160x120"], {"size": (160, 120)}),
        (
            "burkardt/cow.ply",
            ["--size", "160x120", "--shading", "flat", "--azimuth", "-40"],
            {"width": 160, "height": 120, "shading": "flat", "azimuth": -40},
        ),
        (
            "burkardt/airplane.ply",
            ["--size", "96x72", "--up", "+z", "--samples", "2", "--gamma", "2.2"],
            {"size": (96, 72), "up": "+z", "samples": 2, "gamma": 2.2},
        ),
        (
            "stanford/bun_zipper.ply",
            ["--size", "160x120", "--shadows", "--ground", "--shading", "gouraud"],
            {"size": (160, 120), "shadows": True, "ground": True, "shading": "gouraud"},
        ),
    ],
)
def test_render_png_is_the_clis_png_byte_for_byte(tmp_path, name, flags, overrides):
    out = tmp_path / "cli.png"
    subprocess.run([cli(), "render", str(CORPUS / name), *flags, "-o", str(out)], check=True)
    mesh = meshlight.read(CORPUS / name)
    assert meshlight.render_png(mesh, **overrides) == out.read_bytes()
    img = meshlight.render(mesh, **overrides)
    h, w = img.shape[:2]
    assert img.dtype == np.uint8 and img.shape[2] == 4
    assert (w, h) == tuple(overrides.get("size", (overrides.get("width"), overrides.get("height"))))


def test_a_scene_file_and_the_same_dict_render_the_same(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text('[render]\nwidth = 120\nheight = 90\nshading = "gouraud"\n[camera]\nazimuth = 75.0\n')
    mesh = meshlight.read(BUNNY)
    a = meshlight.render(mesh, scene)
    b = meshlight.render(
        mesh, {"render": {"width": 120, "height": 90, "shading": "gouraud"}, "camera": {"azimuth": 75.0}}
    )
    assert np.array_equal(a, b)
    # An override beats the scene.
    c = meshlight.render(mesh, scene, azimuth=0.0)
    assert c.shape == a.shape and not np.array_equal(a, c)
    with pytest.raises(TypeError):
        meshlight.render(mesh, colour="red")
    with pytest.raises(ValueError):
        meshlight.render(mesh, width=0)


def test_from_arrays_converts_and_never_wraps_an_index():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float64)
    m = meshlight.Mesh.from_arrays(pos, np.array([[0, 1, 2]], dtype=np.int64))
    assert m.positions.dtype == np.float32 and m.faces.dtype == np.uint32
    assert np.array_equal(m.positions, pos.astype(np.float32))
    for bad in ([[0, 1, -1]], [[0, 1, 3]]):
        with pytest.raises(IndexError):
            meshlight.Mesh.from_arrays(pos, np.array(bad, dtype=np.int64))
    with pytest.raises(TypeError):
        meshlight.Mesh.from_arrays(pos, np.array([[0.0, 1.0, 2.0]]))
    # A Fortran-ordered array is accepted (numpy makes it contiguous).
    m = meshlight.Mesh.from_arrays(np.asfortranarray(pos), [[0, 1, 2]], colors=[[255, 0, 0]] * 3)
    assert m.colors.shape == (3, 4) and m.colors[0].tolist() == [255, 0, 0, 255]
    img = meshlight.render(m, size=(64, 48))
    assert img.shape == (48, 64, 4)


def test_a_render_releases_the_gil():
    mesh = meshlight.read(BUNNY)
    stamps = []
    done = threading.Event()

    def count():
        while not done.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    time.sleep(0.05)
    # Render until the renders together took a measurable time: how long one
    # takes depends on the machine, so no single render is assumed to be slow.
    windows = []
    while sum(b - a for a, b in windows) < 0.3 and len(windows) < 200:
        start = time.perf_counter()
        meshlight.render(mesh, size=(1600, 1200), samples=2)
        windows.append((start, time.perf_counter()))
    done.set()
    t.join()
    # The other thread ran while the renders did: ticks inside each render's
    # middle 80% (with the GIL held there would be none).
    took = sum(b - a for a, b in windows)
    inside = [
        x
        for x in stamps
        if any(a + 0.1 * (b - a) < x < b - 0.1 * (b - a) for a, b in windows)
    ]
    assert took >= 0.3 and len(inside) > took * 100 / 10, (len(inside), took, len(windows))


def test_a_notebook_shows_the_mesh():
    png = meshlight.read(BUNNY)._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_mesh_pickles_and_renders_the_same():
    import pickle

    for name in ("burkardt/cow.ply", "blender/burkardt_reexport_cube.ply", "draco/cube_quads.ply"):
        mesh = meshlight.read(CORPUS / name)
        back = pickle.loads(pickle.dumps(mesh))
        for attr in ("positions", "faces", "normals", "colors", "uvs", "comments"):
            a, b = getattr(mesh, attr), getattr(back, attr)
            assert (a is None and b is None) or np.array_equal(a, b), (name, attr)
        assert not back.positions.flags.writeable
        if name.endswith("quads.ply"):
            assert mesh.polygons is not None
        if mesh.polygons is None:
            assert back.polygons is None
        else:
            assert all(np.array_equal(x, y) for x, y in zip(mesh.polygons, back.polygons))
        assert meshlight.render_png(back, size=(64, 48)) == meshlight.render_png(mesh, size=(64, 48))


def numpy_area_normals(p, f):
    """The lecture's area weighting: each face adds its cross product to its
    three vertices, then each sum is normalised."""
    p = p.astype(np.float64)
    n = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    acc = np.zeros_like(p)
    for k in range(3):
        np.add.at(acc, f[:, k], n)
    with np.errstate(invalid="ignore"):  # unused vertices: 0 / 0
        return acc / np.linalg.norm(acc, axis=1, keepdims=True)


def test_vertex_normals_match_a_numpy_reference_and_a_crease_splits():
    mesh = meshlight.read(BUNNY)
    used = np.zeros(len(mesh.positions), bool)
    used[mesh.faces.ravel()] = True
    out = meshlight.vertex_normals(mesh)
    assert out.normals.dtype == np.float32 and out.normals.shape == mesh.positions.shape
    want = numpy_area_normals(mesh.positions, mesh.faces.astype(np.int64))
    err = np.abs(out.normals[used] - want[used]).max()
    assert err < 1e-5, err
    # A cube of triangles: a 30 degree crease gives every corner one vertex
    # per side it touches (24), each with its side's axis normal.
    c = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], np.float32)
    quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    tris = [[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads]
    cube = meshlight.Mesh.from_arrays(c, tris)
    smooth = meshlight.vertex_normals(cube)
    assert smooth.positions.shape == (8, 3)
    sharp = meshlight.vertex_normals(cube, crease=30)
    assert sharp.positions.shape == (24, 3)
    assert np.allclose(np.abs(sharp.normals).max(axis=1), 1.0)
    with pytest.raises(ValueError):
        meshlight.vertex_normals(cube, weighting="mass")


def test_read_elements_equals_plyfile_property_by_property():
    plyfile = pytest.importorskip("plyfile")
    names = [
        "stanford/bun_zipper.ply",
        "burkardt/cow.ply",
        "blender/burkardt_reexport_cube.ply",
    ]
    for name in names:
        ref = plyfile.PlyData.read(str(CORPUS / name))
        got = meshlight.read_elements(CORPUS / name)
        assert list(got) == [e.name for e in ref.elements], name
        for e in ref.elements:
            for prop in e.properties:
                want = e.data[prop.name]
                have = got[e.name][prop.name]
                if isinstance(prop, plyfile.PlyListProperty):
                    rows = [np.asarray(r) for r in want]
                    if isinstance(have, tuple):
                        offsets, values = have
                        assert np.array_equal(np.diff(offsets), [len(r) for r in rows])
                        assert np.array_equal(values, np.concatenate(rows)), (name, prop.name)
                    else:
                        assert np.array_equal(have, np.stack(rows)), (name, prop.name)
                else:
                    w = np.ascontiguousarray(want).astype(want.dtype.newbyteorder("="))
                    assert have.dtype == w.dtype, (name, prop.name, have.dtype, w.dtype)
                    # Floats bit for bit.
                    assert np.array_equal(have.view(np.uint8), w.view(np.uint8)), (name, prop.name)


def test_render_files_renders_a_batch_and_records_a_bad_file(tmp_path):
    good = [CORPUS / "stanford/bun_zipper.ply", CORPUS / "burkardt/cow.ply", CORPUS / "draco/cube_quads.ply"]
    bad = CORPUS / "malformed" / "plyodine_ply_ascii_entry_bad_float.ply"
    paths = good[:2] + [bad] + good[2:] + [good[0]]
    records = meshlight.render_files(paths, tmp_path / "out", size=(96, 72))
    assert [r["ok"] for r in records] == [True, True, False, True, True]
    assert "line 6" in records[2]["error"] and records[2]["path"] == str(bad)
    # The same stem twice: the second gets its index.
    assert records[4]["out"].endswith("bun_zipper-4.png")
    for r, p in zip(records, paths):
        if r["ok"]:
            assert r["ms"] > 0
            png = pathlib.Path(r["out"]).read_bytes()
            assert png == meshlight.render_png(meshlight.read(p), size=(96, 72))
    assert not (tmp_path / "out" / "plyodine_ply_ascii_entry_bad_float.png").exists()


def test_render_files_records_a_file_it_cannot_write_and_writes_the_others(tmp_path):
    # The files are written by a thread of their own: a write that fails is
    # that file's record, with the file named, and the batch goes on.
    paths = [CORPUS / "stanford/bun_zipper.ply", CORPUS / "burkardt/cow.ply", CORPUS / "draco/cube_quads.ply"]
    out = tmp_path / "out"
    (out / "cow.png").mkdir(parents=True)
    records = meshlight.render_files(paths, out, size=(64, 48))
    assert [r["ok"] for r in records] == [True, False, True]
    assert "cow.ply" in records[1]["error"] and "directory" in records[1]["error"], records[1]["error"]
    assert all(r["ms"] > 0 for r in records)
    for r, p in zip(records, paths):
        if r["ok"]:
            assert pathlib.Path(r["out"]).read_bytes() == meshlight.render_png(meshlight.read(p), size=(64, 48))
    # Nothing half-written is left beside the outputs.
    assert sorted(q.name for q in out.iterdir()) == ["bun_zipper.png", "cow.png", "cube_quads.png"]


def test_estimate_normals_on_a_sphere_cloud_with_nan_rows():
    # Points on a unit sphere: the exact outward normal is the point itself.
    # At least 98% of the estimates within 10 degrees, sign included; the
    # NaN rows (an organised scan's missing samples) get NaN normals and
    # disturb nothing.
    rng = np.random.default_rng(7)
    p = rng.normal(size=(20000, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    p = p.astype(np.float32)
    p[rng.random(len(p)) < 0.02] = np.nan
    finite = np.isfinite(p).all(axis=1)
    cloud = meshlight.Mesh.from_arrays(p, np.zeros((0, 3), np.uint32))
    est = meshlight.estimate_normals(cloud)
    assert np.shares_memory(est.positions, cloud.positions)
    assert cloud.normals is None  # a new mesh; the input is unchanged
    assert np.isnan(est.normals[~finite]).all() and (~finite).sum() > 300
    cos = (est.normals[finite] * p[finite]).sum(axis=1)
    share = (cos > np.cos(np.radians(10))).mean()
    assert share >= 0.98, share
    # Towards a viewpoint at the centre, every normal faces inwards.
    inward = meshlight.estimate_normals(cloud, viewpoint=(0.0, 0.0, 0.0))
    assert ((inward.normals[finite] * p[finite]).sum(axis=1) < -np.cos(np.radians(10))).mean() >= 0.98
    with pytest.raises(ValueError):
        meshlight.estimate_normals(cloud, neighbours=2)
    with pytest.raises(ValueError):
        meshlight.estimate_normals(cloud, radius=-1.0)


def test_estimate_normals_equals_the_clis(tmp_path):
    # The same normals as `meshlight convert --normals estimate`: the same
    # estimate, the same points, the same order.
    genmesh = ROOT.parent / "shared" / "bench" / "genmesh.py"
    src, out = tmp_path / "cloud.ply", tmp_path / "est.ply"
    subprocess.run(
        [os.sys.executable, str(genmesh), "cloud", "--points", "5000", "--out", str(src)], check=True,
        capture_output=True,
    )
    subprocess.run([cli(), "convert", str(src), str(out), "--normals", "estimate"], check=True,
                   capture_output=True)
    want = meshlight.read(out).normals
    got = meshlight.estimate_normals(meshlight.read(src)).normals
    assert np.array_equal(got, want)


def test_the_stubs_match_the_module():
    # The hand-written _meshlight.pyi (and the typed package) against what
    # the built module really has.
    pytest.importorskip("mypy")
    r = subprocess.run(
        [os.sys.executable, "-m", "mypy.stubtest", "meshlight"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=str(ROOT / "target"),
    )
    assert r.returncode == 0, r.stdout + r.stderr


# A quad and a pentagon as faces, and a strip of two more triangles.
MIXED = (
    "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 2\nproperty list uchar int vertex_indices\n"
    "element tristrips 1\nproperty list int int vertex_indices\nend_header\n"
    "0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n2 1 0\n1.5 1.5 0\n0 2 0.5\n"
    "4 0 1 2 3\n5 1 4 5 6 2\n"
    "4 3 2 7 6\n"
)


def test_polygons_and_strips_render_as_the_cli_renders_them(tmp_path):
    # A quad and a pentagon as faces, and a strip of two more triangles: the
    # strip's triangles follow the polygons, as `render` takes them.
    p = tmp_path / "mixed.ply"
    p.write_text(MIXED)
    mesh = meshlight.read(p)
    offsets, indices = mesh.polygons
    assert np.diff(offsets).tolist() == [4, 5, 3, 3]
    assert indices[9:].tolist() == [3, 2, 7, 7, 2, 6]
    out = tmp_path / "cli.png"
    subprocess.run([cli(), "render", str(p), "--size", "96x72", "-o", str(out)], check=True)
    assert meshlight.render_png(mesh, size=(96, 72)) == out.read_bytes()


# ---- twins by value: each test above that compares with the CLI (which runs
# the same pipeline) has one here that checks a value computed in the test.


def uv_sphere(nu=192, nv=96):
    """A unit sphere of nu x nv quads (as triangles) with its exact normals."""
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    v = np.linspace(0, np.pi, nv + 1)
    uu, vv = np.meshgrid(u, v)
    p = np.stack([np.sin(vv) * np.cos(uu), np.cos(vv), np.sin(vv) * np.sin(uu)], axis=-1).reshape(-1, 3)
    at = lambda i, j: j * nu + (i % nu)  # noqa: E731
    faces = []
    for j in range(nv):
        for i in range(nu):
            a, b, c, d = at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)
            faces += [[a, c, b], [a, d, c]]
    p = p.astype(np.float32)
    return meshlight.Mesh.from_arrays(p, np.array(faces, np.uint32), normals=p)


def test_a_lit_sphere_is_the_lectures_equation_at_every_pixel():
    # Twin of test_render_png_is_the_clis_png_byte_for_byte. Seen
    # orthographically down -z (v = +z everywhere), the unit sphere's point
    # under pixel (x, y) has the normal m = (x, y, sqrt(1 - x^2 - y^2)); one
    # directional light, Phong's specular: I = Ia rho_a + Is rho_d max(0,
    # s.m) + Is rho_sp max(0, r.v)^f, r = 2 (s.m) m - s, written as
    # round(255 I) with gamma 1.
    w = h = 96
    s = np.array([1.0, 2.0, 2.0]) / 3.0  # the source vector
    ia, is_, rho_a, rho_d, rho_sp, f = 0.3, 0.8, 0.25, 0.7, 0.4, 10.0
    scene = {
        "camera": {"projection": "orthographic", "ortho_height": 2.4, "eye": [0, 0, 5], "target": [0, 0, 0],
                   "fit": False},
        "material": {"ambient": rho_a, "diffuse": rho_d, "specular": rho_sp, "shininess": f},
        "render": {"width": w, "height": h, "background": 0.0, "gamma": 1.0, "specular_model": "phong",
                   "shading": "phong", "two_sided": False},
        "light": [{"type": "directional", "direction": (-s).tolist(), "intensity": is_, "ambient": ia}],
    }
    img = meshlight.render(uv_sphere(), scene).astype(int)
    checked = 0
    for y in range(2, h, 4):
        for x in range(2, w, 4):
            px, py = ((x + 0.5) / w - 0.5) * 2.4, (0.5 - (y + 0.5) / h) * 2.4
            if px * px + py * py > 0.9 ** 2:  # away from the silhouette
                continue
            m = np.array([px, py, np.sqrt(1 - px * px - py * py)])
            sm = s @ m
            r = 2 * sm * m - s
            i = ia * rho_a + is_ * rho_d * max(0.0, sm) + is_ * rho_sp * max(0.0, r[2]) ** f
            want = round(255 * min(i, 1.0))
            got = img[y, x, :3]
            assert (abs(got - want) <= 2).all(), f"pixel ({x}, {y}): {got}, not {want}"
            checked += 1
    assert checked > 200
    # And the background outside it.
    assert (img[0, 0, :3] == 0).all()


def test_normals_estimated_on_a_known_plane_are_its_normal():
    # Twin of test_estimate_normals_equals_the_clis: points on the plane
    # x + 2y + 2z = 1 (normal n = (1, 2, 2) / 3), jittered within it: every
    # estimate is +-n, and towards a viewpoint on the +n side, +n.
    rng = np.random.default_rng(3)
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    e1 = np.cross(n, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    a, b = rng.uniform(-1, 1, size=(2, 4000))
    p = (n / 3.0 + a[:, None] * e1 + b[:, None] * e2).astype(np.float32)
    cloud = meshlight.Mesh.from_arrays(p, np.zeros((0, 3), np.uint32))
    est = meshlight.estimate_normals(cloud).normals
    assert (np.abs(est @ n) > 0.9999).all()
    up = meshlight.estimate_normals(cloud, viewpoint=(n * 5).tolist()).normals
    assert (up @ n > 0.9999).all()
    # A radius just under the spacing of a grid finds no neighbours (each
    # point falls back to +-z); just over, the plane's normal again.
    g = np.stack(np.meshgrid(np.arange(20), np.arange(20)), -1).reshape(-1, 2) * 0.5
    grid = np.column_stack([g[:, 0], np.zeros(len(g)), g[:, 1]]).astype(np.float32)
    flat = meshlight.Mesh.from_arrays(grid, np.zeros((0, 3), np.uint32))
    under = meshlight.estimate_normals(flat, radius=0.49).normals
    assert (np.abs(under[:, 2]) == 1).all()
    over = meshlight.estimate_normals(flat, radius=0.51).normals
    assert (np.abs(over[:, 1]) > 0.9999).all()


def test_polygons_and_strips_cover_their_area():
    # Twin of test_polygons_and_strips_render_as_the_cli_renders_them: the
    # same quad (area 1), pentagon (1.25) and strip (two triangles of 0.5
    # each, seen along z), seen orthographically down -z with 100 pixels to
    # a unit: their pixels are 3.25 * 100^2, within the edges' rounding.
    mesh = meshlight.read(MIXED.encode())
    scene = {
        "camera": {"projection": "orthographic", "ortho_height": 3.0, "eye": [1, 1, 5], "target": [1, 1, 0],
                   "fit": False},
        "render": {"width": 300, "height": 300, "background": 0.0},
    }
    img = meshlight.render(mesh, scene)
    covered = int((img[:, :, :3] != 0).any(axis=2).sum())
    assert abs(covered - 32500) < 0.01 * 32500, covered
