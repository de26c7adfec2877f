//! # meshlight-py
//!
//! The Python module `meshlight._meshlight`, wrapped by the `meshlight`
//! package (crates/meshlight-py/python): PLY files read into numpy arrays
//! that own the Rust buffers (moved, never copied), and headless rendering
//! through the same pipeline as `meshlight render`, so the same scene gives
//! the same bytes. Every call that reads or renders releases the GIL.
//!
//! It stays a layer on top: the core crates know nothing of Python.

use std::path::PathBuf;

use meshlight_mesh::PolyMesh;
use meshlight_pipeline::{PipelineError, Timings};
use meshlight_ply::{Faces, PlyMesh, ReadOptions};
use meshlight_scene::Scene;
use numpy::{
    IntoPyArray, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyIndexError, PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};

pyo3::create_exception!(
    meshlight,
    PlyError,
    PyValueError,
    "A PLY file that cannot be read: `kind`, `line`, `byte_offset`, `element`, `property`."
);

/// A PLY error as a [`PlyError`] with its place as attributes.
fn ply_error(py: Python<'_>, e: &meshlight_ply::Error) -> PyErr {
    let err = PlyError::new_err(e.to_string());
    let value = err.value(py);
    let kind = format!("{:?}", e.kind);
    let kind = kind
        .split(|c: char| !c.is_alphanumeric())
        .next()
        .unwrap_or("")
        .to_owned();
    let l = &e.location;
    let _ = value.setattr("kind", kind);
    let _ = value.setattr("line", l.line);
    let _ = value.setattr("byte_offset", l.offset);
    let _ = value.setattr("element", l.element.clone());
    let _ = value.setattr("row", l.row);
    let _ = value.setattr("property", l.property.clone());
    err
}

fn pipeline_error(py: Python<'_>, e: PipelineError) -> PyErr {
    match e {
        PipelineError::Ply(p) => ply_error(py, &p),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// A read-only numpy array that owns `data` (moved, not copied), shaped
/// (rows, cols).
fn owned<'py, T: numpy::Element>(
    py: Python<'py>,
    data: Vec<T>,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    let rows = data.len() / cols.max(1);
    let a = data.into_pyarray(py).reshape([rows, cols])?;
    read_only(a.as_any())?;
    Ok(a)
}

/// Marks a numpy array read-only (`a.setflags(write=False)`).
fn read_only(a: &Bound<'_, PyAny>) -> PyResult<()> {
    let kw = PyDict::new(a.py());
    kw.set_item("write", false)?;
    a.call_method("setflags", (), Some(&kw))?;
    Ok(())
}

/// A mesh: its arrays, and what the file said.
#[pyclass(module = "meshlight._meshlight", frozen)]
struct Mesh {
    /// (N, 3) float32.
    #[pyo3(get)]
    positions: Py<PyArray2<f32>>,
    /// (F, 3) uint32 triangles (polygons tessellated).
    #[pyo3(get)]
    faces: Py<PyArray2<u32>>,
    /// (offsets, indices) of the file's polygons, when some face is not a
    /// triangle.
    polygons: Option<(Py<PyAny>, Py<PyAny>)>,
    #[pyo3(get)]
    normals: Option<Py<PyArray2<f32>>>,
    /// (N, 4) uint8.
    #[pyo3(get)]
    colors: Option<Py<PyArray2<u8>>>,
    #[pyo3(get)]
    uvs: Option<Py<PyArray2<f32>>>,
    #[pyo3(get)]
    comments: Vec<String>,
    /// One dict per warning kind: message, line, byte_offset, occurrences.
    warnings: Vec<(String, Option<u64>, u64, u64)>,
    #[pyo3(get)]
    format: String,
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

    /// The reader's warnings: dicts with `message`, `line`, `byte_offset`
    /// and `occurrences`.
    #[getter]
    fn warnings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for (message, line, offset, n) in &self.warnings {
            let d = PyDict::new(py);
            d.set_item("message", message)?;
            d.set_item("line", line)?;
            d.set_item("byte_offset", offset)?;
            d.set_item("occurrences", n)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// `Mesh.from_arrays(positions, faces, normals=None, colors=None)`.
    #[staticmethod]
    #[pyo3(signature = (positions, faces, normals = None, colors = None))]
    fn from_arrays<'py>(
        py: Python<'py>,
        positions: &Bound<'py, PyAny>,
        faces: &Bound<'py, PyAny>,
        normals: Option<&Bound<'py, PyAny>>,
        colors: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Mesh> {
        from_arrays(py, positions, faces, normals, colors)
    }

    /// Pickling (Dask, Ray, multiprocessing): the arrays and what the file
    /// said, rebuilt by `meshlight._meshlight._restore_mesh`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let restore = py
            .import("meshlight._meshlight")?
            .getattr("_restore_mesh")?;
        let opt = |a: &Option<Py<PyArray2<f32>>>| a.as_ref().map(|a| a.clone_ref(py).into_any());
        let args = (
            self.positions.clone_ref(py),
            self.faces.clone_ref(py),
            self.polygons(py),
            opt(&self.normals),
            self.colors.as_ref().map(|a| a.clone_ref(py)),
            opt(&self.uvs),
            self.comments.clone(),
            self.format.clone(),
        )
            .into_pyobject(py)?
            .into_any();
        Ok((restore, args))
    }

    /// A notebook shows the mesh: the default scene at 480 x 360.
    fn _repr_png_<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        render_png(
            py,
            self,
            None,
            None,
            Some(r#"{"width": 480, "height": 360}"#),
        )
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "<meshlight.Mesh: {} vertices, {} triangles>",
            self.positions.bind(py).shape()[0],
            self.faces.bind(py).shape()[0]
        )
    }
}

