"""read_elements and write against plyfile as the independent reference, in
both directions: all eight types under both of their names, every integer
list count type, ascii and both binary byte orders, floats bit for bit. And
the Mesh's own fields: every vertex property in the file's dtype, the
header, the elements, and writes that are atomic."""

import os
import pathlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import meshlight

plyfile = pytest.importorskip("plyfile")

ROOT = pathlib.Path(__file__).resolve().parents[3]
CORPUS = pathlib.Path(os.environ.get("MESHLIGHT_CORPUS", ROOT.parent / "shared" / "corpus"))
BUNNY = CORPUS / "stanford" / "bun_zipper.ply"

# (classic name, sized name, numpy type)
TYPES = [
    ("char", "int8", np.int8),
    ("uchar", "uint8", np.uint8),
    ("short", "int16", np.int16),
    ("ushort", "uint16", np.uint16),
    ("int", "int32", np.int32),
    ("uint", "uint32", np.uint32),
    ("float", "float32", np.float32),
    ("double", "float64", np.float64),
]
COUNT_TYPES = [t for t in TYPES if np.dtype(t[2]).kind in "iu"]
FORMATS = ["ascii", "binary_little_endian", "binary_big_endian"]


def values(dtype, ascii):
    """Any values of a type; NaN and infinities only in binary (an ascii
    NaN has no payload to compare bit for bit)."""
    dtype = np.dtype(dtype)
    if dtype.kind == "f":
        return hnp.from_dtype(dtype, allow_nan=not ascii, allow_infinity=not ascii, allow_subnormal=True)
    return hnp.from_dtype(dtype)


def ascii_token(v):
    if isinstance(v, (float, np.floating)):
        # The shortest text that reads back to the same value.
        return repr(float(v)) if np.dtype(type(v)) == np.float64 else np.format_float_positional(v, unique=True)
    return str(int(v))


def make_ply(fmt, rows, scalars, lists):
    """A PLY file written by hand, with the header spelling given:
    scalars = [(type name, dtype, values)], lists = [(count name, count
    dtype, item name, item dtype, [row arrays])]."""
    head = ["ply", f"format {fmt} 1.0", f"element thing {rows}"]
    for k, (name, _, _) in enumerate(scalars):
        head.append(f"property {name} s{k}")
    for k, (cname, _, iname, _, _) in enumerate(lists):
        head.append(f"property list {cname} {iname} l{k}")
    head.append("end_header")
    out = ("\n".join(head) + "\n").encode()
    order = ">" if fmt == "binary_big_endian" else "<"
    for r in range(rows):
        if fmt == "ascii":
            tokens = [ascii_token(vals[r]) for _, _, vals in scalars]
            for _, _, _, _, rws in lists:
                tokens.append(str(len(rws[r])))
                tokens += [ascii_token(x) for x in rws[r]]
            out += (" ".join(tokens) + "\n").encode()
        else:
            for _, dt, vals in scalars:
                out += np.asarray(vals[r], dtype=np.dtype(dt).newbyteorder(order)).tobytes()
            for _, cdt, _, idt, rws in lists:
                out += np.asarray(len(rws[r]), dtype=np.dtype(cdt).newbyteorder(order)).tobytes()
                out += np.asarray(rws[r], dtype=np.dtype(idt).newbyteorder(order)).tobytes()
    return out


def native(a):
    a = np.asarray(a)
    return np.ascontiguousarray(a.astype(a.dtype.newbyteorder("=")))


def same_bits(a, b):
    """Equal dtype (byte order aside), shape and bits."""
    a, b = native(a), native(b)
    return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a.view(np.uint8), b.view(np.uint8))


def rows_of(have):
    """meshlight's list as a list of row arrays."""
    if isinstance(have, tuple):
        offsets, vals = have
        return [vals[offsets[i] : offsets[i + 1]] for i in range(len(offsets) - 1)]
    return list(have)


@st.composite
def tables(draw, fmt):
    ascii = fmt == "ascii"
    rows = draw(st.integers(0, 6))
    scalars = []
    for classic, sized, dt in TYPES:
        name = draw(st.sampled_from([classic, sized]))
        scalars.append((name, dt, draw(hnp.arrays(dt, rows, elements=values(dt, ascii)))))
    lists = []
    for classic, sized, cdt in COUNT_TYPES:
        iclassic, isized, idt = draw(st.sampled_from(TYPES))
        lo, hi = 0, min(5, int(np.iinfo(cdt).max))
        rws = [
            draw(hnp.arrays(idt, draw(st.integers(lo, hi)), elements=values(idt, ascii))) for _ in range(rows)
        ]
        lists.append((draw(st.sampled_from([classic, sized])), cdt, draw(st.sampled_from([iclassic, isized])), idt, rws))
    return rows, scalars, lists


