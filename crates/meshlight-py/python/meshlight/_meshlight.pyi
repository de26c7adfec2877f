from os import PathLike
from typing import Any, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

class PlyError(ValueError):
    kind: str
    line: Optional[int]
    byte_offset: int
    element: Optional[str]
    row: Optional[int]
    property: Optional[str]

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
    def comments(self) -> list[str]: ...
    @property
    def warnings(self) -> list[dict[str, Any]]: ...
    @property
    def format(self) -> str: ...
    @staticmethod
    def from_arrays(
        positions: npt.ArrayLike,
        faces: npt.ArrayLike,
        normals: Optional[npt.ArrayLike] = None,
        colors: Optional[npt.ArrayLike] = None,
    ) -> Mesh: ...
    def _repr_png_(self) -> bytes: ...
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...

def read(source: Union[str, PathLike[str], bytes], *, strict: bool = False) -> Mesh: ...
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
def set_num_threads(n: int) -> None: ...
def vertex_normals(mesh: Mesh, weighting: str = "area", crease: Optional[float] = None) -> Mesh: ...
def read_elements(
    source: Union[str, PathLike[str], bytes], *, strict: bool = False
) -> dict[str, dict[str, Any]]: ...
def _restore_mesh(
    positions: npt.NDArray[np.float32],
    faces: npt.NDArray[np.uint32],
    polygons: Optional[Tuple[Any, Any]],
    normals: Optional[npt.NDArray[np.float32]],
    colors: Optional[npt.NDArray[np.uint8]],
    uvs: Optional[npt.NDArray[np.float32]],
    comments: list[str],
    format: str,
) -> Mesh: ...
def render_files_impl(
    paths: list[str],
    out_dir: str,
    scene_toml: Optional[str] = None,
    scene_json: Optional[str] = None,
    overrides: Optional[str] = None,
) -> list[dict[str, Any]]: ...