/// Reads PLY bytes into a mesh: the arrays are the reader's buffers.
fn read_bytes(py: Python<'_>, bytes: &[u8], strict: bool, name: Option<&str>) -> PyResult<Mesh> {
    let opts = ReadOptions::new().with_strict(strict);
    let read = py.detach(|| {
        let (header, mut ply, warnings) = meshlight_ply::read_mesh(bytes, &opts)?;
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
        Ok::<_, meshlight_ply::Error>((header, ply, warnings, triangles))
    });
    let (header, ply, warnings, triangles) = match read {
        Ok(r) => r,
        Err(e) => {
            let e = match name {
                Some(n) => e.with_path(n),
                None => e,
            };
            return Err(ply_error(py, &e));
        }
    };
    let PlyMesh {
        positions,
        normals,
        colors,
        uvs,
        faces,
        ..
    } = ply;
    // Rows of N values as one flat buffer: the same allocation, no copy.
    let flat = |v: Vec<[f32; 3]>| bytemuck::allocation::cast_vec::<[f32; 3], f32>(v);
    let polygons = match faces {
        Faces::Triangles { .. } => None,
        Faces::Polygons { offsets, indices } => Some((
            offsets.into_pyarray(py).into_any().unbind(),
            indices.into_pyarray(py).into_any().unbind(),
        )),
    };
    Ok(Mesh {
        positions: owned(py, flat(positions), 3)?.unbind(),
        faces: owned(py, triangles, 3)?.unbind(),
        polygons,
        normals: normals
            .map(|n| owned(py, flat(n), 3).map(Bound::unbind))
            .transpose()?,
        colors: colors
            .map(|c| {
                owned(py, bytemuck::allocation::cast_vec::<[u8; 4], u8>(c), 4).map(Bound::unbind)
            })
            .transpose()?,
        uvs: uvs
            .map(|u| {
                owned(py, bytemuck::allocation::cast_vec::<[f32; 2], f32>(u), 2).map(Bound::unbind)
            })
            .transpose()?,
        comments: header.comments.clone(),
        warnings: warnings
            .iter()
            .map(|w| {
                (
                    w.kind.to_string(),
                    w.location.line,
                    w.location.offset,
                    w.occurrences,
                )
            })
            .collect(),
        format: header.format.keyword().to_owned(),
    })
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

/// A mesh from a polygon mesh (its buffers moved): the polygons kept, the
/// triangles tessellated from a copy of the faces.
fn mesh_from_poly(py: Python<'_>, poly: PolyMesh, comments: Vec<String>) -> PyResult<Mesh> {
    let triangles = py.detach(|| {
        let faces = PolyMesh::from_buffers(
            poly.positions().to_vec(),
            poly.face_offsets().map_or_else(
                || (0..=poly.face_count() as u32).map(|f| 3 * f).collect(),
                <[u32]>::to_vec,
            ),
            poly.face_indices().to_vec(),
            meshlight_mesh::VertexAttributes::default(),
        );
        faces.map(|f| meshlight_mesh::tessellate(f).0.indices)
    });
    let triangles = triangles.map_err(|e| PyValueError::new_err(e.to_string()))?;
    let (positions, offsets, indices, attributes) = poly.into_parts();
    let v3 =
        |v: Vec<glam::Vec3>| -> Vec<f32> { v.into_iter().flat_map(|p| p.to_array()).collect() };
    Ok(Mesh {
        positions: owned(py, v3(positions), 3)?.unbind(),
        faces: owned(py, triangles, 3)?.unbind(),
        polygons: offsets.map(|o| {
            (
                o.into_pyarray(py).into_any().unbind(),
                indices.into_pyarray(py).into_any().unbind(),
            )
        }),
        normals: attributes
            .normals
            .map(|n| owned(py, v3(n), 3).map(Bound::unbind))
            .transpose()?,
        colors: attributes
            .colors
            .map(|c| owned(py, c.into_iter().flatten().collect(), 4).map(Bound::unbind))
            .transpose()?,
        uvs: attributes
            .uvs
            .map(|u| {
                owned(py, u.into_iter().flat_map(|p| p.to_array()).collect(), 2).map(Bound::unbind)
            })
            .transpose()?,
        comments,
        warnings: Vec::new(),
        format: "binary_little_endian".into(),
    })
}

/// `meshlight.vertex_normals(mesh, weighting="area", crease=None)`.
#[pyfunction]
#[pyo3(signature = (mesh, weighting = "area", crease = None))]
fn vertex_normals(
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
    let poly = py.detach(|| -> Result<PolyMesh, String> {
        let (mut poly, _) =
            PolyMesh::from_ply_skipping_non_finite(ply).map_err(|e| e.to_string())?;
        match crease.filter(|&c| c < 180.0) {
            None => {
                let n = meshlight_mesh::vertex_normals(poly.positions(), poly.faces(), w);
                poly.attributes.normals = Some(n.normals);
                Ok(poly)
            }
            Some(c) => {
                let creased = meshlight_mesh::crease_normals(poly.positions(), poly.faces(), w, c);
                Ok(poly.split(creased))
            }
        }
    });
    let poly = poly.map_err(PyValueError::new_err)?;
    mesh_from_poly(py, poly, mesh.comments.clone())
}

/// `meshlight.read(path_or_bytes, *, strict=False)`.
#[pyfunction]
#[pyo3(signature = (source, *, strict = false))]
fn read(py: Python<'_>, source: &Bound<'_, PyAny>, strict: bool) -> PyResult<Mesh> {
    if let Ok(b) = source.cast::<PyBytes>() {
        return read_bytes(py, b.as_bytes(), strict, None);
    }
    let path: PathBuf = source
        .extract()
        .map_err(|_| PyTypeError::new_err("read() takes a path (str or PathLike) or bytes"))?;
    let file = meshlight_ply::FileBytes::open(&path)
        .map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))?;
    let name = path.display().to_string();
    read_bytes(py, &file, strict, Some(&name))
}

