"""Sharp edges a new user finds: arrays that must stay read-only, forged
indices, colours that must not wrap, a path where a list belongs, OS errors
of the right class, every render flag as a keyword, scene errors that name
their key, and a panic that must still be an ordinary exception."""

import errno
import os
import pathlib
import re
import subprocess

import numpy as np
import pytest

import meshlight
from test_meshlight import BUNNY, ROOT, cli

CUBE = ROOT / "testdata" / "ply" / "lecture_cube.ply"


def _arrays(mesh):
    yield "positions", mesh.positions
    yield "faces", mesh.faces
    for name in ("normals", "colors", "uvs", "face_colors"):
        a = getattr(mesh, name)
        if a is not None:
            yield name, a
    if mesh.polygons is not None:
        yield "polygons offsets", mesh.polygons[0]
        yield "polygons indices", mesh.polygons[1]
    for name, a in mesh.vertex.items():
        yield f"vertex[{name!r}]", a


def test_arrays_that_share_rust_memory_are_read_only_for_good():
    for path in (BUNNY, CUBE):
        mesh = meshlight.read(path)
        smooth = meshlight.vertex_normals(mesh, crease=30)
        for m in (mesh, smooth):
            for name, a in _arrays(m):
                assert not a.flags.writeable, name
                if a.flags.owndata:
                    continue  # numpy's own copy (a property's rows after a split)
                # Not the array, nor anything it is a view of.
                chain = a
                while isinstance(chain, np.ndarray):
                    with pytest.raises(ValueError):
                        chain.setflags(write=True)
                    chain = chain.base


def test_a_forged_index_is_an_error_not_a_panic(tmp_path):
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    faces = np.array([[0, 1, 2]], np.uint32)
    mesh = meshlight.Mesh.from_arrays(positions, faces)
    # from_arrays keeps the caller's arrays (no copy); the caller then
    # changes its own.
    faces[0, 0] = 2**31
    for call in (
        lambda: meshlight.render_png(mesh, size=(16, 12)),
        lambda: meshlight.render(mesh, size=(16, 12)),
        lambda: meshlight.vertex_normals(mesh),
        lambda: meshlight.write(tmp_path / "out.ply", mesh),
    ):
        with pytest.raises(IndexError, match=r"face row 0 refers to vertex 2147483648, but the mesh has 3 vertices"):
            call()
    assert not (tmp_path / "out.ply").exists()


def test_colours_are_fractions_or_bytes_and_never_wrap():
    p = np.zeros((4, 3), np.float32)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    for dtype in (np.float64, np.float32, np.float16):
        m = meshlight.Mesh.from_arrays(p, f, colors=np.full((4, 3), 0.5, dtype))
        assert (m.colors[:, :3] == 128).all() and (m.colors[:, 3] == 255).all()
    m = meshlight.Mesh.from_arrays(p, f, colors=np.array([[0.0, 1.0, 0.25, 0.5]] * 4))
    assert m.colors[0].tolist() == [0, 255, 64, 128]
    m = meshlight.Mesh.from_arrays(p, f, colors=np.array([[0, 255, 7]] * 4, np.int64))
    assert m.colors[0].tolist() == [0, 255, 7, 255]
    bad = [
        (np.array([[0, 300, 0]] * 4), r"column 1 \(green\) has 300 at row 0: integer colours are 0 to 255"),
        (np.array([[0, 0, -5]] * 4), r"column 2 \(blue\) has -5 at row 0"),
        (np.array([[0.0, 0.0, 0.0, 1.5]] * 4), r"column 3 \(alpha\) has 1.5 at row 0: float colours are fractions"),
        (np.array([[0.0, np.nan, 0.0]] * 4), r"column 1 \(green\) has nan"),
    ]
    for colors, message in bad:
        with pytest.raises(ValueError, match=message):
            meshlight.Mesh.from_arrays(p, f, colors=colors)
    with pytest.raises(TypeError, match="colors must be numbers"):
        meshlight.Mesh.from_arrays(p, f, colors=np.array([["red"] * 3] * 4))