@pytest.mark.parametrize("fmt", FORMATS)
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_a_file_reads_as_plyfile_reads_it(tmp_path_factory, fmt, data):
    rows, scalars, lists = data.draw(tables(fmt))
    path = tmp_path_factory.mktemp("r") / "t.ply"
    path.write_bytes(make_ply(fmt, rows, scalars, lists))
    ref = plyfile.PlyData.read(str(path))["thing"]
    got = meshlight.read_elements(path)["thing"]
    for k, (_, dt, vals) in enumerate(scalars):
        have = got[f"s{k}"]
        assert have.dtype == np.dtype(dt)
        assert same_bits(have, ref[f"s{k}"]), (k, have, ref[f"s{k}"])
        assert same_bits(have, vals)
    for k, (_, _, _, idt, rws) in enumerate(lists):
        have = rows_of(got[f"l{k}"])
        assert len(have) == rows == len(ref[f"l{k}"])
        for h, want, r in zip(have, ref[f"l{k}"], rws):
            assert h.dtype == np.dtype(idt)
            assert same_bits(h, want) and same_bits(h, r)


@pytest.mark.parametrize("fmt", FORMATS)
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_what_write_writes_plyfile_reads_back(tmp_path_factory, fmt, data):
    rows, scalars, lists = data.draw(tables(fmt))
    element = {}
    for k, (_, dt, vals) in enumerate(scalars):
        element[f"s{k}"] = vals
    for k, (_, _, _, idt, rws) in enumerate(lists):
        lengths = [len(r) for r in rws]
        offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.uint64)
        flat = np.concatenate(rws) if rws else np.zeros(0, idt)
        element[f"l{k}"] = (offsets, flat.astype(idt))
    path = tmp_path_factory.mktemp("w") / "t.ply"
    meshlight.write(path, {"thing": element}, format=fmt)
    ref = plyfile.PlyData.read(str(path))
    assert ref.text == (fmt == "ascii")
    assert ref.byte_order == {"ascii": "=", "binary_little_endian": "<", "binary_big_endian": ">"}[fmt]
    thing = ref["thing"]
    assert thing.count == rows
    for k, (_, dt, vals) in enumerate(scalars):
        assert same_bits(vals, thing[f"s{k}"]), k
    for k, (_, _, _, idt, rws) in enumerate(lists):
        for want, have in zip(rws, thing[f"l{k}"]):
            assert same_bits(np.asarray(want, idt), np.asarray(have).astype(idt)), k
    # And meshlight reads its own file as it wrote it.
    back = meshlight.read_elements(path)["thing"]
    for k, (_, _, vals) in enumerate(scalars):
        assert same_bits(back[f"s{k}"], vals)


def test_plyfile_written_corpus_mesh_reads_the_same_both_ways(tmp_path):
    # plyfile writes the bunny (every property) in each format; meshlight
    # reads each back equal to the original, and writes each so that
    # plyfile reads it equal.
    ref = plyfile.PlyData.read(str(BUNNY))
    for fmt, (text, order) in {
        "ascii": (True, "="),
        "binary_little_endian": (False, "<"),
        "binary_big_endian": (False, ">"),
    }.items():
        p = tmp_path / f"pf_{fmt}.ply"
        plyfile.PlyData(ref.elements, text=text, byte_order=order).write(str(p))
        got = meshlight.read_elements(p)
        for name in ("x", "y", "z", "confidence", "intensity"):
            assert same_bits(got["vertex"][name], ref["vertex"][name]), (fmt, name)
        faces = got["face"]["vertex_indices"]
        assert np.array_equal(faces, np.stack(ref["face"]["vertex_indices"]))
        q = tmp_path / f"ml_{fmt}.ply"
        meshlight.write(q, got, format=fmt)
        again = plyfile.PlyData.read(str(q))
        for name in ("x", "y", "z", "confidence", "intensity"):
            assert same_bits(again["vertex"][name], ref["vertex"][name]), (fmt, name)
        assert np.array_equal(np.stack(again["face"]["vertex_indices"]), faces)