/// The mesh as the pipeline's PLY mesh (its arrays copied: the pipeline
/// consumes what it prepares).
fn to_ply(py: Python<'_>, mesh: &Mesh) -> PyResult<PlyMesh> {
    let rows3 = |a: &Py<PyArray2<f32>>| -> PyResult<Vec<[f32; 3]>> {
        let r: PyReadonlyArray2<'_, f32> = a.bind(py).readonly();
        let s = r.as_slice()?;
        Ok(s.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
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
    Ok(PlyMesh {
        positions: rows3(&mesh.positions)?,
        normals: mesh.normals.as_ref().map(rows3).transpose()?,
        colors: mesh
            .colors
            .as_ref()
            .map(|c| -> PyResult<Vec<[u8; 4]>> {
                let r: PyReadonlyArray2<'_, u8> = c.bind(py).readonly();
                Ok(r.as_slice()?
                    .chunks_exact(4)
                    .map(|c| [c[0], c[1], c[2], c[3]])
                    .collect())
            })
            .transpose()?,
        uvs: mesh
            .uvs
            .as_ref()
            .map(|u| -> PyResult<Vec<[f32; 2]>> {
                let r: PyReadonlyArray2<'_, f32> = u.bind(py).readonly();
                Ok(r.as_slice()?
                    .chunks_exact(2)
                    .map(|c| [c[0], c[1]])
                    .collect())
            })
            .transpose()?,
        faces,
        strip_triangles: Vec::new(),
        face_colors: None,
    })
}

/// A scene from TOML text or JSON text (a dict's keys), then the
/// overrides (JSON of the keyword arguments, named as the CLI's flags),
/// validated.
fn parse_scene(toml: Option<&str>, json: Option<&str>, overrides: Option<&str>) -> PyResult<Scene> {
    let bad = |m: String| PyValueError::new_err(m);
    let scene = match (toml, json) {
        (Some(t), _) => Scene::from_toml(t).map_err(|e| bad(format!("scene: {e}")))?,
        (None, Some(j)) => serde_json::from_str(j).map_err(|e| bad(format!("scene: {e}")))?,
        (None, None) => Scene::default(),
    };
    let scene = match overrides {
        None => scene,
        Some(o) => {
            let o: serde_json::Map<String, serde_json::Value> =
                serde_json::from_str(o).map_err(|e| bad(format!("overrides: {e}")))?;
            let mut v = serde_json::to_value(&scene).map_err(|e| bad(e.to_string()))?;
            for (key, value) in o {
                let (section, field, value) = match key.as_str() {
                    "width" | "height" | "samples" | "gamma" | "background" | "point_size"
                    | "shading" => ("render", key.as_str(), value),
                    "specular" => ("render", "specular_model", value),
                    "points" => (
                        "render",
                        "primitive",
                        serde_json::Value::from(if value.as_bool() == Some(true) {
                            "points"
                        } else {
                            "auto"
                        }),
                    ),
                    "azimuth" | "elevation" | "projection" | "up" | "fov_y" => {
                        ("camera", key.as_str(), value)
                    }
                    "orient" | "crease" | "weighting" => ("normals", key.as_str(), value),
                    _ => {
                        return Err(PyTypeError::new_err(format!(
                            "unknown override {key:?}: width, height, size, shading, specular, projection, azimuth, elevation, fov_y, background, samples, gamma, up, orient, crease, weighting, points, point_size"
                        )));
                    }
                };
                v[section][field] = value;
            }
            serde_json::from_value(v).map_err(|e| bad(format!("overrides: {e}")))?
        }
    };
    scene
        .validate()
        .map_err(|(k, m)| bad(format!("scene: {k} {m}")))?;
    Ok(scene)
}

/// Renders a mesh with a scene (TOML text or JSON of a dict) with the
/// flags' overrides applied by the Python side: the CLI's pipeline, on the
/// CPU.
fn render_image(
    py: Python<'_>,
    mesh: &Mesh,
    toml: Option<&str>,
    json: Option<&str>,
    overrides: Option<&str>,
) -> PyResult<meshlight_raster::Image> {
    let scene = parse_scene(toml, json, overrides)?;
    let ply = to_ply(py, mesh)?;
    py.detach(|| {
        let (poly, _) = PolyMesh::from_ply_skipping_non_finite(ply).map_err(PipelineError::Mesh)?;
        render_poly(poly, &scene)
    })
    .map_err(|e| pipeline_error(py, e))
}

/// What `meshlight render` does with a mesh it has read: prepared for the
/// scene and drawn by the CPU rasterizer at the scene's azimuth.
fn render_poly(poly: PolyMesh, scene: &Scene) -> Result<meshlight_raster::Image, PipelineError> {
    let prepared = meshlight_pipeline::prepare(poly, scene, &mut Timings::new())?;
    let (image, _) = meshlight_pipeline::render_frame(&prepared, scene, scene.camera.azimuth)?;
    Ok(image)
}

/// `render(mesh, scene_toml=None, scene_json=None) -> ndarray (H, W, 4) uint8`.
#[pyfunction]
#[pyo3(signature = (mesh, scene_toml = None, scene_json = None, overrides = None))]
fn render_rgba<'py>(
    py: Python<'py>,
    mesh: &Mesh,
    scene_toml: Option<&str>,
    scene_json: Option<&str>,
    overrides: Option<&str>,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let image = render_image(py, mesh, scene_toml, scene_json, overrides)?;
    let (w, h) = (image.width as usize, image.height as usize);
    let a = image.rgba.into_pyarray(py).reshape([h, w, 4])?;
    Ok(a)
}

/// The same render as PNG bytes, encoded as the CLI encodes them.
#[pyfunction]
#[pyo3(signature = (mesh, scene_toml = None, scene_json = None, overrides = None))]
fn render_png<'py>(
    py: Python<'py>,
    mesh: &Mesh,
    scene_toml: Option<&str>,
    scene_json: Option<&str>,
    overrides: Option<&str>,
) -> PyResult<Bound<'py, PyBytes>> {
    let image = render_image(py, mesh, scene_toml, scene_json, overrides)?;
    let png = py
        .detach(|| meshlight_pipeline::encode_png(&image))
        .map_err(|e| PyValueError::new_err(format!("encoding the PNG: {e}")))?;
    Ok(PyBytes::new(py, &png))
}