def test_render_files_wants_a_list_not_one_path(tmp_path):
    for one in (str(CUBE), CUBE, str(CUBE).encode()):
        with pytest.raises(TypeError, match=r"takes a list of paths.*pass \["):
            meshlight.render_files(one, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_os_errors_are_the_right_subclass_with_errno_and_filename(tmp_path):
    missing = tmp_path / "missing.ply"
    with pytest.raises(FileNotFoundError) as e:
        meshlight.read(missing)
    assert e.value.errno == errno.ENOENT and e.value.filename == str(missing)
    assert str(e.value).count(str(missing)) == 1, str(e.value)
    with pytest.raises(IsADirectoryError) as e:
        meshlight.read(tmp_path)
    assert e.value.errno == errno.EISDIR and str(e.value).count(str(tmp_path)) == 1
    with pytest.raises(FileNotFoundError):
        meshlight.read_elements(missing)
    # A batch records it, naming the file once.
    recs = meshlight.render_files([missing], tmp_path / "out")
    assert not recs[0]["ok"] and recs[0]["error"].count(str(missing)) == 1, recs[0]["error"]


# A value for every render flag that is a setting of the image; the flags
# that are not (where the output goes, what to read) are listed apart.
FLAG_VALUES = {
    "shading": "flat",
    "specular": "blinn-phong",
    "projection": "orthographic",
    "azimuth": 45.0,
    "elevation": -10.0,
    "background": (0.2, 0.3, 0.4),
    "samples": 2,
    "gamma": 1.8,
    "normals": "flat",
    "weighting": "angle",
    "crease": 20.0,
    "neighbours": 8,
    "points": True,
    "point_size": 3.0,
    "orient": "keep",
    "up": "+z",
    "shadows": True,
    "ground": True,
    "edl": "off",
    "texture": "off",
}
NOT_SETTINGS = {"example", "timings", "output", "scene", "size", "print-scene", "turntable", "strict", "gpu", "help"}


def _render_flags():
    text = subprocess.run([cli(), "render", "--help"], capture_output=True, text=True, check=True).stdout
    return sorted(set(re.findall(r"^\s+(?:-\w, )?--([a-z][a-z-]*)", text, re.M)))


def test_every_render_flag_has_its_keyword_and_gives_the_cli_bytes(tmp_path):
    flags = _render_flags()
    assert "crease" in flags and "neighbours" in flags, flags
    missing = [f for f in flags if f not in NOT_SETTINGS and f.replace("-", "_") not in FLAG_VALUES]
    assert not missing, f"render flags with no keyword test: {missing}"
    mesh = meshlight.read(CUBE)
    for flag in flags:
        kw = flag.replace("-", "_")
        if kw not in FLAG_VALUES:
            continue
        value = FLAG_VALUES[kw]
        png = meshlight.render_png(mesh, size=(32, 24), **{kw: value})
        args = [cli(), "render", str(CUBE), "-o", str(tmp_path / "cli.png"), "--size", "32x24"]
        if value is True:
            args.append(f"--{flag}")
        elif isinstance(value, tuple):
            args += [f"--{flag}", ",".join(str(v) for v in value)]
        else:
            args += [f"--{flag}", str(value)]
        subprocess.run(args, check=True, capture_output=True)
        assert png == (tmp_path / "cli.png").read_bytes(), f"{kw}={value!r} differs from --{flag}"
    with pytest.raises(TypeError, match="unknown keyword"):
        meshlight.render_png(mesh, size=(32, 24), creese=20)


def test_scene_dict_errors_name_the_key_path():
    mesh = meshlight.read(CUBE)
    with pytest.raises(ValueError, match=r"render\.width") as e:
        meshlight.render_png(mesh, {"render": {"width": "wide"}})
    assert "line 1 column" not in str(e.value)
    with pytest.raises(ValueError, match=r"light\[0\]\.position|light\.0\.position"):
        meshlight.render_png(mesh, {"light": [{"type": "point", "position": "up"}]})
    with pytest.raises(ValueError, match=r"^width: "):
        meshlight.render_png(mesh, width="wide")


def test_a_panic_inside_meshlight_is_a_runtime_error():
    with pytest.raises(RuntimeError, match="internal error in meshlight.*boom"):
        meshlight._meshlight._panic_in_pool("boom")
    try:
        meshlight._meshlight._panic_in_pool("again")
    except Exception as e:  # what a user's `except Exception` sees
        assert type(e) is RuntimeError
    # The pool still works afterwards.
    assert meshlight.render_png(meshlight.read(CUBE), size=(8, 6))[:4] == b"\x89PNG"


def test_faces_of_no_corners_render_as_the_file_without_them(tmp_path):
    text = CUBE.read_text()
    odd = tmp_path / "odd.ply"
    odd.write_text(text.replace("element face 6", "element face 9") + "0\n1 3\n2 6 6\n")
    a = meshlight.render_png(meshlight.read(odd), size=(48, 36))
    b = meshlight.render_png(meshlight.read(CUBE), size=(48, 36))
    assert a == b
    recs = meshlight.render_files([odd], tmp_path / "thumbs", size=(48, 36))
    assert recs[0]["ok"], recs[0]["error"]
    assert os.path.getsize(recs[0]["out"]) > 0


def test_keywords_change_the_picture_as_their_meaning_says():
    # Twin of test_every_render_flag_has_its_keyword_and_gives_the_cli_bytes
    # (which compares with the CLI, the same pipeline): keywords checked by
    # what they mean, computed here.
    mesh = meshlight.read(CUBE)
    # size: the array's shape.
    assert meshlight.render(mesh, size=(40, 30)).shape == (30, 40, 4)
    # background: the corner pixel is round(255 c), linear at gamma 1 ...
    img = meshlight.render(mesh, size=(40, 30), background=(1.0, 0.5, 0.0)).astype(int)
    assert img[0, 0, :3].tolist() == [255, 128, 0]
    # One number is grey, as in a scene file.
    img = meshlight.render(mesh, size=(40, 30), background=0.5)
    assert img[0, 0, :3].tolist() == [128, 128, 128]
    # ... and round(255 c^(1/gamma)) at gamma 2.2.
    img = meshlight.render(mesh, size=(40, 30), background=(0.25, 0.5, 0.0), gamma=2.2).astype(int)
    want = [round(255 * 0.25 ** (1 / 2.2)), round(255 * 0.5 ** (1 / 2.2)), 0]
    assert (np.abs(img[0, 0, :3] - want) <= 1).all(), (img[0, 0, :3], want)
    # shading="flat" on the cube with an orthographic view: each visible
    # face is one colour (three, and a few more where the edges' pixels
    # mix two); crease=180 averages the normals at the corners, so Phong
    # shading varies across every face.
    def colours(img):
        covered = img[:, :, :3][(img[:, :, :3] != 0).any(axis=2)]
        return len({tuple(c) for c in covered})

    flat = meshlight.render(mesh, size=(64, 48), shading="flat", projection="orthographic", background=0.0)
    assert colours(flat) <= 3 + 4, colours(flat)
    smooth = meshlight.render(mesh, size=(64, 48), shading="phong", crease=180.0, background=0.0)
    assert colours(smooth) > 50, colours(smooth)
    # azimuth orbits the eye round +y: a full turn gives the same image
    # back, and so does a quarter turn (the cube and the camera-space lights
    # turn alike), where 45 degrees more does not.
    a0 = meshlight.render(mesh, size=(40, 30), azimuth=10.0)
    assert (meshlight.render(mesh, size=(40, 30), azimuth=370.0) == a0).all()
    assert (meshlight.render(mesh, size=(40, 30), azimuth=100.0) == a0).all()
    assert not (meshlight.render(mesh, size=(40, 30), azimuth=55.0) == a0).all()


def test_edl_keyword_shades_a_coloured_cloud_as_the_cli_does(tmp_path):
    # A coloured cloud without normals: eye-dome lighting is on by default
    # ("auto"), and edl=False / "off" and True / "on" are the CLI's words.
    rng = np.random.default_rng(3)
    pos = rng.normal(size=(4000, 3)).astype(np.float32)
    pos /= np.linalg.norm(pos, axis=1, keepdims=True)
    pos[:1500] *= 0.6
    colors = ((pos * 0.5 + 0.5) * 255).astype(np.uint8)
    mesh = meshlight.Mesh.from_arrays(pos, np.zeros((0, 3), np.int64), colors=colors)
    auto = meshlight.render(mesh, size=(120, 90))
    assert np.array_equal(auto, meshlight.render(mesh, size=(120, 90), edl=True))
    assert np.array_equal(auto, meshlight.render(mesh, size=(120, 90), edl="on"))
    off = meshlight.render(mesh, size=(120, 90), edl=False)
    assert np.array_equal(off, meshlight.render(mesh, size=(120, 90), edl="off"))
    # Eye-dome lighting only darkens.
    assert (auto[..., :3] <= off[..., :3]).all()
    assert (auto[..., :3] < off[..., :3]).any(axis=2).sum() > 500
    path = tmp_path / "cloud.ply"
    meshlight.write(path, mesh)
    for word, img in [("on", auto), ("off", off)]:
        out = tmp_path / f"{word}.png"
        subprocess.run([cli(), "render", str(path), "-o", str(out), "--size", "120x90", "--edl", word], check=True, capture_output=True)
        assert (tmp_path / f"{word}.png").read_bytes() == meshlight.render_png(mesh, size=(120, 90), edl=word)
    with pytest.raises(ValueError, match="edl"):
        meshlight.render(mesh, size=(120, 90), edl="sometimes")
