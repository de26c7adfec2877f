//! `meshlight render`: a mesh, a scene and the CPU rasterizer, to PNG.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use glam::{Mat4, Vec3};
use std::borrow::Cow;

use meshlight_mesh::{
    CreaseSetup, NormalWeighting, PolyMesh, Sphere, TessellationReport, TriMesh, crease_normals,
    face_normals, tessellate, vertex_normals,
};
use meshlight_raster::{Image, RasterMesh, RenderSettings, ShadingMode};
use meshlight_scene::{ProjectionKind, Scene, ShadingKind, WeightingKind};
use meshlight_shading::{Camera, orbit_eye};
use rayon::prelude::*;

use crate::timings::Timings;

/// A mesh ready to draw any number of frames.
pub struct Prepared {
    pub tri: TriMesh,
    /// Unit vertex normals (absent when only flat shading is asked for).
    pub normals: Option<Vec<Vec3>>,
    /// Per triangle: its polygon's unit normal and centroid (polygon meshes only).
    pub flat: Option<(Vec<Vec3>, Vec<Vec3>)>,
    /// The mesh's bounding sphere, in file coordinates.
    pub sphere: Sphere,
    pub report: PrepareReport,
}

/// What preparing the mesh did, for the user.
pub struct PrepareReport {
    pub tessellation: TessellationReport,
}

pub(crate) fn weighting(w: WeightingKind) -> NormalWeighting {
    match w {
        WeightingKind::Area => NormalWeighting::Area,
        WeightingKind::Angle => NormalWeighting::Angle,
        WeightingKind::Uniform => NormalWeighting::Uniform,
    }
}

/// Normals (the file's, or computed with the scene's weighting and crease),
/// flat-shading data and tessellation.
pub fn prepare(mesh: PolyMesh, scene: &Scene, timings: &mut Timings) -> anyhow::Result<Prepared> {
    let flat_only = scene.render.shading == ShadingKind::Flat;
    prepare_with(
        Cow::Owned(mesh),
        scene,
        !flat_only,
        flat_only,
        Reuse::default(),
        timings,
    )
}

/// What preparing the same polygons again (new normals settings) can take
/// from before.
#[derive(Default, Clone, Copy)]
pub struct Reuse<'a> {
    /// Crease normals through this setup, when its weighting is the scene's.
    pub crease: Option<&'a CreaseSetup>,
    /// The bounding sphere, which new normals never change.
    pub sphere: Option<Sphere>,
}

/// Whether preparing `mesh` for smooth shading in `scene` computes vertex
/// normals (the file has none, or the scene asks for them).
fn computes_normals(mesh: &PolyMesh, scene: &Scene) -> bool {
    scene.normals.recompute || mesh.attributes.normals.is_none()
}

/// Whether preparing `mesh` for smooth shading in `scene` splits vertices at
/// creases (so a [`CreaseSetup`] would serve it).
#[must_use]
pub fn splits_creases(mesh: &PolyMesh, scene: &Scene) -> bool {
    computes_normals(mesh, scene) && scene.normals.crease < 180.0
}

