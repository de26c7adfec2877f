//! `meshlight.Mesh`: what `read` returns and `from_arrays` builds, and the
//! calls that make new meshes from one (normals).

use std::path::PathBuf;

use meshlight_mesh::PolyMesh;
use meshlight_ply::{Faces, PlyMesh, ReadOptions};
use numpy::{IntoPyArray, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyIndexError, PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBytes, PyDict, PyList, PyString};

use crate::elements::element_dict;
use crate::{compute, freeze, os_error, owned, ply_error, read_only, variant_name};

/// A mesh: its arrays, and what the file said.
#[pyclass(module = "meshlight._meshlight", frozen)]
pub struct Mesh {
    /// (N, 3) float32.
    #[pyo3(get)]
    pub positions: Py<PyArray2<f32>>,
    /// (F, 3) uint32 triangles (polygons tessellated).
    #[pyo3(get)]
    pub faces: Py<PyArray2<u32>>,
    /// (offsets, indices) of the file's polygons, when some face is not a
    /// triangle.
    pub polygons: Option<(Py<PyAny>, Py<PyAny>)>,
    #[pyo3(get)]
    pub normals: Option<Py<PyArray2<f32>>>,
    /// (N, 4) uint8.
    #[pyo3(get)]
    pub colors: Option<Py<PyArray2<u8>>>,
    #[pyo3(get)]
    pub uvs: Option<Py<PyArray2<f32>>>,
    /// (rows of the face element, 4) uint8.
    #[pyo3(get)]
    pub face_colors: Option<Py<PyArray2<u8>>>,
    /// The vertex element's other properties, name to array.
    pub vertex: Py<PyDict>,
    /// The face element's other properties, name to array (one row per
    /// face of the file).
    pub face: Py<PyDict>,
    /// The file's other elements, whole: name to {property: array}.
    pub others: Py<PyDict>,
    #[pyo3(get)]
    pub comments: Vec<String>,
    #[pyo3(get)]
    pub obj_info: Vec<String>,
    /// The file's header as it was written, up to and including
    /// `end_header`.
    #[pyo3(get)]
    pub header: Option<String>,
    /// One per warning kind: kind, message, line, byte_offset, occurrences.
    pub warnings: Vec<(String, String, Option<u64>, u64, u64)>,
    #[pyo3(get)]
    pub format: String,
    /// The file's format: "PLY", "OBJ", "STL" or "OFF".
    #[pyo3(get)]
    pub file_format: &'static str,
    /// The texture images the file names (drawn by `render`).
    pub textures: meshlight_ply::Textures,
    /// Where the mesh was read from (bytes or a path), for `elements`.
    pub source: Option<Py<PyAny>>,
    /// The file's size and modification time when it was read.
    pub stamp: Option<(u64, u128)>,
    pub elements: PyOnceLock<Py<PyAny>>,
}

impl Mesh {
    /// A mesh of arrays and nothing else.
    fn bare(py: Python<'_>, positions: Py<PyArray2<f32>>, faces: Py<PyArray2<u32>>) -> Mesh {
        Mesh {
            positions,
            faces,
            polygons: None,
            normals: None,
            colors: None,
            uvs: None,
            face_colors: None,
            vertex: PyDict::new(py).unbind(),
            face: PyDict::new(py).unbind(),
            others: PyDict::new(py).unbind(),
            comments: Vec::new(),
            obj_info: Vec::new(),
            header: None,
            warnings: Vec::new(),
            format: "binary_little_endian".into(),
            file_format: "PLY",
            textures: meshlight_ply::Textures::default(),
            source: None,
            stamp: None,
            elements: PyOnceLock::new(),
        }
    }

    /// This mesh with other normals: every other array shared.
    fn with_normals(&self, py: Python<'_>, normals: Py<PyArray2<f32>>) -> Mesh {
        let opt = |a: &Option<Py<PyArray2<f32>>>| a.as_ref().map(|a| a.clone_ref(py));
        Mesh {
            positions: self.positions.clone_ref(py),
            faces: self.faces.clone_ref(py),
            polygons: self.polygons(py),
            normals: Some(normals),
            colors: self.colors.as_ref().map(|a| a.clone_ref(py)),
            uvs: opt(&self.uvs),
            face_colors: self.face_colors.as_ref().map(|a| a.clone_ref(py)),
            vertex: self.vertex.clone_ref(py),
            face: self.face.clone_ref(py),
            others: self.others.clone_ref(py),
            comments: self.comments.clone(),
            obj_info: self.obj_info.clone(),
            header: self.header.clone(),
            warnings: Vec::new(),
            format: self.format.clone(),
            file_format: self.file_format,
            textures: self.textures.clone(),
            source: None,
            stamp: None,
            elements: PyOnceLock::new(),
        }
    }

    fn vertex_count(&self, py: Python<'_>) -> usize {
        self.positions.bind(py).shape()[0]
    }

    /// Whether the vertex element's other properties make a splat scene.
    pub fn is_gaussians(&self, py: Python<'_>) -> PyResult<bool> {
        let v = self.vertex.bind(py);
        for name in SPLAT_PROPERTIES {
            if !v.contains(name)? {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// The splat scene of this mesh's arrays (positions and the vertex
    /// element's f_dc, f_rest, opacity, scale and rot, as float32).
    pub fn gaussians(&self, py: Python<'_>) -> PyResult<meshlight_splat::Gaussians> {
        let v = self.vertex.bind(py);
        let rest = (0..)
            .take_while(|k| v.contains(format!("f_rest_{k}")).unwrap_or(false))
            .count();
        let np = py.import("numpy")?;
        let mut columns = std::collections::HashMap::new();
        let n = self.vertex_count(py);
        let column = |a: Bound<'_, PyAny>, name: &str| -> PyResult<Vec<f32>> {
            let a = np.call_method1("ascontiguousarray", (a, "float32"))?;
            let a: numpy::PyReadonlyArray1<'_, f32> = a.extract().map_err(|_| {
                PyValueError::new_err(format!("vertex[{name:?}] is not one value a vertex"))
            })?;
            let s = a.as_slice()?;
            if s.len() != n {
                return Err(PyValueError::new_err(format!(
                    "vertex[{name:?}] has {} rows, positions {n}",
                    s.len()
                )));
            }
            Ok(s.to_vec())
        };
        let positions: PyReadonlyArray2<'_, f32> = self.positions.bind(py).readonly();
        let rows: &[[f32; 3]] = bytemuck::cast_slice(positions.as_slice()?);
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            columns.insert(axis.to_owned(), rows.iter().map(|r| r[k]).collect());
        }
        for (key, value) in v.iter() {
            let key: String = key.extract()?;
            if SPLAT_PROPERTIES.contains(&key.as_str()) || key.starts_with("f_rest_") {
                let c = column(value, &key)?;
                columns.insert(key, c);
            }
        }
        meshlight_splat::Gaussians::from_columns(rest, |name| columns.remove(name))
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }
}

