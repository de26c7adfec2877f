//! A polygon mesh made ready for a scene: normals (the file's, or computed
//! with the scene's weighting and crease), flat-shading data, tessellation and
//! the bounding sphere.

use std::borrow::Cow;
use std::time::Instant;

use glam::Vec3;
use meshlight_mesh::{
    CreaseSetup, EstimateOptions, NonFinite, NormalWeighting, PolyMesh, Sphere, TessellationReport,
    TriMesh, crease_normals, estimate_normals, face_normals, tessellate, vertex_normals,
};
use meshlight_ply::{ReadOptions, Warning};
use meshlight_scene::{PrimitiveKind, Scene, ShadingKind, WeightingKind};
use rayon::prelude::*;

use crate::{PipelineError, Timings};

/// Reads PLY bytes as a polygon mesh, with the reader's warnings and what
/// was left out for a non-finite position
/// ([`PolyMesh::from_ply_skipping_non_finite`]).
///
/// # Errors
/// [`PipelineError::Ply`] when the bytes are not a PLY mesh the reader
/// accepts (with `opts`' strictness), [`PipelineError::Mesh`] when its data
/// does not make a mesh.
pub fn read_poly(
    bytes: &[u8],
    opts: &ReadOptions<'_>,
) -> Result<(PolyMesh, Vec<Warning>, NonFinite), PipelineError> {
    let (_, ply, warnings) = meshlight_ply::read_mesh(bytes, opts)?;
    let (poly, skipped) =
        PolyMesh::from_ply_skipping_non_finite(ply).map_err(PipelineError::Mesh)?;
    Ok((poly, warnings, skipped))
}

/// What a prepared mesh is drawn as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Primitive {
    /// Its triangles.
    Triangles,
    /// Its vertices, as round splats.
    Points,
}

/// What the scene asks `mesh` to be drawn as: `auto` draws a mesh with no
/// faces (a point cloud) as points.
///
/// # Errors
/// [`PipelineError::NothingToDraw`] when there is no vertex, or triangles
/// are asked of a mesh without faces.
pub fn primitive(mesh: &PolyMesh, scene: &Scene) -> Result<Primitive, PipelineError> {
    if mesh.positions().is_empty() {
        return Err(PipelineError::NothingToDraw(
            "the file has no vertex with a finite position".into(),
        ));
    }
    match (scene.render.primitive, mesh.face_count()) {
        (PrimitiveKind::Points, _) | (PrimitiveKind::Auto, 0) => Ok(Primitive::Points),
        (PrimitiveKind::Triangles, 0) => Err(PipelineError::NothingToDraw(
            "the file has no faces to draw as triangles (a point cloud: draw it as points)".into(),
        )),
        _ => Ok(Primitive::Triangles),
    }
}

/// A mesh ready to draw any number of frames.
pub struct Prepared {
    /// The triangles, with the vertex attributes they carry.
    pub tri: TriMesh,
    /// Unit vertex normals (absent when only flat shading is asked for).
    pub normals: Option<Vec<Vec3>>,
    /// Per triangle: its polygon's unit normal and centroid (polygon meshes only).
    pub flat: Option<(Vec<Vec3>, Vec<Vec3>)>,
    /// The mesh's bounding sphere, in file coordinates.
    pub sphere: Sphere,
    /// Triangles or points.
    pub primitive: Primitive,
    /// What preparing did.
    pub report: PrepareReport,
}

/// What preparing the mesh did, for the user.
pub struct PrepareReport {
    /// Faces in, triangles out, and the degenerate faces dropped.
    pub tessellation: TessellationReport,
}

/// The mesh crate's weighting for the scene's.
#[must_use]
pub fn weighting(w: WeightingKind) -> NormalWeighting {
    match w {
        WeightingKind::Area => NormalWeighting::Area,
        WeightingKind::Angle => NormalWeighting::Angle,
        WeightingKind::Uniform => NormalWeighting::Uniform,
    }
}

/// Normals (the file's, or computed with the scene's weighting and crease),
/// flat-shading data and tessellation.
///
/// # Errors
/// [`PipelineError::NothingToDraw`], as [`primitive`].
pub fn prepare(
    mesh: PolyMesh,
    scene: &Scene,
    timings: &mut Timings,
) -> Result<Prepared, PipelineError> {
    // Points are lit with their own normals whatever the shading mode.
    let flat_only = scene.render.shading == ShadingKind::Flat
        && primitive(&mesh, scene)? == Primitive::Triangles;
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
    !scene.normals.estimate && (scene.normals.recompute || mesh.attributes.normals.is_none())
}

/// The estimation settings of the scene's `[normals]`.
#[must_use]
pub fn estimate_options(scene: &Scene) -> EstimateOptions {
    let n = &scene.normals;
    EstimateOptions {
        neighbours: n.neighbours as usize,
        radius: n.radius,
        viewpoint: n.viewpoint.map(Vec3::from_array),
    }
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
/// Points (a mesh without faces, or `primitive = "points"`) keep the file's
/// normals, or computed ones when the mesh has faces; a cloud without
/// normals has none (it is drawn unlit).
///
/// # Errors
/// [`PipelineError::NothingToDraw`], as [`primitive`].
pub fn prepare_with(
    mesh: Cow<'_, PolyMesh>,
    scene: &Scene,
    smooth: bool,
    flat: bool,
    reuse: Reuse<'_>,
    timings: &mut Timings,
) -> Result<Prepared, PipelineError> {
    let t = Instant::now();
    let w = weighting(scene.normals.weighting);
    let primitive = primitive(&mesh, scene)?;
    // Estimated normals replace the file's; they come from the vertices
    // alone (a cloud, or a scan whose faces are broken).
    let mesh = if smooth && scene.normals.estimate {
        let est = estimate_normals(mesh.positions(), &estimate_options(scene));
        timings.add_ms("normals_knn_ms", est.knn_ms);
        timings.add_ms("normals_pca_ms", est.pca_ms);
        timings.add_ms("normals_orient_ms", est.orient_ms);
        let mut m = mesh.into_owned();
        m.attributes.normals = Some(est.normals);
        Cow::Owned(m)
    } else {
        mesh
    };
    // Normals computed here are unit already; the file's are normalised below.
    // Without faces there is nothing to compute them from.
    let computed = smooth && computes_normals(&mesh, scene) && mesh.face_count() > 0;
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
        primitive,
        report: PrepareReport { tessellation },
        tri,
        normals,
        flat,
        sphere,
    })
}