/// [`prepare`] for any shading mode: vertex normals when `smooth`, the
/// polygons' flat normals and points when `flat` (a viewer wants both). A
/// borrowed mesh (a viewer keeps its polygons to recompute from) is copied
/// once; an owned one is reused. `reuse` carries what an earlier prepare of the
/// same polygons found (a slider's later angles); the result is the same
/// with or without it.
///
/// # Errors
/// None at present; the signature leaves room for the steps to fail.
pub fn prepare_with(
    mesh: Cow<'_, PolyMesh>,
    scene: &Scene,
    smooth: bool,
    flat: bool,
    reuse: Reuse<'_>,
    timings: &mut Timings,
) -> anyhow::Result<Prepared> {
    let t = Instant::now();
    let w = weighting(scene.normals.weighting);
    // Normals computed here are unit already; the file's are normalised below.
    let computed = smooth && computes_normals(&mesh, scene);
    let mesh = if !computed {
        mesh.into_owned()
    } else if scene.normals.crease >= 180.0 {
        let normals = vertex_normals(mesh.positions(), mesh.faces(), w).normals;
        let mut mesh = mesh.into_owned();
        mesh.attributes.normals = Some(normals);
        mesh
    } else {
        let c = match reuse.crease {
            Some(s) if s.weighting() == w => {
                s.normals(mesh.positions(), mesh.faces(), scene.normals.crease)
            }
            _ => crease_normals(mesh.positions(), mesh.faces(), w, scene.normals.crease),
        };
        match mesh {
            Cow::Owned(m) => m.split(c),
            Cow::Borrowed(m) => m.split_copy(c),
        }
    };
    timings.add("normals_ms", t);
    // Flat shading uses each polygon's own normal and centroid.
    let polygon_flat = (flat && !mesh.is_all_triangles()).then(|| {
        let unit: Vec<Vec3> = face_normals(mesh.positions(), mesh.faces())
            .into_par_iter()
            .map(|n| n.try_normalize().unwrap_or(Vec3::Z))
            .collect();
        let p = mesh.positions();
        let centroids: Vec<Vec3> = (0..mesh.face_count())
            .into_par_iter()
            .map(|f| {
                let face = mesh.face(f);
                face.iter().map(|&i| p[i as usize]).sum::<Vec3>() / face.len().max(1) as f32
            })
            .collect();
        (unit, centroids)
    });
    let t = Instant::now();
    let (mut tri, tessellation) = tessellate(mesh);
    timings.add("tessellate_ms", t);
    let flat = polygon_flat.map(|(n, c)| {
        let tris = tri.triangle_count();
        let n: Vec<Vec3> = (0..tris)
            .into_par_iter()
            .map(|t| n[tri.source_of(t)])
            .collect();
        let c: Vec<Vec3> = (0..tris)
            .into_par_iter()
            .map(|t| c[tri.source_of(t)])
            .collect();
        (n, c)
    });
    let normals = if !smooth {
        None
    } else {
        // File normals may be unnormalised; the raster wants unit ones.
        tri.attributes.normals.take().map(|n| {
            if computed {
                return n;
            }
            n.into_par_iter()
                .map(|v| v.try_normalize().unwrap_or(Vec3::Z))
                .collect()
        })
    };
    // Splitting and tessellating add no positions, only copies: the sphere of
    // the polygons' positions is the sphere of these (Ritter's pass keeps each
    // point it has seen inside, so the copies at the end never grow it).
    let sphere = reuse.sphere.unwrap_or_else(|| {
        Sphere::around(&tri.positions).unwrap_or(Sphere {
            center: Vec3::ZERO,
            radius: 1.0,
        })
    });
    Ok(Prepared {
        report: PrepareReport { tessellation },
        tri,
        normals,
        flat,
        sphere,
    })
}

/// The world-space frame of a mesh for a scene: its model transform and the
/// centre and radius of its bounding sphere.
#[must_use]
pub fn world_frame(prepared: &Prepared, scene: &Scene) -> (Mat4, Vec3, f32) {
    if scene.camera.fit {
        (prepared.sphere.unit_transform(), Vec3::ZERO, 1.0)
    } else {
        (
            Mat4::IDENTITY,
            prepared.sphere.center,
            prepared.sphere.radius,
        )
    }
}

/// The camera of a scene around a sphere, for an image of the given aspect.
#[must_use]
pub fn camera(scene: &Scene, center: Vec3, radius: f32, aspect: f32, azimuth: f32) -> Camera {
    let c = &scene.camera;
    let projection = scene.projection(2.0 * radius);
    let up = Vec3::from_array(c.up);
    let target = c.target.map_or(center, Vec3::from_array);
    let eye = match (c.eye, c.distance) {
        (Some(eye), _) => Some(Vec3::from_array(eye)),
        (None, Some(d)) => Some(orbit_eye(target, d, azimuth, c.elevation)),
        (None, None) => None,
    };
    match eye {
        Some(eye) => Camera::looking_at(eye, target, up, projection, center, radius),
        None => {
            // Frame the sphere, widened to stay whole around another target.
            let r = radius + (target - center).length();
            let mut cam = Camera::framing(target, r, projection, azimuth, c.elevation, aspect);
            if c.elevation.abs() < 89.999 {
                cam.up = up;
            }
            let near_far = Camera::looking_at(cam.eye, target, cam.up, projection, center, radius);
            cam.near = near_far.near;
            cam.far = near_far.far;
            cam
        }
    }
}