/// A splat scene's vertex properties besides x y z (and f_rest).
const SPLAT_PROPERTIES: [&str; 11] = [
    "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1",
    "rot_2", "rot_3",
];

/// A read-only view of a dict.
fn proxy<'py>(py: Python<'py>, d: &Py<PyDict>) -> PyResult<Bound<'py, PyAny>> {
    py.import("types")?
        .getattr("MappingProxyType")?
        .call1((d.bind(py),))
}

#[pymethods]
impl Mesh {
    /// The file's polygons as (offsets, indices), when it has n-gons.
    #[getter]
    fn polygons(&self, py: Python<'_>) -> Option<(Py<PyAny>, Py<PyAny>)> {
        self.polygons
            .as_ref()
            .map(|(o, i)| (o.clone_ref(py), i.clone_ref(py)))
    }

    /// The vertex element's properties that `positions`, `normals`,
    /// `colors` and `uvs` do not hold (confidence, intensity, ...), name to
    /// array in the file's own dtype; lists as for `read_elements`.
    #[getter]
    fn vertex<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        proxy(py, &self.vertex)
    }

    /// What the file holds: `"gaussians"` (a 3D Gaussian Splatting scene:
    /// `vertex` has f_dc_0..2, opacity, scale_0..2 and rot_0..3),
    /// `"points"` (no faces) or `"mesh"`.
    #[getter]
    fn kind(&self, py: Python<'_>) -> PyResult<&'static str> {
        if self.is_gaussians(py)? {
            Ok("gaussians")
        } else if self.faces.bind(py).shape()[0] == 0 && self.polygons.is_none() {
            Ok("points")
        } else {
            Ok("mesh")
        }
    }

    /// The texture images the file names and meshlight read (an OBJ's
    /// map_Kd, a glTF's base colour textures, a PLY's TextureFile), as
    /// (name, width, height); `render` draws them as ρ_d.
    #[getter]
    fn textures(&self) -> Vec<(String, u32, u32)> {
        self.textures
            .images
            .iter()
            .map(|t| (t.name.clone(), t.width, t.height))
            .collect()
    }

    /// The face element's properties besides its index list and colours,
    /// one row per face of the file.
    #[getter]
    fn face<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        proxy(py, &self.face)
    }

    /// The file's elements other than vertex and face, whole.
    #[getter]
    fn _others<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        proxy(py, &self.others)
    }

    /// Where the mesh was read from: the path or the bytes.
    #[getter]
    fn _source(&self, py: Python<'_>) -> Option<Py<PyAny>> {
        self.source.as_ref().map(|s| s.clone_ref(py))
    }

    /// Every element and property, shaped as `read_elements` returns
    /// them. For a mesh read from a file, the file's own values, read
    /// again on first use (an error if the file has changed since); for a
    /// mesh made in memory, its arrays.
    #[getter]
    fn elements<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let me = slf.get();
        let e = me.elements.get_or_try_init(py, || -> PyResult<Py<PyAny>> {
            match &me.source {
                Some(s) => {
                    let s = s.bind(py);
                    if let (Ok(path), Some(stamp)) = (s.extract::<PathBuf>(), me.stamp)
                        && stamp_of(&path) != Some(stamp)
                    {
                        return Err(PyOSError::new_err(format!(
                            "{}: the file has changed since it was read",
                            path.display()
                        )));
                    }
                    Ok(crate::elements::read_elements(py, s, false)?
                        .into_any()
                        .unbind())
                }
                None => Ok(py
                    .import("meshlight")?
                    .getattr("_mesh_elements")?
                    .call1((slf,))?
                    .unbind()),
            }
        })?;
        Ok(e.bind(py).clone())
    }

    /// The reader's warnings: dicts with `kind`, `message`, `line`,
    /// `byte_offset` and `occurrences`.
    #[getter]
    fn warnings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for (kind, message, line, offset, n) in &self.warnings {
            let d = PyDict::new(py);
            d.set_item("kind", kind)?;
            d.set_item("message", message)?;
            d.set_item("line", line)?;
            d.set_item("byte_offset", offset)?;
            d.set_item("occurrences", n)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// `Mesh.from_arrays(positions, faces, normals=None, colors=None,
    /// **vertex_properties)`.
    ///
    /// Builds a mesh from arrays of any numeric dtype and layout: positions
    /// (N, 3) to float32, faces (F, 3) of integers to uint32 after checking
    /// that every index is in range (an int64 -1 must not wrap), normals (N, 3),
    /// colours (N, 3 or 4) to uint8; other vertex properties (N,) or (N, k) in
    /// their own dtype. Converted by numpy, which copies only when the dtype or
    /// layout differs.
    #[staticmethod]
    #[pyo3(signature = (positions, faces, normals = None, colors = None, **vertex_properties))]
    fn from_arrays<'py>(
        py: Python<'py>,
        positions: &Bound<'py, PyAny>,
        faces: &Bound<'py, PyAny>,
        normals: Option<&Bound<'py, PyAny>>,
        colors: Option<&Bound<'py, PyAny>>,
        vertex_properties: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Mesh> {
        let np = py.import("numpy")?;
        let positions = contiguous(positions, "float32")?;
        let shape: Vec<usize> = positions.getattr("shape")?.extract()?;
        if shape.len() != 2 || shape[1] != 3 {
            return Err(PyValueError::new_err(format!(
                "positions must be (N, 3), not {shape:?}"
            )));
        }
        let n = shape[0];
        let f = np.call_method1("asarray", (faces,))?;
        let kind: String = f.getattr("dtype")?.getattr("kind")?.extract()?;
        let fshape: Vec<usize> = f.getattr("shape")?.extract()?;
        let empty = fshape.iter().product::<usize>() == 0;
        if kind != "i" && kind != "u" && !empty {
            return Err(PyTypeError::new_err(format!(
                "faces must be integers, not dtype kind {kind:?}"
            )));
        }
        let f = if empty {
            np.call_method1("zeros", ((0, 3), "uint32"))?
        } else {
            f
        };
        let fshape: Vec<usize> = f.getattr("shape")?.extract()?;
        if fshape.len() != 2 || fshape[1] != 3 {
            return Err(PyValueError::new_err(format!(
                "faces must be (F, 3), not {fshape:?}"
            )));
        }
        if fshape[0] > 0 {
            let lo: i128 = f.call_method0("min")?.extract()?;
            let hi: i128 = f.call_method0("max")?.extract()?;
            if lo < 0 || hi >= n as i128 {
                let bad = if lo < 0 { lo } else { hi };
                return Err(PyIndexError::new_err(format!(
                    "face index {bad} is out of range: the mesh has {n} vertices"
                )));
            }
        }
        // Arrays of the caller's that already are contiguous float32 / uint32
        // are kept (read-only views of them), not copied.
        let keep = |a: Bound<'py, PyAny>| -> PyResult<Bound<'py, PyAny>> {
            let v = a.call_method0("view")?;
            read_only(&v)?;
            Ok(v)
        };
        let positions = keep(positions)?.cast_into::<PyArray2<f32>>()?;
        let faces = keep(contiguous(&f, "uint32")?)?.cast_into::<PyArray2<u32>>()?;
        let mut mesh = Mesh::bare(py, positions.unbind(), faces.unbind());
        if let Some(a) = normals {
            let a = contiguous(a, "float32")?;
            let s: Vec<usize> = a.getattr("shape")?.extract()?;
            if s != [n, 3] {
                return Err(PyValueError::new_err(format!(
                    "normals must be (N, 3) = ({n}, 3), not {s:?}"
                )));
            }
            mesh.normals = Some(keep(a)?.cast_into::<PyArray2<f32>>()?.unbind());
        }
        if let Some(a) = colors {
            // Fractions (any float dtype) or 0..255 integers, checked and
            // made bytes by `meshlight._colour_bytes`: nothing wraps.
            let a = py
                .import("meshlight")?
                .getattr("_colour_bytes")?
                .call1((a,))?;
            let a = contiguous(&a, "uint8")?;
            let s: Vec<usize> = a.getattr("shape")?.extract()?;
            let a = match s.as_slice() {
                [rows, 4] if *rows == n => a,
                [rows, 3] if *rows == n => {
                    // Opaque: alpha 255 after each RGB.
                    let alpha = np.call_method1("full", ((n, 1), 255u8, "uint8"))?;
                    np.call_method1("hstack", ((a, alpha),))?
                }
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "colors must be (N, 3) or (N, 4) with N = {n}, not {s:?}"
                    )));
                }
            };
            mesh.colors = Some(keep(a)?.cast_into::<PyArray2<u8>>()?.unbind());
        }
        if let Some(props) = vertex_properties {
            let out = PyDict::new(py);
            for (name, a) in props.iter() {
                let name: String = name.extract()?;
                if name.is_empty() || name.chars().any(char::is_whitespace) {
                    return Err(PyValueError::new_err(format!(
                        "vertex property name {name:?} must be one word"
                    )));
                }
                if matches!(
                    name.as_str(),
                    "x" | "y" | "z" | "nx" | "ny" | "nz" | "red" | "green" | "blue" | "alpha"
                ) {
                    return Err(PyValueError::new_err(format!(
                        "vertex property {name:?} is one of positions, normals or colors: pass it there"
                    )));
                }
                let a = np.call_method1("ascontiguousarray", (a,))?;
                let kind: String = a.getattr("dtype")?.getattr("kind")?.extract()?;
                if !matches!(kind.as_str(), "i" | "u" | "f" | "b") {
                    return Err(PyTypeError::new_err(format!(
                        "vertex property {name:?} must be numeric, not dtype kind {kind:?}"
                    )));
                }
                let s: Vec<usize> = a.getattr("shape")?.extract()?;
                if s.is_empty() || s.len() > 2 || s[0] != n {
                    return Err(PyValueError::new_err(format!(
                        "vertex property {name:?} must have one row per vertex ({n}), not shape {s:?}"
                    )));
                }
                out.set_item(name, keep(a)?)?;
            }
            mesh.vertex = out.unbind();
        }
        Ok(mesh)
    }

    /// Pickling (Dask, Ray, multiprocessing): the arrays and what the file
    /// said, rebuilt by `meshlight._meshlight._restore_mesh`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let restore = py
            .import("meshlight._meshlight")?
            .getattr("_restore_mesh")?;
        let opt = |a: &Option<Py<PyArray2<f32>>>| a.as_ref().map(|a| a.clone_ref(py).into_any());
        let opt8 = |a: &Option<Py<PyArray2<u8>>>| a.as_ref().map(|a| a.clone_ref(py).into_any());
        let arrays = (
            self.positions.clone_ref(py),
            self.faces.clone_ref(py),
            self.polygons(py),
            opt(&self.normals),
            opt8(&self.colors),
            opt(&self.uvs),
            opt8(&self.face_colors),
        );
        let rest = (
            self.vertex.clone_ref(py),
            self.face.clone_ref(py),
            self.others.clone_ref(py),
        );
        let said = (
            self.comments.clone(),
            self.obj_info.clone(),
            self.header.clone(),
            self.format.clone(),
            self._source(py),
            self.stamp,
        );
        // The textures' images and lists as bytes (a worker of a batch
        // draws them as this process does).
        let t = &self.textures;
        let textures = (
            t.images
                .iter()
                .map(|i| {
                    (
                        i.name.clone(),
                        i.width,
                        i.height,
                        PyBytes::new(py, &i.rgba),
                        i.v_up,
                    )
                })
                .collect::<Vec<_>>(),
            t.per_face
                .as_ref()
                .map(|p| PyBytes::new(py, bytemuck::cast_slice(p))),
            t.corner_uvs
                .as_ref()
                .map(|c| PyBytes::new(py, bytemuck::cast_slice(c))),
        );
        let args = (arrays, rest, said, textures).into_pyobject(py)?.into_any();
        Ok((restore, args))
    }

    /// A notebook shows the mesh: the default scene at 480 x 360.
    fn _repr_png_<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        crate::render::render_png(
            py,
            self,
            None,
            None,
            Some(r#"{"width": 480, "height": 360}"#),
        )
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let f = self.faces.bind(py).shape()[0];
        if self.is_gaussians(py).unwrap_or(false) {
            format!(
                "<meshlight.Mesh: {} splats (gaussians)>",
                self.vertex_count(py)
            )
        } else if f == 0 {
            format!("<meshlight.Mesh: {} points>", self.vertex_count(py))
        } else {
            format!(
                "<meshlight.Mesh: {} vertices, {f} triangles>",
                self.vertex_count(py),
            )
        }
    }
}

