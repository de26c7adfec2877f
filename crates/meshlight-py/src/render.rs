//! Headless rendering: one mesh to an array or PNG bytes, and a batch of
//! files to PNGs, through the same pipeline as `meshlight render` (splat
//! scenes by its splat renderer).

use std::path::PathBuf;
use std::time::Instant;

use meshlight_mesh::PolyMesh;
use meshlight_pipeline::{PipelineError, Timings};
use meshlight_ply::ReadOptions;
use meshlight_scene::{RenderFlags, Scene};
use numpy::{IntoPyArray, PyArray3, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};

use crate::mesh::{Mesh, to_ply};
use crate::{compute, os_error, pipeline_error};

/// A scene from TOML text or JSON text (a dict's keys), then the
/// overrides (JSON of the keyword arguments, named as the CLI's flags and
/// laid over the scene by the CLI's own rule, [`RenderFlags::apply`]),
/// validated. A wrong type names its key (`scene: render.width: ...`,
/// `width: ...`); an unknown keyword is a `TypeError`, as Python's own.
fn parse_scene(toml: Option<&str>, json: Option<&str>, overrides: Option<&str>) -> PyResult<Scene> {
    let bad = |m: String| PyValueError::new_err(m);
    let mut scene = match (toml, json) {
        (Some(t), _) => Scene::from_toml(t).map_err(|e| bad(format!("scene: {e}")))?,
        (None, Some(j)) => Scene::from_json(j).map_err(|e| bad(format!("scene: {e}")))?,
        (None, None) => Scene::default(),
    };
    if let Some(o) = overrides {
        let flags = RenderFlags::from_json(o).map_err(|e| {
            if e.message.starts_with("unknown field") {
                PyTypeError::new_err(format!("unknown keyword: {}", e.message))
            } else {
                match &e.key {
                    Some(k) => bad(format!("{k}: {}", e.message)),
                    None => bad(e.message),
                }
            }
        })?;
        flags.apply(&mut scene).map_err(bad)?;
    }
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
    let mut scene = parse_scene(toml, json, overrides)?;
    if mesh.is_gaussians(py)? {
        let g = mesh.gaussians(py)?;
        splat_scene(&mut scene, toml, json, overrides);
        return compute(py, None, || render_splats(&g, &scene));
    }
    let ply = to_ply(py, mesh)?;
    compute(py, None, || {
        let (poly, _) = PolyMesh::from_ply_skipping_non_finite(ply).map_err(PipelineError::Mesh)?;
        render_poly(poly, &scene)
    })?
    .map_err(|e| pipeline_error(py, e))
}

/// Whether the scene (TOML text or a dict's JSON) or the keyword
/// overrides name the camera's up axis.
fn up_given(toml: Option<&str>, json: Option<&str>, overrides: Option<&str>) -> bool {
    let in_json = |text: Option<&str>, path: &[&str]| {
        text.and_then(|t| serde_json::from_str::<serde_json::Value>(t).ok())
            .is_some_and(|v| {
                path.iter()
                    .try_fold(&v, |v, k| v.get(k))
                    .is_some_and(|u| !u.is_null())
            })
    };
    toml.is_some_and(|t| Scene::text_sets(t, "camera", "up"))
        || in_json(json, &["camera", "up"])
        || in_json(overrides, &["up"])
}

/// The scene for a splat scene, as `meshlight render` makes it: up is -y
/// (COLMAP's frame) unless the scene or a keyword says otherwise.
fn splat_scene(scene: &mut Scene, toml: Option<&str>, json: Option<&str>, overrides: Option<&str>) {
    meshlight_pipeline::splats::default_up(scene, up_given(toml, json, overrides));
}

/// What `meshlight render` does with a splat scene: framed by its robust
/// sphere and drawn by the splat renderer at the scene's azimuth.
fn render_splats(g: &meshlight_splat::Gaussians, scene: &Scene) -> meshlight_raster::Image {
    let sphere = meshlight_pipeline::splats::splat_sphere(g);
    meshlight_pipeline::splats::render_gaussians(g, sphere, scene, scene.camera.azimuth).0
}