/// Builds a mesh from arrays of any numeric dtype and layout: positions
/// (N, 3) to float32, faces (F, 3) of integers to uint32 after checking
/// that every index is in range (an int64 -1 must not wrap), normals (N, 3),
/// colours (N, 3 or 4) to uint8. Converted by numpy, which copies only
/// when the dtype or layout differs.
fn from_arrays<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    faces: &Bound<'py, PyAny>,
    normals: Option<&Bound<'py, PyAny>>,
    colors: Option<&Bound<'py, PyAny>>,
) -> PyResult<Mesh> {
    let np = py.import("numpy")?;
    let as_type = |a: &Bound<'py, PyAny>, dtype: &str| -> PyResult<Bound<'py, PyAny>> {
        let kw = PyDict::new(py);
        kw.set_item("dtype", np.getattr(dtype)?)?;
        np.call_method("ascontiguousarray", (a,), Some(&kw))
    };
    let positions = as_type(positions, "float32")?;
    let shape: Vec<usize> = positions.getattr("shape")?.extract()?;
    if shape.len() != 2 || shape[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "positions must be (N, 3), not {shape:?}"
        )));
    }
    let n = shape[0];
    let f = np.call_method1("asarray", (faces,))?;
    let kind: String = f.getattr("dtype")?.getattr("kind")?.extract()?;
    if kind != "i" && kind != "u" {
        return Err(PyTypeError::new_err(format!(
            "faces must be integers, not dtype kind {kind:?}"
        )));
    }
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
    let faces = as_type(&f, "uint32")?;
    let positions: PyReadonlyArray2<'_, f32> = positions.extract()?;
    let faces: PyReadonlyArray2<'_, u32> = faces.extract()?;
    let normals = normals
        .map(|a| -> PyResult<Vec<f32>> {
            let a = as_type(a, "float32")?;
            let r: PyReadonlyArray2<'_, f32> = a.extract()?;
            if r.shape() != [n, 3] {
                return Err(PyValueError::new_err("normals must be (N, 3)"));
            }
            Ok(r.as_slice()?.to_vec())
        })
        .transpose()?;
    let colors = colors
        .map(|a| -> PyResult<Vec<u8>> {
            let a = as_type(a, "uint8")?;
            let r: PyReadonlyArray2<'_, u8> = a.extract()?;
            let s = r.as_slice()?;
            match r.shape() {
                [rows, 4] if *rows == n => Ok(s.to_vec()),
                [rows, 3] if *rows == n => Ok(s
                    .chunks_exact(3)
                    .flat_map(|c| [c[0], c[1], c[2], 255])
                    .collect()),
                _ => Err(PyValueError::new_err("colors must be (N, 3) or (N, 4)")),
            }
        })
        .transpose()?;
    Ok(Mesh {
        positions: owned(py, positions.as_slice()?.to_vec(), 3)?.unbind(),
        faces: owned(py, faces.as_slice()?.to_vec(), 3)?.unbind(),
        polygons: None,
        normals: normals
            .map(|v| owned(py, v, 3).map(Bound::unbind))
            .transpose()?,
        colors: colors
            .map(|v| owned(py, v, 4).map(Bound::unbind))
            .transpose()?,
        uvs: None,
        comments: Vec::new(),
        warnings: Vec::new(),
        format: "binary_little_endian".into(),
    })
}