/// A file's size and modification time (ns).
fn stamp_of(path: &std::path::Path) -> Option<(u64, u128)> {
    let m = std::fs::metadata(path).ok()?;
    let t = m
        .modified()
        .ok()?
        .duration_since(std::time::UNIX_EPOCH)
        .ok()?;
    Some((m.len(), t.as_nanos()))
}

/// The header's text: the bytes up to and including the `end_header` line.
fn header_text(bytes: &[u8]) -> Option<String> {
    let at = bytes.windows(10).position(|w| w == b"end_header")?;
    let end = bytes[at..]
        .iter()
        .position(|&b| b == b'\n')
        .map_or(bytes.len(), |k| at + k + 1);
    Some(String::from_utf8_lossy(&bytes[..end]).into_owned())
}

/// A compressed (PlayCanvas) splat scene decoded, as splat-transform
/// reads it, into the bytes of an uncompressed one; `None` for any other
/// file.
fn decoded_splats(
    py: Python<'_>,
    bytes: &[u8],
    opts: &ReadOptions<'_>,
    name: Option<&str>,
) -> PyResult<Option<Vec<u8>>> {
    let Ok((header, _)) = meshlight_ply::read_header(bytes, opts) else {
        // The mesh reader says what is wrong with it.
        return Ok(None);
    };
    if !meshlight_splat::compressed::is_compressed(&header.elements) {
        return Ok(None);
    }
    let named = |e: meshlight_ply::Error| match name {
        Some(n) => e.with_path(n),
        None => e,
    };
    let decoded = compute(
        py,
        None,
        || -> Result<Vec<u8>, Result<meshlight_ply::Error, String>> {
            let data = meshlight_ply::read(bytes, opts).map_err(Ok)?;
            let comments = data.header.comments.clone();
            let ply = meshlight_splat::compressed::decompress(data)
                .map_err(|e| Err(e.to_string()))?
                .into_ply(comments);
            let mut out = Vec::new();
            meshlight_ply::write(&ply, meshlight_ply::Format::BinaryLittleEndian, &mut out)
                .map_err(Ok)?;
            Ok(out)
        },
    )?;
    match decoded {
        Ok(b) => Ok(Some(b)),
        Err(Ok(e)) => Err(ply_error(py, &named(e))),
        Err(Err(m)) => Err(PyValueError::new_err(match name {
            Some(n) => format!("{n}: {m}"),
            None => m,
        })),
    }
}

