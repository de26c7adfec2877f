"""meshlight: PLY meshes as numpy arrays, lit by the classic local
illumination model and rendered headless, through the same Rust pipeline as
the ``meshlight`` command.

>>> import meshlight
>>> mesh = meshlight.read("bunny.ply")          # doctest: +SKIP
>>> mesh.positions.dtype, mesh.faces.shape      # doctest: +SKIP
(dtype('float32'), (69451, 3))
>>> png = meshlight.render_png(mesh, width=320, height=240)   # doctest: +SKIP
"""

from __future__ import annotations

import json
import os
from typing import Any, Mapping, Optional, Union

from ._meshlight import (
    Mesh,
    PlyError,
    read,
    read_elements,
    set_num_threads,
    vertex_normals,
)
from . import _meshlight

__all__ = [
    "Mesh",
    "PlyError",
    "read",
    "read_elements",
    "render",
    "render_files",
    "render_png",
    "set_num_threads",
    "vertex_normals",
]

SceneLike = Union[str, "os.PathLike[str]", Mapping[str, Any], None]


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
    for key in ("background", "up"):
        if key in extra and not isinstance(extra[key], str):
            extra[key] = [float(v) for v in extra[key]]
    return toml, js, (json.dumps(extra) if extra else None)


def render(mesh: Mesh, scene: SceneLike = None, **overrides: Any):
    """Renders ``mesh`` on the CPU and returns an (H, W, 4) uint8 array.

    ``scene`` is a path to a TOML scene file (docs/scene.md), a dict with the
    same keys, or None for the default scene. Keyword overrides mirror the
    CLI's flags: ``width``, ``height``, ``size=(w, h)``, ``shading``,
    ``specular``, ``projection``, ``azimuth``, ``elevation``, ``fov_y``,
    ``background``, ``samples``, ``gamma``, ``up``, ``orient``, ``crease``,
    ``weighting``, ``points``, ``point_size``. The GIL is released while it
    renders.

    >>> img = meshlight.render(mesh, size=(320, 240), shading="phong")  # doctest: +SKIP
    >>> img.shape                                                        # doctest: +SKIP
    (240, 320, 4)
    """
    return _meshlight.render_rgba(mesh, *_scene_args(scene, overrides))


def render_png(mesh: Mesh, scene: SceneLike = None, **overrides: Any) -> bytes:
    """:func:`render`, encoded as the CLI encodes its PNG: the same scene
    gives the same bytes as ``meshlight render FILE -o OUT.png``."""
    return _meshlight.render_png(mesh, *_scene_args(scene, overrides))


def render_files(paths, out_dir, scene: SceneLike = None, size=None, threads=None, **overrides: Any) -> list:
    """Renders many PLY files to PNGs in ``out_dir``, wholly in Rust and on
    all cores (the GIL released). Returns one record per file, in order:
    ``{"path", "out", "ok", "ms", "error"}``; a bad file is recorded and the
    batch goes on. ``size=(w, h)`` and the overrides are as for
    :func:`render`. ``threads`` is not used yet (the pool is
    :func:`set_num_threads`'s).

    >>> meshlight.render_files(["a.ply", "b.ply"], "thumbs", size=(256, 256))  # doctest: +SKIP
    """
    if size is not None:
        overrides = dict(overrides, size=size)
    toml, js, extra = _scene_args(scene, overrides)
    return _meshlight.render_files_impl([os.fspath(p) for p in paths], os.fspath(out_dir), toml, js, extra)