/// Rebuilds a pickled mesh (see `Mesh.__reduce__`); the arrays are made
/// read-only again.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (positions, faces, polygons, normals, colors, uvs, comments, format))]
fn _restore_mesh(
    positions: Bound<'_, PyArray2<f32>>,
    faces: Bound<'_, PyArray2<u32>>,
    polygons: Option<(Py<PyAny>, Py<PyAny>)>,
    normals: Option<Bound<'_, PyArray2<f32>>>,
    colors: Option<Bound<'_, PyArray2<u8>>>,
    uvs: Option<Bound<'_, PyArray2<f32>>>,
    comments: Vec<String>,
    format: String,
) -> PyResult<Mesh> {
    read_only(positions.as_any())?;
    read_only(faces.as_any())?;
    for a in [normals.as_ref(), uvs.as_ref()].into_iter().flatten() {
        read_only(a.as_any())?;
    }
    if let Some(c) = &colors {
        read_only(c.as_any())?;
    }
    Ok(Mesh {
        positions: positions.unbind(),
        faces: faces.unbind(),
        polygons,
        normals: normals.map(Bound::unbind),
        colors: colors.map(Bound::unbind),
        uvs: uvs.map(Bound::unbind),
        comments,
        warnings: Vec::new(),
        format,
    })
}