/// Reads PLY bytes into a mesh: the arrays are the reader's buffers. A
/// compressed splat scene is decoded first: its mesh is the scene's
/// standard columns (`vertex["f_dc_0"]`, ...), its header the decoded one.
fn read_bytes(py: Python<'_>, bytes: &[u8], strict: bool, name: Option<&str>) -> PyResult<Mesh> {
    let opts = ReadOptions::new().with_strict(strict);
    let decoded = decoded_splats(py, bytes, &opts, name)?;
    let bytes = decoded.as_deref().unwrap_or(bytes);
    let file_format = meshlight_formats::detect(bytes, name);
    if file_format != meshlight_formats::Format::Ply {
        return read_foreign(py, bytes, &opts, name, file_format);
    }
    let read = compute(py, None, || {
        let (header, mut ply, rest, warnings) = meshlight_ply::read_mesh_with_rest(bytes, &opts)?;
        // A `comment TextureFile`'s image, read beside the file.
        let beside = name.map(|n| meshlight_formats::beside(std::path::Path::new(n)));
        let nothing = meshlight_formats::no_side_files;
        let side: meshlight_formats::SideFiles<'_> = match &beside {
            Some(b) => b,
            None => &nothing,
        };
        let texture_notes =
            meshlight_formats::read_ply_textures(&header, &mut ply, rest.face.as_ref(), side);
        // A triangle file's faces are its index buffer, moved (with any
        // strips' triangles after them); polygons are tessellated as render
        // tessellates them, in the file's vertex numbers.
        let triangles = match &mut ply.faces {
            Faces::Triangles { indices } => {
                let mut t = std::mem::take(indices);
                t.extend(ply.strip_triangles.iter().flatten());
                t
            }
            Faces::Polygons { .. } => tessellated(&ply),
        };
        Ok::<_, meshlight_ply::Error>((header, ply, rest, warnings, triangles, texture_notes))
    })?;
    let read = match read {
        Ok(r) => r,
        Err(e) => {
            let e = match name {
                Some(n) => e.with_path(n),
                None => e,
            };
            return Err(ply_error(py, &e));
        }
    };
    let (header, ply, rest, warnings, triangles, texture_notes) = read;
    let mut mesh = mesh_of(py, bytes, (header, ply, rest, warnings, triangles))?;
    mesh.warnings.extend(
        texture_notes
            .into_iter()
            .map(|n| ("FormatNote".to_owned(), n, None, 0, 1)),
    );
    Ok(mesh)
}