/// The rasterizer's settings for one frame of the prepared mesh.
#[must_use]
pub fn frame_settings(prepared: &Prepared, scene: &Scene, azimuth: f32) -> RenderSettings {
    let (_, center, radius) = world_frame(prepared, scene);
    let r = &scene.render;
    let aspect = r.width as f32 / r.height as f32;
    settings_for(
        prepared,
        scene,
        camera(scene, center, radius, aspect, azimuth),
    )
}

/// The rasterizer's settings for the scene seen through `cam`.
#[must_use]
pub fn settings_for(prepared: &Prepared, scene: &Scene, cam: Camera) -> RenderSettings {
    let (model, _, _) = world_frame(prepared, scene);
    let r = &scene.render;
    let to_world = cam.view().inverse();
    let lights = scene
        .light_sections()
        .iter()
        .map(|l| l.light().to_world(to_world))
        .collect();
    RenderSettings {
        width: r.width,
        height: r.height,
        model,
        camera: cam,
        lights,
        material: scene.material(),
        vertex_colors: scene.material.vertex_colors,
        shading: ShadingMode::from(r.shading),
        specular: r.specular_model.into(),
        background: r.background.vec(),
        two_sided: r.two_sided,
        cull: r.cull,
        samples: r.samples,
        gamma: r.gamma,
    }
}

/// The prepared mesh as the rasterizers see it.
#[must_use]
pub fn raster_mesh(prepared: &Prepared) -> RasterMesh<'_> {
    RasterMesh {
        positions: &prepared.tri.positions,
        indices: &prepared.tri.indices,
        normals: prepared.normals.as_deref(),
        colors: prepared.tri.attributes.colors.as_deref(),
        flat_normals: prepared.flat.as_ref().map(|f| f.0.as_slice()),
        flat_points: prepared.flat.as_ref().map(|f| f.1.as_slice()),
    }
}

/// Renders one frame of the prepared mesh with the CPU rasterizer.
///
/// # Errors
/// When the scene's sizes do not fit the rasterizer.
pub fn render_frame(
    prepared: &Prepared,
    scene: &Scene,
    azimuth: f32,
) -> anyhow::Result<(Image, meshlight_raster::Stats)> {
    let settings = frame_settings(prepared, scene, azimuth);
    Ok(meshlight_raster::render_with_stats(
        &raster_mesh(prepared),
        &settings,
    )?)
}

/// Writes an image as an 8-bit RGB PNG, through a temporary file renamed into place.
///
/// # Errors
/// When the file cannot be written.
pub fn write_png(image: &Image, path: &Path) -> anyhow::Result<()> {
    let rgb: Vec<u8> = image
        .rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "image.png".into());
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| -> anyhow::Result<()> {
        let file =
            std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let mut out = std::io::BufWriter::new(file);
        {
            let mut enc = png::Encoder::new(&mut out, image.width, image.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Fast);
            let mut writer = enc.write_header()?;
            writer.write_image_data(&rgb)?;
            writer.finish()?;
        }
        out.flush()?;
        out.into_inner()
            .map_err(|e| e.into_error())?
            .sync_all()
            .ok();
        std::fs::rename(&tmp, path)
            .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("writing {}", path.display()))
}

/// `OUT-000.png`, `OUT-001.png`, ... for frame `k` of a turntable.
#[must_use]
pub fn frame_path(out: &Path, k: u32, frames: u32) -> PathBuf {
    let digits = frames.saturating_sub(1).to_string().len().max(3);
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = out
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_else(|| "png".into());
    out.with_file_name(format!("{stem}-{k:0digits$}.{ext}"))
}

/// Fills in what the scene leaves to the mesh, so a printed scene says exactly
/// what was drawn: the lights, and the orthographic height.
#[must_use]
pub fn effective(scene: &Scene, radius: Option<f32>) -> Scene {
    let mut s = scene.clone();
    s.lights = Some(scene.light_sections());
    if s.camera.projection == ProjectionKind::Orthographic && s.camera.ortho_height.is_none() {
        let r = if s.camera.fit { Some(1.0) } else { radius };
        s.camera.ortho_height = r.map(|r| 2.0 * r);
    }
    s
}

/// Checks that the output can be written before the work starts.
pub fn check_output(out: &Path, inputs: &[&Path]) -> anyhow::Result<()> {
    for input in inputs {
        if crate::same_file(input, out) {
            bail!(
                "{}: refusing to overwrite an input file; choose another output path",
                out.display()
            );
        }
    }
    Ok(())
}