/// What `meshlight render` does with a mesh it has read: prepared for the
/// scene and drawn by the CPU rasterizer at the scene's azimuth.
fn render_poly(poly: PolyMesh, scene: &Scene) -> Result<meshlight_raster::Image, PipelineError> {
    let (poly, _) = meshlight_pipeline::skip_origin_points(poly, scene);
    let prepared = meshlight_pipeline::prepare(poly, scene, &mut Timings::new())?;
    let (image, _) = meshlight_pipeline::render_frame(&prepared, scene, scene.camera.azimuth)?;
    Ok(image)
}

/// `render(mesh, scene_toml=None, scene_json=None) -> ndarray (H, W, 4) uint8`.
#[pyfunction]
#[pyo3(signature = (mesh, scene_toml = None, scene_json = None, overrides = None))]
pub fn render_rgba<'py>(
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
pub fn render_png<'py>(
    py: Python<'py>,
    mesh: &Mesh,
    scene_toml: Option<&str>,
    scene_json: Option<&str>,
    overrides: Option<&str>,
) -> PyResult<Bound<'py, PyBytes>> {
    let image = render_image(py, mesh, scene_toml, scene_json, overrides)?;
    let png = compute(py, None, || meshlight_pipeline::encode_png(&image))?
        .map_err(|e| PyValueError::new_err(format!("encoding the PNG: {e}")))?;
    Ok(PyBytes::new(py, &png))
}

/// One file of a batch: read, prepared and rendered as `meshlight render`
/// does, encoded as its PNG's bytes; the error in words otherwise.
fn render_one(path: &std::path::Path, scene: &Scene, splat: &Scene) -> Result<Vec<u8>, String> {
    // The reader's error names the file already.
    let file = meshlight_ply::FileBytes::open(path).map_err(|e| e.to_string())?;
    let named = |e: PipelineError| format!("{}: {e}", path.display());
    let opts = ReadOptions::new();
    if meshlight_pipeline::splats::declares_splats(&file, &opts) {
        let (g, _) =
            meshlight_pipeline::splats::read_gaussians(&file, &opts).map_err(|e| match e {
                PipelineError::Ply(p) => p.with_path(path).to_string(),
                other => named(other),
            })?;
        drop(file);
        return meshlight_pipeline::encode_png(&render_splats(&g, splat))
            .map_err(|e| format!("{}: encoding the PNG: {e}", path.display()));
    }
    let name = path.display().to_string();
    let side = meshlight_formats::beside(path);
    let (poly, _, _, _) =
        meshlight_pipeline::read_any_poly(&file, Some(&name), &side, &ReadOptions::new()).map_err(
            |e| match e {
                PipelineError::Ply(p) => p.with_path(path).to_string(),
                PipelineError::Foreign(f) => f.to_string(),
                other => named(other),
            },
        )?;
    let image = render_poly(poly, scene).map_err(named)?;
    meshlight_pipeline::encode_png(&image)
        .map_err(|e| format!("{}: encoding the PNG: {e}", path.display()))
}

/// An error and its causes, as one line ("writing out.png: Is a directory").
fn with_causes(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let text = c.to_string();
        if !s.ends_with(&text) {
            s.push_str(": ");
            s.push_str(&text);
        }
        cause = c.source();
    }
    s
}

/// A panic on one file of a batch, as that file's error.
fn internal(path: &std::path::Path, why: &(dyn std::any::Any + Send)) -> String {
    format!(
        "{}: {}",
        path.display(),
        PipelineError::Internal(meshlight_pipeline::panic_message(why))
    )
}

/// How many encoded images may wait for the writer (a slow disk holds the
/// renders back rather than filling memory).
const WRITE_QUEUE: usize = 32;