/// What a reader gives, for [`mesh_of`]: the header, the mesh view, the
/// rest of the file, the warnings and the triangles.
type Read = (
    meshlight_ply::Header,
    PlyMesh,
    meshlight_ply::MeshRest,
    Vec<meshlight_ply::Warning>,
    Vec<u32>,
);

/// Reads an OBJ, STL or OFF file (`name` is its path, for the files it
/// names beside itself); its notes become the mesh's warnings.
fn read_foreign(
    py: Python<'_>,
    bytes: &[u8],
    opts: &ReadOptions<'_>,
    name: Option<&str>,
    format: meshlight_formats::Format,
) -> PyResult<Mesh> {
    let read = compute(py, None, || {
        let nothing = meshlight_formats::no_side_files;
        let beside = name.map(|n| meshlight_formats::beside(std::path::Path::new(n)));
        let side: meshlight_formats::SideFiles<'_> = match &beside {
            Some(b) => b,
            None => &nothing,
        };
        let mut l = meshlight_formats::read_mesh(bytes, name, side, opts)?;
        let triangles = match &mut l.mesh.faces {
            Faces::Triangles { indices } => std::mem::take(indices),
            Faces::Polygons { .. } => tessellated(&l.mesh),
        };
        Ok::<_, meshlight_formats::Error>((l, triangles))
    })?;
    let (mut l, triangles) = match read {
        Ok(r) => r,
        Err(meshlight_formats::Error::Ply(e)) => return Err(ply_error(py, &e)),
        Err(meshlight_formats::Error::Foreign(e)) => return Err(crate::format_error(py, &e)),
    };
    let notes = std::mem::take(&mut l.notes);
    let left_out = std::mem::take(&mut l.left_out);
    let mut mesh = mesh_of(
        py,
        bytes,
        (
            l.header,
            l.mesh,
            meshlight_ply::MeshRest::default(),
            l.warnings,
            triangles,
        ),
    )?;
    mesh.header = None;
    mesh.file_format = format.name();
    mesh.warnings.extend(
        notes
            .into_iter()
            .map(|n| ("FormatNote".to_owned(), n, None, 0, 1)),
    );
    mesh.warnings.extend(
        left_out
            .into_iter()
            .map(|n| ("LeftOut".to_owned(), n, None, 0, 1)),
    );
    Ok(mesh)
}

/// The Python mesh of what a reader gave: its arrays are the reader's
/// buffers.
fn mesh_of(py: Python<'_>, bytes: &[u8], read: Read) -> PyResult<Mesh> {
    let (header, ply, rest, warnings, triangles) = read;
    let PlyMesh {
        positions,
        normals,
        colors,
        uvs,
        faces,
        face_colors,
        strip_triangles,
        textures,
    } = ply;
    // Rows of N values as one flat buffer: the same allocation, no copy.
    let flat = |v: Vec<[f32; 3]>| bytemuck::allocation::cast_vec::<[f32; 3], f32>(v);
    let flat4 = |v: Vec<[u8; 4]>| bytemuck::allocation::cast_vec::<[u8; 4], u8>(v);
    let polygons = match faces {
        Faces::Triangles { .. } => None,
        Faces::Polygons {
            mut offsets,
            mut indices,
        } => {
            // Strips' triangles follow the polygons, as render takes them.
            for t in &strip_triangles {
                indices.extend_from_slice(t);
                offsets.push(indices.len() as u32);
            }
            Some((
                offsets.into_pyarray(py).into_any().unbind(),
                indices.into_pyarray(py).into_any().unbind(),
            ))
        }
    };
    let dict_of = |e: Option<meshlight_ply::ElementData>| -> PyResult<Py<PyDict>> {
        match e {
            Some(e) => Ok(element_dict(py, e)?.unbind()),
            None => Ok(PyDict::new(py).unbind()),
        }
    };
    let others = PyDict::new(py);
    for e in rest.others {
        let name = e.def.name.clone();
        others.set_item(name, element_dict(py, e)?)?;
    }
    let mut mesh = Mesh::bare(
        py,
        owned(py, flat(positions), 3)?.unbind(),
        owned(py, triangles, 3)?.unbind(),
    );
    mesh.polygons = polygons;
    mesh.normals = normals
        .map(|n| owned(py, flat(n), 3).map(Bound::unbind))
        .transpose()?;
    mesh.colors = colors
        .map(|c| owned(py, flat4(c), 4).map(Bound::unbind))
        .transpose()?;
    mesh.uvs = uvs
        .map(|u| {
            owned(py, bytemuck::allocation::cast_vec::<[f32; 2], f32>(u), 2).map(Bound::unbind)
        })
        .transpose()?;
    mesh.face_colors = face_colors
        .map(|c| owned(py, flat4(c), 4).map(Bound::unbind))
        .transpose()?;
    mesh.vertex = dict_of(rest.vertex)?;
    mesh.face = dict_of(rest.face)?;
    mesh.others = others.unbind();
    mesh.textures = textures;
    // The file's own values share the reader's buffers too.
    freeze(mesh.vertex.bind(py).as_any())?;
    freeze(mesh.face.bind(py).as_any())?;
    freeze(mesh.others.bind(py).as_any())?;
    if let Some((o, i)) = &mesh.polygons {
        freeze(o.bind(py))?;
        freeze(i.bind(py))?;
    }
    mesh.comments.clone_from(&header.comments);
    mesh.obj_info.clone_from(&header.obj_info);
    mesh.header = header_text(bytes);
    mesh.warnings = warnings
        .iter()
        .map(|w| {
            (
                variant_name(&format!("{:?}", w.kind)),
                w.kind.to_string(),
                w.location.line,
                w.location.offset,
                w.occurrences,
            )
        })
        .collect();
    mesh.format = header.format.keyword().to_owned();
    Ok(mesh)
}