def test_every_vertex_property_is_there_in_the_files_dtype_without_a_copy(tmp_path):
    ref = plyfile.PlyData.read(str(BUNNY))["vertex"]
    mesh = meshlight.read(BUNNY)
    assert sorted(mesh.vertex) == ["confidence", "intensity"]
    c = mesh.vertex["confidence"]
    assert c.dtype == np.float32 and same_bits(c, ref["confidence"])
    assert not c.flags.owndata  # the Rust buffer
    with pytest.raises(TypeError):
        mesh.vertex["new"] = c  # a read-only mapping
    # A double property stays double, a ushort stays ushort.
    n = 5
    pos = np.arange(3 * n, dtype=np.float32).reshape(n, 3)
    src = {
        "vertex": {
            "x": pos[:, 0],
            "y": pos[:, 1],
            "z": pos[:, 2],
            "time": np.linspace(0, 1, n),
            "ring": np.arange(n, dtype=np.uint16),
        }
    }
    p = tmp_path / "v.ply"
    meshlight.write(p, src)
    m = meshlight.read(p)
    assert m.vertex["time"].dtype == np.float64 and np.array_equal(m.vertex["time"], src["vertex"]["time"])
    assert m.vertex["ring"].dtype == np.uint16 and np.array_equal(m.vertex["ring"], np.arange(n))
    assert m.faces.shape == (0, 3)


def test_header_comments_warnings_and_elements():
    mesh = meshlight.read(BUNNY)
    text = BUNNY.read_bytes()
    assert mesh.header == text[: text.index(b"end_header\n") + len(b"end_header\n")].decode()
    assert mesh.comments == ["zipper output"]
    els = mesh.elements
    assert list(els) == ["vertex", "face"]
    assert same_bits(els["vertex"]["x"], plyfile.PlyData.read(str(BUNNY))["vertex"]["x"])
    # Warnings carry their kind and place.
    text = b"ply\nformat ascii 1.0\n\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3"
    kinds = {w["kind"]: w for w in meshlight.read(text).warnings}
    assert kinds["BlankLine"]["line"] == 3 and kinds["BlankLine"]["byte_offset"] == text.index(b"\n\n") + 1
    assert kinds["NoFinalNewline"]["occurrences"] == 1


def test_elements_of_a_changed_file_is_an_error_not_other_data(tmp_path):
    p = tmp_path / "m.ply"
    meshlight.write(p, meshlight.read(BUNNY))
    mesh = meshlight.read(p)
    os.utime(p, ns=(0, 0))
    with pytest.raises(OSError, match="changed"):
        mesh.elements


def test_a_mesh_written_and_read_back_is_the_same_mesh(tmp_path):
    for name in ("stanford/bun_zipper.ply", "burkardt/cow.ply", "draco/cube_quads.ply",
                 "blender/burkardt_reexport_cube.ply"):
        mesh = meshlight.read(CORPUS / name)
        for fmt in FORMATS:
            p = tmp_path / f"{fmt}.ply"
            meshlight.write(p, mesh, format=fmt)
            back = meshlight.read(p)
            assert back.format == fmt
            for attr in ("positions", "normals", "colors", "uvs", "faces"):
                a, b = getattr(mesh, attr), getattr(back, attr)
                assert (a is None) == (b is None), (name, attr)
                if a is not None:
                    assert same_bits(a, b), (name, fmt, attr)
            if mesh.polygons is not None:
                assert all(np.array_equal(x, y) for x, y in zip(mesh.polygons, back.polygons))
            assert list(back.vertex) == list(mesh.vertex)
            assert back.comments == mesh.comments


def test_from_arrays_keeps_extra_properties_and_writes_them(tmp_path):
    pos = np.random.default_rng(1).random((10, 3))
    conf = np.linspace(0, 1, 10, dtype=np.float32)
    label = np.arange(10, dtype=np.int64)  # no PLY int64: written as int
    m = meshlight.Mesh.from_arrays(pos, np.zeros((0, 3), np.int64), confidence=conf, label=label)
    assert np.shares_memory(m.vertex["confidence"], conf)
    p = tmp_path / "c.ply"
    meshlight.write(p, m)
    ref = plyfile.PlyData.read(str(p))["vertex"]
    assert ref["confidence"].dtype == np.float32 and np.array_equal(ref["confidence"], conf)
    assert ref["label"].dtype == np.int32 and np.array_equal(ref["label"], label)
    with pytest.raises(ValueError):
        meshlight.Mesh.from_arrays(pos, [], confidence=conf[:5])
    with pytest.raises(ValueError):
        meshlight.Mesh.from_arrays(pos, [], x=conf)
    with pytest.raises(ValueError):
        meshlight.write(tmp_path / "big.ply", {"v": {"a": np.array([2**40])}})


def test_from_arrays_copies_only_when_it_must():
    pos = np.zeros((4, 3), np.float32)
    faces = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
    m = meshlight.Mesh.from_arrays(pos, faces)
    assert np.shares_memory(m.positions, pos) and np.shares_memory(m.faces, faces)
    m = meshlight.Mesh.from_arrays(pos.astype(np.float64), faces.astype(np.int64))
    assert not np.shares_memory(m.positions, pos)


