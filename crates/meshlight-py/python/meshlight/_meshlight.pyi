from os import PathLike
from types import MappingProxyType
from typing import Any, Literal, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "Mesh",
    "PlyError",
    "FormatError",
    "_panic_in_pool",
    "_restore_mesh",
    "estimate_normals",
    "get_num_threads",
    "read",
    "read_elements",
    "render_files_impl",
    "render_png",
    "render_rgba",
    "set_num_threads",
    "vertex_normals",
    "write_elements",
]


class FormatError(ValueError):
    format: str
    line: Optional[int]
    byte_offset: Optional[int]

class PlyError(ValueError):
    kind: str
    line: Optional[int]
    byte_offset: int
    element: Optional[str]
    row: Optional[int]
    property: Optional[str]

@final
class Mesh:
    @property
    def positions(self) -> npt.NDArray[np.float32]: ...
    @property
    def faces(self) -> npt.NDArray[np.uint32]: ...
    @property
    def polygons(self) -> Optional[Tuple[npt.NDArray[np.uint32], npt.NDArray[np.uint32]]]: ...
    @property
    def normals(self) -> Optional[npt.NDArray[np.float32]]: ...
    @property
    def colors(self) -> Optional[npt.NDArray[np.uint8]]: ...
    @property
    def uvs(self) -> Optional[npt.NDArray[np.float32]]: ...
    @property
    def face_colors(self) -> Optional[npt.NDArray[np.uint8]]: ...
    @property
    def kind(self) -> Literal["mesh", "points", "gaussians"]: ...
    @property
    def vertex(self) -> MappingProxyType[str, Any]: ...
    @property
    def face(self) -> MappingProxyType[str, Any]: ...
    @property
    def _others(self) -> MappingProxyType[str, Any]: ...
    @property
    def _source(self) -> Optional[Union[str, bytes]]: ...
    @property
    def elements(self) -> dict[str, dict[str, Any]]: ...
    @property
    def header(self) -> Optional[str]: ...
    @property
    def comments(self) -> list[str]: ...
    @property
    def obj_info(self) -> list[str]: ...
    @property
    def warnings(self) -> list[dict[str, Any]]: ...
    @property
    def format(self) -> str: ...
    @property
    def file_format(self) -> str: ...
    @property
    def textures(self) -> list[tuple[str, int, int]]: ...
    @staticmethod
    def from_arrays(
        positions: npt.ArrayLike,
        faces: npt.ArrayLike,
        normals: Optional[npt.ArrayLike] = None,
        colors: Optional[npt.ArrayLike] = None,
        **vertex_properties: npt.ArrayLike,
    ) -> Mesh: ...
    def _repr_png_(self) -> bytes: ...
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...

def read(source: Union[str, PathLike[str], bytes], *, strict: bool = False) -> Mesh: ...
def read_elements(source: Union[str, PathLike[str], bytes], *, strict: bool = False) -> dict[str, dict[str, Any]]: ...
def vertex_normals(mesh: Mesh, weighting: str = "area", crease: Optional[float] = None) -> Mesh: ...
def estimate_normals(
    mesh: Mesh,
    neighbours: int = 16,
    radius: Optional[float] = None,
    viewpoint: Optional[Sequence[float]] = None,
) -> Mesh: ...
def render_rgba(
    mesh: Mesh,
    scene_toml: Optional[str] = None,
    scene_json: Optional[str] = None,
    overrides: Optional[str] = None,
) -> npt.NDArray[np.uint8]: ...
def render_png(
    mesh: Mesh,
    scene_toml: Optional[str] = None,
    scene_json: Optional[str] = None,
    overrides: Optional[str] = None,
) -> bytes: ...
def render_files_impl(
    paths: Sequence[str],
    outs: Sequence[str],
    scene_toml: Optional[str] = None,
    scene_json: Optional[str] = None,
    overrides: Optional[str] = None,
    threads: Optional[int] = None,
) -> list[dict[str, Any]]: ...
def write_elements(
    path: Union[str, PathLike[str]],
    format: str,
    elements: Sequence[Tuple[str, int, Sequence[Tuple[str, str, Optional[str], Any, Any, Optional[int]]]]],
    comments: Sequence[str],
    obj_info: Sequence[str],
) -> None: ...
def set_num_threads(n: int) -> None: ...
def get_num_threads() -> int: ...
def _restore_mesh(
    arrays: tuple[Any, ...], rest: tuple[Any, ...], said: tuple[Any, ...], textures: Optional[tuple[Any, ...]] = None
) -> Mesh: ...
def _panic_in_pool(message: str) -> None: ...