/// The file's faces as triangles, with the file's vertex numbers: the
/// tessellation `render` uses (fans, ear clipping, degenerate faces
/// dropped), of the vertices with a finite position.
fn tessellated(ply: &PlyMesh) -> Vec<u32> {
    let copy = PlyMesh {
        positions: ply.positions.clone(),
        normals: None,
        colors: None,
        uvs: None,
        faces: ply.faces.clone(),
        strip_triangles: ply.strip_triangles.clone(),
        face_colors: None,
        textures: meshlight_ply::Textures::default(),
    };
    let Ok((poly, skipped)) = PolyMesh::from_ply_skipping_non_finite(copy) else {
        return Vec::new();
    };
    let (tri, _) = meshlight_mesh::tessellate(poly);
    match skipped.kept {
        // Back to the file's numbering.
        Some(kept) => tri.indices.iter().map(|&i| kept[i as usize]).collect(),
        None => tri.indices,
    }
}

/// `read(path_or_bytes, *, strict=False)`.
#[pyfunction]
#[pyo3(signature = (source, *, strict = false))]
pub fn read(py: Python<'_>, source: &Bound<'_, PyAny>, strict: bool) -> PyResult<Mesh> {
    if let Ok(b) = source.cast::<PyBytes>() {
        let mut mesh = read_bytes(py, b.as_bytes(), strict, None)?;
        if mesh.file_format == "PLY" {
            mesh.source = Some(b.clone().into_any().unbind());
        }
        return Ok(mesh);
    }
    let path: PathBuf = source
        .extract()
        .map_err(|_| PyTypeError::new_err("read() takes a path (str or PathLike) or bytes"))?;
    let stamp = stamp_of(&path);
    let file = meshlight_ply::FileBytes::open(&path).map_err(|e| os_error(&e))?;
    let name = path.display().to_string();
    let mut mesh = read_bytes(py, &file, strict, Some(&name))?;
    // A PLY's elements are read again from the file when asked for; another
    // format's are those of its mesh view.
    if mesh.file_format == "PLY" {
        mesh.source = Some(
            PyString::new(py, &path.to_string_lossy())
                .into_any()
                .unbind(),
        );
        mesh.stamp = stamp;
    }
    Ok(mesh)
}

/// The mesh as the pipeline's PLY mesh (its arrays copied: the pipeline
/// consumes what it prepares).
pub fn to_ply(py: Python<'_>, mesh: &Mesh) -> PyResult<PlyMesh> {
    let rows3 = |a: &Py<PyArray2<f32>>| -> PyResult<Vec<[f32; 3]>> {
        let r: PyReadonlyArray2<'_, f32> = a.bind(py).readonly();
        Ok(bytemuck::cast_slice(r.as_slice()?).to_vec())
    };
    let rows4 = |a: &Py<PyArray2<u8>>| -> PyResult<Vec<[u8; 4]>> {
        let r: PyReadonlyArray2<'_, u8> = a.bind(py).readonly();
        Ok(bytemuck::cast_slice(r.as_slice()?).to_vec())
    };
    let faces = match &mesh.polygons {
        Some((o, i)) => Faces::Polygons {
            offsets: o.bind(py).extract::<Vec<u32>>()?,
            indices: i.bind(py).extract::<Vec<u32>>()?,
        },
        None => {
            let f: PyReadonlyArray2<'_, u32> = mesh.faces.bind(py).readonly();
            Faces::Triangles {
                indices: f.as_slice()?.to_vec(),
            }
        }
    };
    // The arrays may have been changed since the mesh was made (a caller's
    // own array kept by `from_arrays`): every index is checked again here,
    // where the pipeline takes them, so a forged one is an error.
    let n = mesh.positions.bind(py).shape()[0];
    let (all, rows): (&[u32], Option<&[u32]>) = match &faces {
        Faces::Triangles { indices } => (indices, None),
        Faces::Polygons { offsets, indices } => (indices, Some(offsets)),
    };
    if let Some(k) = all.iter().position(|&i| i as usize >= n) {
        let row = rows.map_or(k / 3, |o| {
            o.partition_point(|&x| x as usize <= k).saturating_sub(1)
        });
        return Err(PyIndexError::new_err(format!(
            "face row {row} refers to vertex {}, but the mesh has {n} vertices",
            all[k]
        )));
    }
    let face_rows = faces.len();
    Ok(PlyMesh {
        positions: rows3(&mesh.positions)?,
        normals: mesh.normals.as_ref().map(rows3).transpose()?,
        colors: mesh.colors.as_ref().map(rows4).transpose()?,
        uvs: mesh
            .uvs
            .as_ref()
            .map(|u| -> PyResult<Vec<[f32; 2]>> {
                let r: PyReadonlyArray2<'_, f32> = u.bind(py).readonly();
                Ok(bytemuck::cast_slice(r.as_slice()?).to_vec())
            })
            .transpose()?,
        faces,
        strip_triangles: Vec::new(),
        // Face colours follow the file's faces; a mesh whose polygons were
        // dropped has triangles of its own, and none.
        face_colors: mesh
            .face_colors
            .as_ref()
            .map(rows4)
            .transpose()?
            .filter(|c| c.len() == face_rows),
        // PolyMesh::from_ply drops a per-face list that no longer fits.
        textures: mesh.textures.clone(),
    })
}

/// Rows of a dict's arrays (`meshlight._take_rows`), for properties that
/// follow vertices or faces that were dropped or split.
fn take_rows(py: Python<'_>, d: &Py<PyDict>, rows: Option<Vec<u32>>) -> PyResult<Py<PyDict>> {
    match rows {
        None => Ok(d.clone_ref(py)),
        Some(rows) => Ok(py
            .import("meshlight")?
            .getattr("_take_rows")?
            .call1((d.bind(py), rows.into_pyarray(py)))?
            .cast_into::<PyDict>()?
            .unbind()),
    }
}