def test_write_is_atomic_and_never_leaves_a_partial_file(tmp_path):
    p = tmp_path / "keep.ply"
    meshlight.write(p, meshlight.read(BUNNY))
    before = p.read_bytes()
    # A list longer than its count type can hold fails in the writer, after
    # the header: the old file stays whole and no temporary is left.
    long = {"face": {"vertex_indices": (np.array([0, 300], np.uint64), np.zeros(300, np.int32))}}
    with pytest.raises((ValueError, meshlight.PlyError)):
        meshlight._meshlight.write_elements(
            str(p), "binary_little_endian",
            [("face", 1, [("vertex_indices", "int", "uchar", np.zeros(300, np.int32),
                           np.array([0, 300], np.uint64), None)])], [], [])
    assert p.read_bytes() == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ["keep.ply"]
    # write() itself picks a count type that holds the list.
    meshlight.write(tmp_path / "long.ply", long)
    assert len(plyfile.PlyData.read(str(tmp_path / "long.ply"))["face"]["vertex_indices"][0]) == 300
    with pytest.raises(OSError):
        meshlight.write(tmp_path / "no" / "such" / "dir.ply", long)
    # Writing a mesh over the file it was read from is safe.
    mesh = meshlight.read(p)
    meshlight.write(p, mesh, format="ascii")
    assert np.array_equal(meshlight.read(p).positions, mesh.positions)


def test_rows_that_disagree_are_an_error_naming_the_property(tmp_path):
    with pytest.raises(ValueError, match="'b'"):
        meshlight.write(tmp_path / "x.ply", {"v": {"a": np.zeros(3), "b": np.zeros(4)}})
    with pytest.raises(ValueError, match="format"):
        meshlight.write(tmp_path / "x.ply", {"v": {"a": np.zeros(3)}}, format="binary_middle_endian")
    assert not (tmp_path / "x.ply").exists()


def test_hostile_bytes_raise_ply_error_and_never_crash():
    # In a subprocess with a 2 GiB address-space cap, so that a crash or a
    # header that lies its way into a huge allocation shows as a failure:
    # truncations, flipped bytes and lying counts of real files, through
    # read and read_elements.
    import subprocess
    import sys
    import textwrap

    code = textwrap.dedent(
        f"""
        import resource, re, numpy as np, meshlight
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
        rng = np.random.default_rng(42)
        seeds = [open(p, "rb").read() for p in {[str(CORPUS / n) for n in ("stanford/bun_zipper.ply", "burkardt/cow.ply", "draco/cube_quads.ply")]!r}]
        cases = []
        for data in seeds:
            head = data.index(b"end_header")
            for _ in range(60):
                b = bytearray(data)
                k = int(rng.integers(0, 4))
                if k == 0:
                    b = b[: int(rng.integers(0, len(b)))]
                elif k == 1:
                    for _ in range(int(rng.integers(1, 20))):
                        b[int(rng.integers(0, len(b)))] = int(rng.integers(0, 256))
                elif k == 2:
                    at = int(rng.integers(0, head))
                    b[at:at] = bytes(rng.integers(0, 256, int(rng.integers(1, 40))).astype(np.uint8))
                else:
                    b = bytearray(re.sub(rb"element (\\w+) \\d+", lambda m: b"element " + m.group(1) + b" 4000000000", bytes(b), count=1))
                cases.append(bytes(b))
        raised = ok = 0
        for b in cases:
            for f in (meshlight.read, meshlight.read_elements):
                try:
                    f(b)
                    ok += 1
                except meshlight.PlyError as e:
                    assert isinstance(e.kind, str) and e.kind, e
                    raised += 1
        print(raised, ok)
        """
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    raised, ok = map(int, r.stdout.split())
    assert raised > 150, (raised, ok)


def test_a_crease_split_carries_every_vertex_property(tmp_path):
    # Split vertices are copies at the same place: each keeps its source's
    # confidence and intensity, and the written file has them all.
    mesh = meshlight.read(BUNNY)
    split = meshlight.vertex_normals(mesh, crease=20)
    n = len(mesh.positions)
    assert len(split.positions) > n
    assert np.array_equal(split.positions[:n], mesh.positions)
    for name in ("confidence", "intensity"):
        assert split.vertex[name].shape == (len(split.positions),)
        assert np.array_equal(split.vertex[name][:n], mesh.vertex[name])
    # Each copy sits on a vertex of the input with the same values.
    where = {tuple(p): i for i, p in enumerate(mesh.positions.tolist())}
    for i in range(n, len(split.positions), 97):
        src = where[tuple(split.positions[i].tolist())]
        assert split.vertex["confidence"][i] == mesh.vertex["confidence"][src]
    meshlight.write(tmp_path / "s.ply", split)
    back = plyfile.PlyData.read(str(tmp_path / "s.ply"))["vertex"]
    assert back.count == len(split.positions)
    assert same_bits(back["intensity"], split.vertex["intensity"])
