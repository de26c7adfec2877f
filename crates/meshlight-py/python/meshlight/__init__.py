"""meshlight: PLY meshes as numpy arrays, lit by the classic local
illumination model and rendered headless, through the same Rust pipeline as
the ``meshlight`` command.

>>> import meshlight
>>> mesh = meshlight.read("bunny.ply")          # doctest: +SKIP
>>> mesh.positions.dtype, mesh.faces.shape      # doctest: +SKIP
(dtype('float32'), (69451, 3))
>>> png = meshlight.render_png(mesh, width=320, height=240)   # doctest: +SKIP

Every call that reads, computes or renders releases the GIL and runs in
meshlight's own thread pool: its size is :func:`set_num_threads`'s, else
``MESHLIGHT_NUM_THREADS``, else ``RAYON_NUM_THREADS``, else
``OMP_NUM_THREADS`` (the cap Dask and Ray set), else the CPUs the process may
use. The pool is rebuilt in a ``fork()``ed child, so multiprocessing's fork
start method and DataLoader workers do not hang.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from ._meshlight import (
    FormatError,
    Mesh,
    PlyError,
    estimate_normals,
    get_num_threads,
    read,
    read_elements,
    set_num_threads,
    vertex_normals,
)
from . import _meshlight

__all__ = [
    "FormatError",
    "Mesh",
    "PlyError",
    "estimate_normals",
    "get_num_threads",
    "read",
    "read_elements",
    "render",
    "render_files",
    "render_png",
    "set_num_threads",
    "vertex_normals",
    "write",
]

SceneLike = Union[str, "os.PathLike[str]", Mapping[str, Any], None]
PathLike = Union[str, "os.PathLike[str]"]


def _scene_args(scene: SceneLike, overrides: Mapping[str, Any]) -> tuple:
    """The scene as (TOML text, JSON text) and the overrides as JSON."""
    toml = None
    js = None
    if isinstance(scene, Mapping):
        js = json.dumps(dict(scene))
    elif scene is not None:
        with open(os.fspath(scene), encoding="utf-8") as f:
            toml = f.read()
    extra = dict(overrides)
    if "size" in extra:
        w, h = extra.pop("size")
        extra["width"], extra["height"] = int(w), int(h)
    for key in ("background", "ground_color", "up"):
        if key in extra and not isinstance(extra[key], str):
            v = extra[key]
            # A colour may be one number, meaning grey, as in a scene file.
            if key != "up" and isinstance(v, (int, float)) and not isinstance(v, bool):
                v = (v, v, v)
            extra[key] = [float(c) for c in v]
    return toml, js, (json.dumps(extra) if extra else None)


def render(mesh: Mesh, scene: SceneLike = None, **overrides: Any) -> np.ndarray:
    """Renders ``mesh`` on the CPU and returns an (H, W, 4) uint8 array.

    ``scene`` is a path to a TOML scene file (docs/scene.md), a dict with the
    same keys, or None for the default scene. Keyword overrides mirror the
    CLI's flags: ``width``, ``height``, ``size=(w, h)``, ``shading``,
    ``specular``, ``projection``, ``azimuth``, ``elevation``, ``fov_y``,
    ``background``, ``samples``, ``gamma``, ``up``, ``orient``,
    ``normals`` (``"keep"``, ``"smooth"``, ``"flat"``, ``"none"``,
    ``"estimate"``), ``crease``, ``weighting``, ``neighbours``, ``points``,
    ``point_size``, ``shadows`` (every light casts them), ``ground``,
    ``ground_color``, ``shadow_map_size``, ``shadow_softness``,
    ``shadow_bias``, ``edl`` (eye-dome lighting of points: ``"auto"``,
    ``True``/``"on"`` or ``False``/``"off"``), ``texture`` (``False``
    leaves the file's textures out): each laid over the scene by the CLI's own rule (a
    ``crease`` or ``weighting`` alone means recomputed normals, as
    ``--crease`` does). An unknown keyword is a ``TypeError``; a wrong
    value a ``ValueError`` that names it. The GIL is released while it
    renders.

    >>> img = meshlight.render(mesh, size=(320, 240), shading="phong")  # doctest: +SKIP
    >>> img.shape                                                        # doctest: +SKIP
    (240, 320, 4)
    """
    return _meshlight.render_rgba(mesh, *_scene_args(scene, overrides))


def render_png(mesh: Mesh, scene: SceneLike = None, **overrides: Any) -> bytes:
    """:func:`render`, encoded as the CLI encodes its PNG: the same scene
    gives the same bytes as ``meshlight render FILE -o OUT.png``.

    >>> open("bunny.png", "wb").write(meshlight.render_png(mesh, azimuth=30))  # doctest: +SKIP
    """
    return _meshlight.render_png(mesh, *_scene_args(scene, overrides))


def _colour_bytes(colors: Any) -> np.ndarray:
    """Colours for :meth:`Mesh.from_arrays` as uint8: floats (any float
    dtype, half floats too) are fractions from 0 to 1, rounded to the
    nearest of 0..255; integers must be 0 to 255. Anything else is a
    ``ValueError`` naming the column, the row and the value: nothing wraps."""
    a = np.asarray(colors)
    names = ("red", "green", "blue", "alpha")
    if a.dtype.kind == "f":
        with np.errstate(invalid="ignore"):
            bad = ~((a >= 0) & (a <= 1))
        rule = "float colours are fractions from 0 to 1"
    elif a.dtype.kind in "iu":
        bad = (a < 0) | (a > 255)
        rule = "integer colours are 0 to 255"
    else:
        raise TypeError(f"colors must be numbers (floats from 0 to 1, or 0 to 255), not dtype {a.dtype}")
    if a.ndim == 2 and bad.any():
        row, col = (int(i) for i in np.argwhere(bad)[0])
        name = names[col] if col < len(names) else str(col)
        raise ValueError(f"colors column {col} ({name}) has {a[row, col]} at row {row}: {rule}")
    if a.dtype.kind == "f":
        return np.rint(a.astype(np.float32) * np.float32(255.0)).astype(np.uint8)
    return a.astype(np.uint8)


def _out_names(paths: Sequence[str], out_dir: str) -> List[str]:
    """Each input's PNG: ``out_dir/STEM.png``, or ``STEM-K.png`` for the
    K-th input whose stem an earlier one has."""
    seen = set()
    outs = []
    for k, p in enumerate(paths):
        stem = os.path.splitext(os.path.basename(p))[0] or "mesh"
        name = f"{stem}.png" if stem not in seen else f"{stem}-{k}.png"
        seen.add(stem)
        outs.append(os.path.join(out_dir, name))
    return outs


def render_files(
    paths: Sequence[PathLike],
    out_dir: PathLike,
    scene: SceneLike = None,
    size: Optional[Tuple[int, int]] = None,
    threads: Optional[int] = None,
    **overrides: Any,
) -> List[Dict[str, Any]]:
    """Renders many mesh files (PLY, OBJ, STL, OFF) to PNGs in ``out_dir``, wholly in Rust (the
    GIL released), the files spread over the thread pool, or over
    ``threads`` threads made for this call; one more thread, beside them,
    writes the files (so no core waits on the disk). Each file's PNG is
    ``out_dir/STEM.png`` (``STEM-K.png`` for the K-th input whose stem an
    earlier one has), the same bytes as :func:`render_png`. Returns one
    record per file, in order: ``{"path", "out", "ok", "ms", "error"}`` (``ms``
    from the file's start to its PNG written, or to its error); a
    bad file is recorded and the batch goes on. ``size=(w, h)`` and the
    overrides are as for :func:`render`.

    >>> recs = meshlight.render_files(["a.ply", "b.ply"], "thumbs", size=(256, 256))  # doctest: +SKIP
    >>> [r["ok"] for r in recs]                                                       # doctest: +SKIP
    [True, False]
    """
    if isinstance(paths, (str, bytes, os.PathLike)):
        raise TypeError(
            f"render_files() takes a list of paths, not one {type(paths).__name__}: "
            f"to render one file, pass [{paths!r}]"
        )
    if size is not None:
        overrides = dict(overrides, size=size)
    toml, js, extra = _scene_args(scene, overrides)
    paths = [os.fspath(p) for p in paths]
    outs = _out_names(paths, os.fspath(out_dir))
    return _meshlight.render_files_impl(paths, outs, toml, js, extra, threads)


# ---- elements and writing ------------------------------------------------

_NUMPY = {
    "char": np.int8,
    "uchar": np.uint8,
    "short": np.int16,
    "ushort": np.uint16,
    "int": np.int32,
    "uint": np.uint32,
    "float": np.float32,
    "double": np.float64,
}
_SIZED = {
    "int8": "char",
    "uint8": "uchar",
    "int16": "short",
    "uint16": "ushort",
    "int32": "int",
    "uint32": "uint",
    "float32": "float",
    "float64": "double",
}
_OF_DTYPE = {np.dtype(t): name for name, t in _NUMPY.items()}
_FORMATS = {
    "ascii": "ascii",
    "binary": "binary_little_endian",
    "binary_little_endian": "binary_little_endian",
    "binary_big_endian": "binary_big_endian",
}


def _classic(name: str) -> str:
    return _SIZED.get(name, name)


def _declared(header: Optional[str]) -> Dict[str, Dict[str, Tuple[str, Optional[str]]]]:
    """What a header declares: element -> property -> (item type, count
    type or None), in the spelling the file used."""
    out: Dict[str, Dict[str, Tuple[str, Optional[str]]]] = {}
    current: Optional[Dict[str, Tuple[str, Optional[str]]]] = None
    for line in (header or "").splitlines():
        words = line.split()
        if len(words) >= 3 and words[0] == "element":
            current = out.setdefault(words[1], {})
        elif current is not None and len(words) >= 3 and words[0] == "property":
            if words[1] == "list" and len(words) >= 5:
                current[words[4]] = (words[3], words[2])
            else:
                current[words[2]] = (words[1], None)
    return out


def _fits(a: np.ndarray, t: np.dtype) -> bool:
    if a.size == 0:
        return True
    info = np.iinfo(t)
    return bool(a.min() >= info.min and a.max() <= info.max)


def _ply_type(a: np.ndarray, hint: Optional[str], where: str) -> str:
    """The PLY type a property's values are written in: the declared one
    (``hint``) when it holds them, else the array's own."""
    kind = a.dtype.kind
    if hint is not None and _classic(hint) in _NUMPY:
        t = np.dtype(_NUMPY[_classic(hint)])
        if kind == "f" and t.kind == "f":
            return hint
        if kind in "iub" and t.kind in "iu" and _fits(a, t):
            return hint
        if kind in "iub" and t.kind == "f":
            return hint
    if a.dtype in _OF_DTYPE:
        return _OF_DTYPE[a.dtype]
    if kind == "b":
        return "uchar"
    if kind == "f" and a.dtype.itemsize < 4:
        return "float"
    if kind in "iu":
        for name in ("int", "uint") if kind == "i" else ("uint",):
            if _fits(a, np.dtype(_NUMPY[name])):
                return name
        raise ValueError(f"{where}: no PLY type holds values from {a.min()} to {a.max()} ({a.dtype})")
    raise TypeError(f"{where}: PLY has no type for dtype {a.dtype}")


def _count_type(longest: int, hint: Optional[str]) -> str:
    if hint is not None and _classic(hint) in _NUMPY:
        t = np.dtype(_NUMPY[_classic(hint)])
        if t.kind in "iu" and longest <= int(np.iinfo(t).max):  # type: ignore[type-var]
            return hint
    return "uchar" if longest <= 255 else "int"


def _property_spec(name: str, value: Any, hints: Mapping[str, Tuple[str, Optional[str]]], where: str):
    """(rows, spec) of one property for the writer: a scalar column (rows,),
    a fixed-length list (rows, n), a list as (offsets, values), or a
    sequence of sequences (as plyfile holds lists)."""
    item_hint, count_hint = hints.get(name, (None, None))
    if isinstance(value, tuple) and len(value) == 2:
        offsets = np.ascontiguousarray(value[0]).astype(np.uint64, copy=False)
        values = np.asarray(value[1])
        if offsets.ndim != 1 or offsets.size == 0 or offsets[0] != 0 or offsets[-1] != values.size:
            raise ValueError(f"{where}: a list as (offsets, values) needs offsets from 0 to len(values)")
        lengths = np.diff(offsets.astype(np.int64))
        if (lengths < 0).any():
            raise ValueError(f"{where}: list offsets must not decrease")
        ty = _ply_type(values, item_hint, where)
        longest = int(lengths.max()) if lengths.size else 0
        vals = np.ascontiguousarray(values.reshape(-1), dtype=_NUMPY[_classic(ty)])
        return offsets.size - 1, (name, ty, _count_type(longest, count_hint), vals, offsets, None)
    a = np.asarray(value)
    if a.dtype == object:
        rows = [np.asarray(r).reshape(-1) for r in a]
        lengths = np.array([r.size for r in rows], dtype=np.uint64)
        offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.uint64)
        values = np.concatenate(rows) if rows else np.zeros(0, np.int32)
        return _property_spec(name, (offsets, values), hints, where)
    if a.ndim == 1:
        ty = _ply_type(a, item_hint, where)
        return a.shape[0], (name, ty, None, np.ascontiguousarray(a, dtype=_NUMPY[_classic(ty)]), None, None)
    if a.ndim == 2:
        ty = _ply_type(a, item_hint, where)
        vals = np.ascontiguousarray(a.reshape(-1), dtype=_NUMPY[_classic(ty)])
        return a.shape[0], (name, ty, _count_type(a.shape[1], count_hint), vals, None, a.shape[1])
    raise ValueError(f"{where}: a property is (rows,), (rows, n) or (offsets, values), not shape {a.shape}")


def _mesh_elements(mesh: Mesh) -> Dict[str, Dict[str, Any]]:
    """A mesh's arrays as elements: vertex (x y z, normals, colours, texture
    coordinates, then its other properties), face (the index list, colours,
    others), then the file's other elements. Names follow the file's header
    where it has one (``diffuse_red``, ``vertex_index``, ``s t``)."""
    declared = _declared(mesh.header)
    vdecl = declared.get("vertex", {})
    fdecl = declared.get("face", {})
    v: Dict[str, Any] = {}
    p = mesh.positions
    v["x"], v["y"], v["z"] = p[:, 0], p[:, 1], p[:, 2]
    if mesh.normals is not None:
        n = mesh.normals
        v["nx"], v["ny"], v["nz"] = n[:, 0], n[:, 1], n[:, 2]
    if mesh.colors is not None:
        c = mesh.colors
        prefix = "diffuse_" if "diffuse_red" in vdecl else ""
        names = ["red", "green", "blue"]
        if (prefix + "alpha") in vdecl or (c[:, 3] != 255).any():
            names.append("alpha")
        floats = (prefix + "red") in vdecl and _classic(vdecl[prefix + "red"][0]) in ("float", "double")
        for k, name in enumerate(names):
            v[prefix + name] = c[:, k] / np.float32(255.0) if floats else c[:, k]
    if mesh.uvs is not None:
        pair = ("u", "v")
        for cand in (("s", "t"), ("texture_u", "texture_v"), ("texture_s", "texture_t")):
            if cand[0] in vdecl:
                pair = cand
        v[pair[0]], v[pair[1]] = mesh.uvs[:, 0], mesh.uvs[:, 1]
    v.update(mesh.vertex)
    f: Dict[str, Any] = {}
    index_name = "vertex_indices"
    for name in ("vertex_index", "vertex_indices"):
        if name in fdecl:
            index_name = name
    faces = mesh.polygons[1] if mesh.polygons is not None else mesh.faces
    if faces.size and int(faces.max()) >= p.shape[0]:
        # An array changed after the mesh was made: no file that meshlight
        # would refuse to read is written.
        k = int(np.argmax(faces.reshape(-1) >= p.shape[0]))
        row = k // 3 if mesh.polygons is None else int(np.searchsorted(mesh.polygons[0], k, side="right")) - 1
        raise IndexError(
            f"face row {row} refers to vertex {int(faces.reshape(-1)[k])}, but the mesh has {p.shape[0]} vertices"
        )
    f[index_name] = mesh.polygons if mesh.polygons is not None else mesh.faces
    rows = mesh.polygons[0].size - 1 if mesh.polygons is not None else mesh.faces.shape[0]
    if mesh.face_colors is not None and mesh.face_colors.shape[0] == rows:
        fc = mesh.face_colors
        f["red"], f["green"], f["blue"] = fc[:, 0], fc[:, 1], fc[:, 2]
        if (fc[:, 3] != 255).any():
            f["alpha"] = fc[:, 3]
    for name, value in mesh.face.items():
        n = value[0].size - 1 if isinstance(value, tuple) else np.asarray(value).shape[0]
        if n == rows:
            f[name] = value
    out: Dict[str, Dict[str, Any]] = {"vertex": v}
    if rows or "face" in declared:
        out["face"] = f
    out.update(mesh._others)
    return out


def _take_rows(props: Mapping[str, Any], rows: np.ndarray) -> Dict[str, Any]:
    """The given rows of each property (scalars, (rows, n) lists, and
    (offsets, values) lists), for properties that follow vertices or faces
    that were dropped or split."""
    rows = np.asarray(rows, dtype=np.intp)
    out: Dict[str, Any] = {}
    for name, value in props.items():
        if isinstance(value, tuple):
            offsets, values = (np.asarray(x) for x in value)
            starts = offsets[:-1].astype(np.intp)[rows]
            lengths = np.diff(offsets.astype(np.intp))[rows]
            new = np.concatenate([[0], np.cumsum(lengths)]).astype(offsets.dtype)
            at = np.repeat(starts - new[:-1].astype(np.intp), lengths) + np.arange(int(new[-1]))
            out[name] = (new, values[at])
        else:
            out[name] = np.asarray(value)[rows]
    return out


def write(
    path: PathLike,
    data: Union[Mesh, Mapping[str, Mapping[str, Any]]],
    format: str = "binary_little_endian",
    *,
    comments: Optional[Sequence[str]] = None,
    obj_info: Optional[Sequence[str]] = None,
) -> None:
    """Writes a :class:`Mesh`, or elements shaped as :func:`read_elements`
    returns them (``{element: {property: array}}``), as a PLY file.

    ``format`` is ``"binary_little_endian"`` (or ``"binary"``),
    ``"binary_big_endian"`` or ``"ascii"``. The file is written to a
    temporary name beside ``path`` and renamed into place, so a failed write
    leaves nothing half-written, and an existing file is replaced whole.

    Each property is written in its array's dtype; a mesh's properties keep
    the types its file declared where those hold the values (a ``double x``
    stays double, ``uint8`` stays spelt so). A list is an (rows, n) array, an
    (offsets, values) pair, or an object array of sequences (plyfile's
    form). A mesh's polygons are written as polygons, its other elements
    whole.

    >>> meshlight.write("clean.ply", meshlight.vertex_normals(mesh))   # doctest: +SKIP
    >>> meshlight.write("pts.ply", {"vertex": {"x": xs, "y": ys, "z": zs}}, format="ascii")  # doctest: +SKIP
    """
    if format not in _FORMATS:
        raise ValueError(f"format must be one of {sorted(_FORMATS)}, not {format!r}")
    elements: Mapping[str, Mapping[str, Any]]
    if isinstance(data, Mesh):
        elements = _mesh_elements(data)
        declared = _declared(data.header)
        comments = data.comments if comments is None else comments
        obj_info = data.obj_info if obj_info is None else obj_info
    elif isinstance(data, Mapping):
        elements = data
        declared = {}
    else:
        raise TypeError(f"write() takes a Mesh or a dict of elements, not {type(data).__name__}")
    specs = []
    for ename, props in elements.items():
        if not isinstance(props, Mapping):
            raise TypeError(f"element {ename!r}: properties must be a dict of arrays")
        rows = None
        plist = []
        for pname, value in props.items():
            where = f"element {ename!r}, property {pname!r}"
            n, spec = _property_spec(str(pname), value, declared.get(ename, {}), where)
            if rows is not None and n != rows:
                raise ValueError(f"{where}: {n} rows, but the element's other properties have {rows}")
            rows = n
            plist.append(spec)
        specs.append((str(ename), int(rows or 0), plist))
    _meshlight.write_elements(
        os.fspath(path),
        _FORMATS[format],
        specs,
        [str(c) for c in comments or []],
        [str(c) for c in obj_info or []],
    )