/// A column as a numpy array (moved).
fn column(py: Python<'_>, c: meshlight_ply::Column) -> Py<PyAny> {
    use meshlight_ply::Column as C;
    match c {
        C::I8(v) => v.into_pyarray(py).into_any().unbind(),
        C::U8(v) => v.into_pyarray(py).into_any().unbind(),
        C::I16(v) => v.into_pyarray(py).into_any().unbind(),
        C::U16(v) => v.into_pyarray(py).into_any().unbind(),
        C::I32(v) => v.into_pyarray(py).into_any().unbind(),
        C::U32(v) => v.into_pyarray(py).into_any().unbind(),
        C::F32(v) => v.into_pyarray(py).into_any().unbind(),
        C::F64(v) => v.into_pyarray(py).into_any().unbind(),
    }
}

/// `meshlight.read_elements(path_or_bytes, *, strict=False)`: every element
/// and property as numpy arrays in the file's own types, with no mesh
/// interpretation. A list whose rows all have n items is an (rows, n)
/// array; other lists are (offsets, values), offsets with rows + 1 entries.
#[pyfunction]
#[pyo3(signature = (source, *, strict = false))]
fn read_elements<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    strict: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let opts = ReadOptions::new().with_strict(strict);
    let data = if let Ok(b) = source.cast::<PyBytes>() {
        let bytes = b.as_bytes();
        py.detach(|| meshlight_ply::read(bytes, &opts))
            .map_err(|e| ply_error(py, &e))?
    } else {
        let path: PathBuf = source.extract().map_err(|_| {
            PyTypeError::new_err("read_elements() takes a path (str or PathLike) or bytes")
        })?;
        let file = meshlight_ply::FileBytes::open(&path)
            .map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))?;
        py.detach(|| meshlight_ply::read(&file, &opts))
            .map_err(|e| ply_error(py, &e.with_path(&path)))?
    };
    let out = PyDict::new(py);
    for e in data.elements {
        let props = PyDict::new(py);
        for (def, values) in e.def.properties.iter().zip(e.properties) {
            let v: Py<PyAny> = match values {
                meshlight_ply::PropertyData::Scalar(c) => column(py, c),
                meshlight_ply::PropertyData::List(l) => match l.lengths {
                    meshlight_ply::ListLengths::Fixed(n) => column(py, l.values)
                        .bind(py)
                        .call_method1("reshape", ((l.rows, n),))?
                        .unbind(),
                    meshlight_ply::ListLengths::Offsets(o) => {
                        (o.into_pyarray(py), column(py, l.values))
                            .into_pyobject(py)?
                            .into_any()
                            .unbind()
                    }
                },
            };
            props.set_item(&def.name, v)?;
        }
        out.set_item(&e.def.name, props)?;
    }
    Ok(out)
}