/// `vertex_normals(mesh, weighting="area", crease=None)`: a new mesh with
/// computed normals. A crease splits vertices; the vertex properties follow
/// (a split vertex copies its source's values).
#[pyfunction]
#[pyo3(signature = (mesh, weighting = "area", crease = None))]
pub fn vertex_normals(
    py: Python<'_>,
    mesh: &Mesh,
    weighting: &str,
    crease: Option<f32>,
) -> PyResult<Mesh> {
    let w = match weighting {
        "area" => meshlight_mesh::NormalWeighting::Area,
        "angle" => meshlight_mesh::NormalWeighting::Angle,
        "uniform" => meshlight_mesh::NormalWeighting::Uniform,
        other => {
            return Err(PyValueError::new_err(format!(
                "weighting must be \"area\", \"angle\" or \"uniform\", not {other:?}"
            )));
        }
    };
    if let Some(c) = crease
        && !(0.0..=180.0).contains(&c)
    {
        return Err(PyValueError::new_err(format!(
            "crease must be 0 to 180 degrees, not {c}"
        )));
    }
    let mut ply = to_ply(py, mesh)?;
    ply.normals = None;
    let made = compute(py, None, || -> Result<_, String> {
        let (mut poly, skipped) =
            PolyMesh::from_ply_skipping_non_finite(ply).map_err(|e| e.to_string())?;
        let kept_vertices = poly.positions().len();
        let mut split_sources = None;
        match crease.filter(|&c| c < 180.0) {
            None => {
                let n = meshlight_mesh::vertex_normals(poly.positions(), poly.faces(), w);
                poly.attributes.normals = Some(n.normals);
            }
            Some(c) => {
                let creased = meshlight_mesh::crease_normals(poly.positions(), poly.faces(), w, c);
                split_sources = Some(creased.new_vertex_sources.clone());
                poly = poly.split(creased);
            }
        }
        // Each vertex's row in the input, when they differ.
        let rows = match (&skipped.kept, &split_sources) {
            (None, None) => None,
            (kept, split) => {
                let new = split.as_deref().unwrap_or(&[]);
                let at = |i: u32| kept.as_ref().map_or(i, |k| k[i as usize]);
                Some(
                    (0..kept_vertices as u32)
                        .chain(new.iter().copied())
                        .map(at)
                        .collect::<Vec<u32>>(),
                )
            }
        };
        let tri = poly_triangles(&poly).map_err(|e| e.to_string())?;
        Ok((poly, tri, rows, skipped.kept_faces))
    })?;
    let (mut poly, triangles, rows, kept_faces) = made.map_err(PyValueError::new_err)?;
    // The textures follow the faces (their list was renumbered with them);
    // per-corner uvs became per-vertex ones when the mesh was built.
    let textures = std::mem::take(&mut poly.textures);
    let (positions, offsets, indices, attributes) = poly.into_parts();
    let v3 = |v: Vec<glam::Vec3>| bytemuck::allocation::cast_vec::<glam::Vec3, f32>(v);
    let mut out = Mesh::bare(
        py,
        owned(py, v3(positions), 3)?.unbind(),
        owned(py, triangles, 3)?.unbind(),
    );
    out.polygons = offsets.map(|o| {
        (
            o.into_pyarray(py).into_any().unbind(),
            indices.into_pyarray(py).into_any().unbind(),
        )
    });
    if let Some((o, i)) = &out.polygons {
        freeze(o.bind(py))?;
        freeze(i.bind(py))?;
    }
    out.normals = attributes
        .normals
        .map(|n| owned(py, v3(n), 3).map(Bound::unbind))
        .transpose()?;
    out.colors = attributes
        .colors
        .map(|c| owned(py, bytemuck::allocation::cast_vec::<[u8; 4], u8>(c), 4).map(Bound::unbind))
        .transpose()?;
    out.uvs = attributes
        .uvs
        .map(|u| {
            owned(py, bytemuck::allocation::cast_vec::<glam::Vec2, f32>(u), 2).map(Bound::unbind)
        })
        .transpose()?;
    out.vertex = take_rows(py, &mesh.vertex, rows)?;
    out.face = take_rows(py, &mesh.face, kept_faces.clone())?;
    freeze(out.vertex.bind(py).as_any())?;
    freeze(out.face.bind(py).as_any())?;
    // Face colours follow the kept faces, as the face properties do.
    out.face_colors = match (&mesh.face_colors, kept_faces) {
        (None, _) => None,
        (Some(fc), None) => Some(fc.clone_ref(py)),
        (Some(fc), Some(rows)) => Some(
            fc.bind(py)
                .call_method1("take", (rows.into_pyarray(py), 0))?
                .cast_into::<PyArray2<u8>>()?
                .unbind(),
        ),
    };
    out.textures = textures;
    out.others = mesh.others.clone_ref(py);
    out.comments.clone_from(&mesh.comments);
    out.obj_info.clone_from(&mesh.obj_info);
    out.header.clone_from(&mesh.header);
    out.format.clone_from(&mesh.format);
    Ok(out)
}

/// The triangles of a polygon mesh, tessellated as `render` does.
fn poly_triangles(poly: &PolyMesh) -> Result<Vec<u32>, meshlight_mesh::MeshError> {
    if poly.face_offsets().is_none() {
        return Ok(poly.face_indices().to_vec());
    }
    let faces = PolyMesh::from_buffers(
        poly.positions().to_vec(),
        poly.face_offsets().map_or_else(Vec::new, <[u32]>::to_vec),
        poly.face_indices().to_vec(),
        meshlight_mesh::VertexAttributes::default(),
    )?;
    Ok(meshlight_mesh::tessellate(faces).0.indices)
}

