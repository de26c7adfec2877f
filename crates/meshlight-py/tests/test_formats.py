"""Issue 39 from Python: `read` and `render_files` take OBJ, STL and OFF.

Each test writes its files by hand, so the expected arrays come from the
file text, not from the library."""

import struct

import numpy as np
import pytest

import meshlight

# A unit square in the z = 0 plane as two triangles.
SQUARE = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0)]
TRIS = [(0, 1, 2), (0, 2, 3)]


def binary_stl(path, tris, attrs=(0, 0), head=b"solid but binary"):
    with open(path, "wb") as f:
        f.write(head.ljust(80, b" "))
        f.write(struct.pack("<I", len(tris)))
        for t, a in zip(tris, attrs):
            f.write(b"\0" * 12)
            for i in t:
                f.write(struct.pack("<3f", *SQUARE[i]))
            f.write(struct.pack("<H", a))


def test_stl_is_welded_with_viscam_colours(tmp_path):
    p = tmp_path / "sq.stl"
    binary_stl(p, TRIS, attrs=(0x8000 | (31 << 10), 0x8000 | 31))
    m = meshlight.read(p)
    assert m.file_format == "STL"
    np.testing.assert_array_equal(m.positions, np.array(SQUARE, np.float32))
    np.testing.assert_array_equal(m.faces, np.array(TRIS, np.uint32))
    np.testing.assert_array_equal(m.face_colors, [[255, 0, 0, 255], [0, 0, 255, 255]])


def test_obj_with_its_mtl_and_a_quad(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl green\nKd 0 1 0\n")
    obj = tmp_path / "q.obj"
    obj.write_text(
        "mtllib m.mtl\n" + "".join(f"v {x} {y} {z}\n" for x, y, z in SQUARE) + "usemtl green\nf 1 2 3 4\n"
    )
    m = meshlight.read(obj)
    assert m.file_format == "OBJ"
    assert m.polygons is not None
    offsets, indices = m.polygons
    assert list(offsets) == [0, 4] and list(indices) == [0, 1, 2, 3]
    assert m.faces.shape == (2, 3), "the quad is tessellated as render does"
    np.testing.assert_array_equal(m.face_colors, [[0, 255, 0, 255]])
    # Without its MTL the model still loads, with a warning that says why.
    (tmp_path / "m.mtl").unlink()
    m = meshlight.read(obj)
    assert m.face_colors is None
    assert any("m.mtl" in w["message"] for w in m.warnings), m.warnings


def test_off_from_bytes_and_its_errors(tmp_path):
    m = meshlight.read(b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 255 128 0\n")
    assert m.file_format == "OFF"
    np.testing.assert_array_equal(m.face_colors, [[255, 128, 0, 255]])
    assert m.elements["vertex"]["x"].tolist() == [0.0, 1.0, 0.0]
    with pytest.raises(meshlight.FormatError) as e:
        meshlight.read(b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n")
    assert e.value.format == "OFF" and e.value.line == 6
    cut = tmp_path / "cut.stl"
    binary_stl(cut, TRIS)
    cut.write_bytes(cut.read_bytes()[:120])
    with pytest.raises(meshlight.FormatError) as e:
        meshlight.read(cut)
    assert e.value.byte_offset == 84 and "cut.stl" in str(e.value)


def test_render_files_takes_every_format(tmp_path):
    stl = tmp_path / "a.stl"
    binary_stl(stl, TRIS)
    off = tmp_path / "b.off"
    off.write_text("OFF\n4 2 0\n" + "".join(f"{x} {y} {z}\n" for x, y, z in SQUARE) + "3 0 1 2\n3 0 2 3\n")
    recs = meshlight.render_files([stl, off], tmp_path / "out", size=(64, 48))
    assert [r["ok"] for r in recs] == [True, True], recs
    a, b = ((tmp_path / "out" / n).read_bytes() for n in ("a.png", "b.png"))
    # The same square, welded in the same order: the same picture.
    assert a == b
    assert a == meshlight.render_png(meshlight.read(off), size=(64, 48))


def test_gltf_with_a_node_transform(tmp_path):
    import base64
    import json

    buf = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<3H", 0, 1, 2) + b"\0\0"
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"translation": [0, 0, 5], "mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
        "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
        "buffers": [{"byteLength": len(buf), "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}],
    }
    p = tmp_path / "t.gltf"
    p.write_text(json.dumps(doc))
    m = meshlight.read(p)
    assert m.file_format == "glTF"
    # The node moves the triangle to z = 5.
    np.testing.assert_array_equal(m.positions, [[0, 0, 5], [1, 0, 5], [0, 1, 5]])
    doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    p.write_text(json.dumps(doc))
    with pytest.raises(meshlight.FormatError, match="KHR_draco_mesh_compression"):
        meshlight.read(p)


def png_rgb(w, h, rgb):
    """A PNG of w x h RGB texels (rows from the top), by the standard library."""
    import zlib

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    rows = b"".join(b"\0" + bytes(rgb[y * w * 3:(y + 1) * w * 3]) for y in range(h))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def test_textures_are_read_and_drawn(tmp_path):
    # A quad facing +z; its texture: red and green on top, blue and white below.
    (tmp_path / "q.obj").write_text(
        "mtllib q.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl t\nf 1/1 2/2 3/3 4/4\n"
    )
    (tmp_path / "q.mtl").write_text("newmtl t\nKd 1 1 1\nmap_Kd t.png\n")
    (tmp_path / "t.png").write_bytes(png_rgb(2, 2, [255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255]))
    m = meshlight.read(tmp_path / "q.obj")
    assert m.textures == [("t.png", 2, 2)]
    view = dict(size=(96, 96), azimuth=0, elevation=0, projection="orthographic")
    img = meshlight.render(m, **view)
    # Top left red, bottom right white (the texel, lit).
    r, g, b = (int(v) for v in img[36, 36, :3])
    assert r > g + 60 and r > b + 60, (r, g, b)
    r, g, b = (int(v) for v in img[60, 60, :3])
    assert min(r, g, b) > 100 and max(r, g, b) - min(r, g, b) < 40, (r, g, b)
    plain = meshlight.render(m, texture=False, **view)
    assert (plain[36, 36, :3] == plain[60, 60, :3]).all()
    # render_files reads the texture beside the file too.
    recs = meshlight.render_files([tmp_path / "q.obj"], tmp_path / "out", **view)
    assert recs[0]["ok"], recs
    assert (tmp_path / "out" / "q.png").read_bytes() == meshlight.render_png(m, **view)
    # A pickle (how a Dask worker gets the mesh) keeps the texture.
    import pickle

    back = pickle.loads(pickle.dumps(m))
    assert back.textures == m.textures
    assert (meshlight.render(back, **view) == img).all()
    # New normals keep the texture (a flat quad: the same normals, the same image).
    for crease in (None, 30.0):
        n = meshlight.vertex_normals(m, crease=crease)
        assert n.textures == m.textures
        assert (meshlight.render(n, **view) == img).all()
    # Without the image: a warning naming it, and the model drawn plain.
    (tmp_path / "t.png").unlink()
    m = meshlight.read(tmp_path / "q.obj")
    assert m.textures == []
    assert any("t.png" in w["message"] for w in m.warnings), m.warnings
    assert (meshlight.render(m, **view) == plain).all()