/// One file of a batch: read, prepared and rendered as `meshlight render`
/// does, written to `out` (atomically); the error in words otherwise.
fn render_one(path: &std::path::Path, out: &std::path::Path, scene: &Scene) -> Result<(), String> {
    let file =
        meshlight_ply::FileBytes::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let named = |e: PipelineError| format!("{}: {e}", path.display());
    let (poly, _, _) =
        meshlight_pipeline::read_poly(&file, &ReadOptions::new()).map_err(|e| match e {
            PipelineError::Ply(p) => p.with_path(path).to_string(),
            other => named(other),
        })?;
    let image = render_poly(poly, scene).map_err(named)?;
    meshlight_pipeline::write_png(&image, out).map_err(named)
}

/// `render_files(paths, out_dir, ...)`: a batch wholly in Rust, the files
/// on all cores. Each file's PNG is `out_dir/STEM.png` (`STEM-K.png` for
/// the K-th input whose stem an earlier one has). One record per file, in
/// order: `path`, `out`, `ok`, `ms`, `error`; a bad file is recorded and
/// the batch goes on.
#[pyfunction]
#[pyo3(signature = (paths, out_dir, scene_toml = None, scene_json = None, overrides = None))]
fn render_files_impl<'py>(
    py: Python<'py>,
    paths: Vec<PathBuf>,
    out_dir: PathBuf,
    scene_toml: Option<&str>,
    scene_json: Option<&str>,
    overrides: Option<&str>,
) -> PyResult<Bound<'py, PyList>> {
    use rayon::prelude::*;
    let scene = parse_scene(scene_toml, scene_json, overrides)?;
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| PyOSError::new_err(format!("{}: {e}", out_dir.display())))?;
    let mut seen = std::collections::HashSet::new();
    let outs: Vec<PathBuf> = paths
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let stem = p
                .file_stem()
                .map_or_else(|| "mesh".into(), |s| s.to_string_lossy().into_owned());
            let name = if seen.insert(stem.clone()) {
                format!("{stem}.png")
            } else {
                format!("{stem}-{k}.png")
            };
            out_dir.join(name)
        })
        .collect();
    let records: Vec<(f64, Result<(), String>)> = py.detach(|| {
        paths
            .par_iter()
            .zip(outs.par_iter())
            .map(|(p, out)| {
                let t = std::time::Instant::now();
                let r = render_one(p, out, &scene);
                (t.elapsed().as_secs_f64() * 1000.0, r)
            })
            .collect()
    });
    let list = PyList::empty(py);
    for ((p, out), (ms, r)) in paths.iter().zip(&outs).zip(records) {
        let d = PyDict::new(py);
        d.set_item("path", p.display().to_string())?;
        d.set_item("out", out.display().to_string())?;
        d.set_item("ok", r.is_ok())?;
        d.set_item("ms", ms)?;
        d.set_item("error", r.err())?;
        list.append(d)?;
    }
    Ok(list)
}

/// Sets the size of the thread pool every call uses (once, before the
/// first call that uses it).
#[pyfunction]
fn set_num_threads(n: usize) -> PyResult<()> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .map_err(|e| PyValueError::new_err(format!("set_num_threads: {e}")))
}

#[pymodule]
fn _meshlight(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Mesh>()?;
    m.add("PlyError", m.py().get_type::<PlyError>())?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(render_rgba, m)?)?;
    m.add_function(wrap_pyfunction!(render_png, m)?)?;
    m.add_function(wrap_pyfunction!(set_num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(vertex_normals, m)?)?;
    m.add_function(wrap_pyfunction!(read_elements, m)?)?;
    m.add_function(wrap_pyfunction!(_restore_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(render_files_impl, m)?)?;
    Ok(())
}