/// `render_files_impl(paths, outs, ...)`: a batch wholly in Rust, the
/// files on all cores (or on `threads`), `paths[k]` rendered to `outs[k]`
/// (the Python side names them). One record per file, in order: `path`,
/// `out`, `ok`, `ms`, `error`; a bad file is recorded and the batch goes on.
#[pyfunction]
#[pyo3(signature = (paths, outs, scene_toml = None, scene_json = None, overrides = None, threads = None))]
pub fn render_files_impl<'py>(
    py: Python<'py>,
    paths: Vec<PathBuf>,
    outs: Vec<PathBuf>,
    scene_toml: Option<&str>,
    scene_json: Option<&str>,
    overrides: Option<&str>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyList>> {
    use rayon::prelude::*;
    if outs.len() != paths.len() {
        return Err(PyValueError::new_err(format!(
            "{} paths but {} outputs",
            paths.len(),
            outs.len()
        )));
    }
    let scene = parse_scene(scene_toml, scene_json, overrides)?;
    let mut splat = scene.clone();
    splat_scene(&mut splat, scene_toml, scene_json, overrides);
    for dir in outs
        .iter()
        .filter_map(|o| o.parent())
        .collect::<std::collections::BTreeSet<_>>()
    {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir)
                .map_err(|e| os_error(&meshlight_ply::Error::io(&e, dir)))?;
        }
    }
    // The files are rendered and encoded on the pool's threads; one writer
    // thread beside them writes each file (a temporary, synced, renamed),
    // so no core waits on the disk. A file's `ms` runs from its start to
    // its file written (or to its error).
    let records: Vec<(f64, Result<(), String>)> = compute(py, threads, || {
        std::thread::scope(|s| {
            let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, Vec<u8>)>(WRITE_QUEUE);
            let (paths, outs) = (&paths, &outs);
            let writer = s.spawn(move || {
                rx.into_iter()
                    .map(|(k, png)| {
                        let out = &outs[k];
                        let r = std::panic::catch_unwind(|| {
                            meshlight_pipeline::write_encoded(&png, out)
                                .map_err(|e| format!("{}: {}", paths[k].display(), with_causes(&e)))
                        })
                        .unwrap_or_else(|p| Err(internal(&paths[k], p.as_ref())));
                        (k, Instant::now(), r)
                    })
                    .collect::<Vec<_>>()
            });
            // Each file's start, and its error with the time it was found.
            type Rendered = (Instant, Result<(), (String, Instant)>);
            let rendered: Vec<Rendered> = paths
                .par_iter()
                .enumerate()
                .map(|(k, p)| {
                    let t = Instant::now();
                    // A bug of ours on one file is that file's error, not
                    // the batch's end.
                    let r = std::panic::catch_unwind(|| render_one(p, &scene, &splat))
                        .unwrap_or_else(|why| Err(internal(p, why.as_ref())));
                    let r = r.and_then(|png| {
                        tx.send((k, png)).map_err(|_| {
                            format!("{}: internal error (the writer stopped)", p.display())
                        })
                    });
                    (t, r.map_err(|e| (e, Instant::now())))
                })
                .collect();
            drop(tx);
            let ms = |from: Instant, to: Instant| (to - from).as_secs_f64() * 1000.0;
            // A writer that panicked outside a file leaves those files failed.
            let mut records: Vec<(f64, Result<(), String>)> = rendered
                .iter()
                .zip(paths)
                .map(|((t, r), p)| match r {
                    Ok(()) => (
                        ms(*t, Instant::now()),
                        Err(format!("{}: internal error (not written)", p.display())),
                    ),
                    Err((e, end)) => (ms(*t, *end), Err(e.clone())),
                })
                .collect();
            for (k, end, r) in writer.join().unwrap_or_default() {
                records[k] = (ms(rendered[k].0, end), r);
            }
            records
        })
    })?;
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