/// `estimate_normals(mesh, neighbours=16, radius=None, viewpoint=None)`:
/// the same mesh with normals estimated from each point's neighbours (PCA,
/// consistently oriented; see `meshlight convert --normals estimate`). A
/// point with a non-finite position gets a NaN normal and is no one's
/// neighbour.
#[pyfunction]
#[pyo3(signature = (mesh, neighbours = 16, radius = None, viewpoint = None))]
pub fn estimate_normals(
    py: Python<'_>,
    mesh: &Mesh,
    neighbours: usize,
    radius: Option<f32>,
    viewpoint: Option<[f32; 3]>,
) -> PyResult<Mesh> {
    if neighbours < 3 {
        return Err(PyValueError::new_err(format!(
            "neighbours must be at least 3, not {neighbours}"
        )));
    }
    if let Some(r) = radius
        && !(r > 0.0 && r.is_finite())
    {
        return Err(PyValueError::new_err(format!(
            "radius must be a positive length, not {r}"
        )));
    }
    let opts = meshlight_mesh::EstimateOptions {
        neighbours,
        radius,
        viewpoint: viewpoint.map(glam::Vec3::from_array),
    };
    let positions: PyReadonlyArray2<'_, f32> = mesh.positions.bind(py).readonly();
    let rows: &[[f32; 3]] = bytemuck::cast_slice(positions.as_slice()?);
    let normals = compute(py, None, || {
        let finite: Vec<u32> = (0..rows.len() as u32)
            .filter(|&i| rows[i as usize].iter().all(|c| c.is_finite()))
            .collect();
        let all = finite.len() == rows.len();
        let points: Vec<glam::Vec3> = if all {
            rows.iter().map(|p| glam::Vec3::from_array(*p)).collect()
        } else {
            finite
                .iter()
                .map(|&i| glam::Vec3::from_array(rows[i as usize]))
                .collect()
        };
        let est = meshlight_mesh::estimate_normals(&points, &opts).normals;
        if all {
            bytemuck::allocation::cast_vec::<glam::Vec3, f32>(est)
        } else {
            let mut out = vec![f32::NAN; rows.len() * 3];
            for (&i, n) in finite.iter().zip(est) {
                out[3 * i as usize..3 * i as usize + 3].copy_from_slice(&n.to_array());
            }
            out
        }
    })?;
    drop(positions);
    let normals = owned(py, normals, 3)?.unbind();
    Ok(mesh.with_normals(py, normals))
}

/// A numpy array of `a` in `dtype`, C-contiguous (copied only when it is
/// not already so).
fn contiguous<'py>(a: &Bound<'py, PyAny>, dtype: &str) -> PyResult<Bound<'py, PyAny>> {
    let py = a.py();
    let np = py.import("numpy")?;
    let kw = PyDict::new(py);
    kw.set_item("dtype", np.getattr(dtype)?)?;
    np.call_method("ascontiguousarray", (a,), Some(&kw))
}

type Arrays<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray2<u32>>,
    Option<(Py<PyAny>, Py<PyAny>)>,
    Option<Bound<'py, PyArray2<f32>>>,
    Option<Bound<'py, PyArray2<u8>>>,
    Option<Bound<'py, PyArray2<f32>>>,
    Option<Bound<'py, PyArray2<u8>>>,
);
/// A mesh's textures in a pickle: each image's (name, width, height, RGBA
/// bytes, v_up), then the per-face texture numbers and the per-corner uvs
/// as raw little-endian bytes.
type PickledTextures<'py> = (
    Vec<(String, u32, u32, Bound<'py, PyBytes>, bool)>,
    Option<Bound<'py, PyBytes>>,
    Option<Bound<'py, PyBytes>>,
);
type Said = (
    Vec<String>,
    Vec<String>,
    Option<String>,
    String,
    Option<Py<PyAny>>,
    Option<(u64, u128)>,
);

/// Rebuilds a pickled mesh (see `Mesh.__reduce__`); the arrays are made
/// read-only again.
#[pyfunction]
#[pyo3(signature = (arrays, rest, said, textures = None))]
pub fn _restore_mesh<'py>(
    py: Python<'py>,
    arrays: Arrays<'py>,
    rest: (Py<PyDict>, Py<PyDict>, Py<PyDict>),
    said: Said,
    textures: Option<PickledTextures<'py>>,
) -> PyResult<Mesh> {
    let (positions, faces, polygons, normals, colors, uvs, face_colors) = arrays;
    read_only(positions.as_any())?;
    read_only(faces.as_any())?;
    for a in [normals.as_ref(), uvs.as_ref()].into_iter().flatten() {
        read_only(a.as_any())?;
    }
    for a in [colors.as_ref(), face_colors.as_ref()]
        .into_iter()
        .flatten()
    {
        read_only(a.as_any())?;
    }
    let mut mesh = Mesh::bare(py, positions.unbind(), faces.unbind());
    mesh.polygons = polygons;
    mesh.normals = normals.map(Bound::unbind);
    mesh.colors = colors.map(Bound::unbind);
    mesh.uvs = uvs.map(Bound::unbind);
    mesh.face_colors = face_colors.map(Bound::unbind);
    (mesh.vertex, mesh.face, mesh.others) = rest;
    let (comments, obj_info, header, format, source, stamp) = said;
    mesh.comments = comments;
    mesh.obj_info = obj_info;
    mesh.header = header;
    mesh.format = format;
    mesh.source = source;
    mesh.stamp = stamp;
    if let Some((images, per_face, corner_uvs)) = textures {
        let mut images_out = Vec::with_capacity(images.len());
        for (name, width, height, rgba, v_up) in images {
            let rgba = rgba.as_bytes().to_vec();
            if rgba.len() as u64 != 4 * u64::from(width) * u64::from(height) {
                return Err(PyValueError::new_err(format!(
                    "texture {name:?}: {} bytes for {width} x {height} texels",
                    rgba.len()
                )));
            }
            images_out.push(std::sync::Arc::new(meshlight_ply::TextureImage {
                name,
                width,
                height,
                rgba,
                v_up,
            }));
        }
        mesh.textures = meshlight_ply::Textures {
            images: images_out,
            per_face: per_face.map(|b| bytemuck::pod_collect_to_vec(b.as_bytes())),
            corner_uvs: corner_uvs.map(|b| bytemuck::pod_collect_to_vec(b.as_bytes())),
        };
    }
    Ok(mesh)
}
