//! A polygon mesh made ready for a scene: normals (the file's, or computed
//! with the scene's weighting and crease), flat-shading data, tessellation and
//! the bounding sphere.

use std::borrow::Cow;
use web_time::Instant;

use glam::Vec3;
use meshlight_mesh::{
    CreaseSetup, EstimateOptions, NonFinite, NormalWeighting, OrientPlan, Orientation, PolyMesh,
    Sphere, TessellationReport, TriMesh, crease_normals_stepped, estimate_normals_stepped,
    face_normals, steps::Pause, tessellate, vertex_normals,
};
use meshlight_ply::{ReadOptions, Warning};
use meshlight_scene::{OrientKind, PrimitiveKind, Scene, ShadingKind, WeightingKind};
use meshlight_shading::TextureSet;
use rayon::prelude::*;

use crate::{PipelineError, Timings};

/// Reads mesh bytes (PLY, or another format its content shows:
/// `meshlight_formats::detect`) as a polygon mesh, with the reader's
/// warnings and what was left out for a non-finite position
/// ([`PolyMesh::from_ply_skipping_non_finite`]).
///
/// # Errors
/// [`PipelineError::Ply`] when the bytes are not a PLY mesh the reader
/// accepts (with `opts`' strictness), [`PipelineError::Foreign`] for
/// another format's, [`PipelineError::Mesh`] when its data does not make a
/// mesh.
pub fn read_poly(
    bytes: &[u8],
    opts: &ReadOptions<'_>,
) -> Result<(PolyMesh, Vec<Warning>, NonFinite), PipelineError> {
    let (poly, warnings, _, skipped) =
        read_any_poly(bytes, None, &meshlight_formats::no_side_files, opts)?;
    Ok((poly, warnings, skipped))
}

/// As [`read_poly`], for a file named `name` (its extension decides where
/// the content does not) whose side files `side` reads; also gives another
/// format's warnings in words.
///
/// # Errors
/// As [`read_poly`].
pub fn read_any_poly(
    bytes: &[u8],
    name: Option<&str>,
    side: meshlight_formats::SideFiles<'_>,
    opts: &ReadOptions<'_>,
) -> Result<(PolyMesh, Vec<Warning>, Vec<String>, NonFinite), PipelineError> {
    let loaded = meshlight_formats::read_mesh(bytes, name, side, opts)?;
    check_positions(&loaded.header)?;
    let (poly, skipped) =
        PolyMesh::from_ply_skipping_non_finite(loaded.mesh).map_err(PipelineError::Mesh)?;
    Ok((poly, loaded.warnings, loaded.notes, skipped))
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
#[derive(Clone)]
pub struct Prepared {
    /// The triangles, with the vertex attributes they carry.
    pub tri: TriMesh,
    /// Unit vertex normals (absent when only flat shading is asked for).
    pub normals: Option<Vec<Vec3>>,
    /// Per triangle: its polygon's unit normal and centroid (polygon meshes only).
    pub flat: Option<(Vec<Vec3>, Vec<Vec3>)>,
    /// The sphere the view is framed by, in file coordinates: the bounding
    /// sphere of the vertices the faces use, or for points the smallest
    /// sphere around their median that holds 99.5% of them (stray points
    /// far away do not shrink the scan).
    pub sphere: Sphere,
    /// A sphere around every point drawn (`sphere` for a mesh): the depth
    /// range takes it in, so the strays outside `sphere` are still drawn.
    pub bounds: Sphere,
    /// Triangles or points.
    pub primitive: Primitive,
    /// What preparing did.
    pub report: PrepareReport,
    /// The first triangle of the ground plane (`[render] ground`), which
    /// `prepare` puts after the mesh's; `None` without one.
    pub ground_from: Option<usize>,
    /// The mesh's triangles (the ground aside) bound closed surfaces facing
    /// outwards, as orienting found them: seen from anywhere, the nearest
    /// surface is a front face, so a shadow map may skip the back faces.
    pub closed_outward: bool,
    /// The mesh's textures with their mipmaps, and which triangle uses
    /// which (`None` without textures or texture coordinates).
    pub textures: Option<std::sync::Arc<TextureSet>>,
}

/// What preparing the mesh did, for the user.
#[derive(Clone)]
pub struct PrepareReport {
    /// Faces in, triangles out, and the degenerate faces dropped.
    pub tessellation: TessellationReport,
    /// Whether the normals were estimated from the neighbours (asked for,
    /// or a cloud without normals and colours by default).
    pub estimated_normals: bool,
    /// What orienting the faces did ([`orient`]), when the scene asked for
    /// it and the mesh has faces.
    pub orientation: Option<Orientation>,
    /// Triangles drawn wound the other way because the file's (or the
    /// estimated) normals point against their winding: the normals decide
    /// which side is lit. Such a mesh is never culled.
    pub turned_triangles: usize,
}

/// What orienting did, in words, when it changed or found something.
#[must_use]
pub fn orientation_note(o: &Orientation) -> Option<String> {
    let mut parts = Vec::new();
    if o.flipped_faces > 0 {
        parts.push(format!(
            "{} of the faces turned to agree with their neighbours and face outwards",
            o.flipped_faces
        ));
    }
    if o.inconsistent_pieces > 0 {
        parts.push(format!(
            "{} pieces cannot be wound consistently (non-orientable) and were left as they are",
            o.inconsistent_pieces
        ));
    }
    if o.normals_disagree > 0 {
        parts.push(format!(
            "the file's normals point against the winding in {} pieces (the normals decide what is lit)",
            o.normals_disagree
        ));
    }
    (!parts.is_empty()).then(|| parts.join("; "))
}

/// Orients `mesh` in place as the scene's `[normals] orient` asks: with
/// "auto" (the default), a consistent winding in every piece and each piece
/// facing outwards ([`PolyMesh::orient`]). Returns the plan applied (its
/// closure is the oriented surface's), or `None` for "keep" or a mesh
/// without faces.
pub fn orient(mesh: &mut PolyMesh, scene: &Scene, timings: &mut Timings) -> Option<OrientPlan> {
    meshlight_mesh::steps::finish(orient_stepped(mesh, scene, timings, &Pause::never()))
}

/// [`orient`] in steps that stop at `pause`'s points.
pub async fn orient_stepped(
    mesh: &mut PolyMesh,
    scene: &Scene,
    timings: &mut Timings,
    pause: &Pause,
) -> Option<OrientPlan> {
    if scene.normals.orient == OrientKind::Keep || mesh.face_count() == 0 {
        return None;
    }
    let t = Instant::now();
    let plan = mesh.orient_stepped(pause).await;
    timings.add("orient_ms", t);
    Some(plan)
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

/// Orientation ([`orient`]), normals (the file's, or computed with the
/// scene's weighting and crease), flat-shading data and tessellation.
///
/// # Errors
/// [`PipelineError::NothingToDraw`], as [`primitive`].
pub fn prepare(
    mut mesh: PolyMesh,
    scene: &Scene,
    timings: &mut Timings,
) -> Result<Prepared, PipelineError> {
    let plan = orient(&mut mesh, scene, timings);
    let closed_outward = plan
        .as_ref()
        .is_some_and(|p| p.closure.closed && p.closure.inward_pieces == 0);
    let orientation = plan.map(|p| p.report);
    // Points are lit with their own normals whatever the shading mode.
    let flat_only = scene.render.shading == ShadingKind::Flat
        && primitive(&mesh, scene)? == Primitive::Triangles;
    let mut prepared = prepare_with(
        Cow::Owned(mesh),
        scene,
        !flat_only,
        flat_only,
        Reuse::default(),
        timings,
    )?;
    prepared.report.orientation = orientation;
    // Triangles turned to agree with the file's normals change the winding
    // the closure was found for.
    prepared.closed_outward = closed_outward && prepared.report.turned_triangles == 0;
    if scene.render.ground && prepared.primitive == Primitive::Triangles {
        add_ground(&mut prepared, scene);
    }
    Ok(prepared)
}

/// Puts the ground plane after the mesh's triangles: a square across the
/// up axis, at the lowest vertex that a face uses along it, centred under
/// the bounding sphere, four radii a side; facing up, with the up axis as
/// its normal. Vertex colours, when the mesh has them, are the ground's
/// colour (`ground_color`, else the material's diffuse colour).
pub fn add_ground(prepared: &mut Prepared, scene: &Scene) {
    let up = Vec3::from_array(scene.camera.up)
        .try_normalize()
        .unwrap_or(Vec3::Y);
    let tri = &mut prepared.tri;
    let lowest = tri
        .indices
        .par_iter()
        .with_min_len(1 << 16)
        .map(|&i| tri.positions[i as usize].dot(up))
        .reduce(|| f32::INFINITY, f32::min);
    if !lowest.is_finite() {
        return;
    }
    let Sphere { center, radius } = prepared.sphere;
    let base = center + up * (lowest - center.dot(up));
    let a = up.any_orthonormal_vector();
    let b = up.cross(a);
    let h = 2.0 * radius;
    let corners = [
        base - a * h - b * h,
        base - a * h + b * h,
        base + a * h + b * h,
        base + a * h - b * h,
    ];
    // Counter-clockwise seen from above: (b - a) x (c - a) points along up.
    let (ca, cb) = (corners[3] - corners[0], corners[2] - corners[0]);
    let corners = if ca.cross(cb).dot(up) > 0.0 {
        [corners[0], corners[3], corners[2], corners[1]]
    } else {
        corners
    };
    let first = tri.triangle_count();
    let v = tri.positions.len() as u32;
    tri.positions.extend(corners);
    tri.indices.extend([v, v + 1, v + 2, v, v + 2, v + 3]);
    if let Some(src) = &mut tri.source_face {
        let next = src.last().map_or(0, |&s| s + 1);
        src.extend([next, next]);
    }
    if let Some(n) = &mut prepared.normals {
        n.extend([up; 4]);
    }
    if let Some(n) = &mut tri.attributes.normals {
        n.extend([up; 4]);
    }
    if let Some(c) = &mut tri.attributes.colors {
        let g = scene
            .render
            .ground_color
            .map_or_else(|| scene.material.diffuse.vec(), |g| g.vec());
        let q = |v: f32| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
        c.extend([[q(g.x), q(g.y), q(g.z), 255]; 4]);
    }
    if let Some(u) = &mut tri.attributes.uvs {
        u.extend([glam::Vec2::ZERO; 4]);
    }
    if let Some((n, p)) = &mut prepared.flat {
        let mid = base;
        n.extend([up; 2]);
        p.extend([mid; 2]);
    }
    prepared.ground_from = Some(first);
}

/// Takes the ground plane that [`add_ground`] put after the mesh's
/// triangles off again (its four vertices and two triangles, from every
/// buffer that carries them): the mesh as it was prepared without one.
pub fn remove_ground(prepared: &mut Prepared) {
    let Some(first) = prepared.ground_from.take() else {
        return;
    };
    let tri = &mut prepared.tri;
    let Some(v) = tri.indices.get(3 * first..).and_then(|g| g.iter().min()) else {
        return;
    };
    let v = *v as usize;
    tri.positions.truncate(v);
    tri.indices.truncate(3 * first);
    if let Some(src) = &mut tri.source_face {
        src.truncate(first);
    }
    if let Some(n) = &mut prepared.normals {
        n.truncate(v);
    }
    if let Some(n) = &mut tri.attributes.normals {
        n.truncate(v);
    }
    if let Some(c) = &mut tri.attributes.colors {
        c.truncate(v);
    }
    if let Some(u) = &mut tri.attributes.uvs {
        u.truncate(v);
    }
    if let Some((n, p)) = &mut prepared.flat {
        n.truncate(first);
        p.truncate(first);
    }
}

/// What preparing the same polygons again (new normals settings) can take
/// from before.
#[derive(Default, Clone, Copy)]
pub struct Reuse<'a> {
    /// Crease normals through this setup, when its weighting is the scene's.
    pub crease: Option<&'a CreaseSetup>,
    /// The bounding sphere, which new normals never change.
    pub sphere: Option<Sphere>,
    /// The textures with their mipmaps, which new normals never change
    /// either (the faces, and so each triangle's texture, stay).
    pub textures: Option<&'a std::sync::Arc<TextureSet>>,
}

/// Whether preparing `mesh` for smooth shading in `scene` computes vertex
/// normals (the file has none, or the scene asks for them).
fn computes_normals(mesh: &PolyMesh, scene: &Scene) -> bool {
    !estimates(mesh, scene) && (scene.normals.recompute || mesh.attributes.normals.is_none())
}

/// Whether preparing `mesh` in `scene` estimates its normals from the
/// neighbours ([`meshlight_scene::NormalsSection::estimates`]: asked for,
/// or by default a cloud without normals or colours).
#[must_use]
pub fn estimates(mesh: &PolyMesh, scene: &Scene) -> bool {
    scene.normals.estimates(
        mesh.face_count(),
        mesh.attributes.normals.is_some(),
        mesh.attributes.colors.is_some(),
    )
}

/// A cloud without its invalid depth samples at exactly (0, 0, 0)
/// ([`meshlight_mesh::origin_samples`]), unless the scene's `[points]
/// keep_origin` keeps them, and how many were skipped. A mesh with faces,
/// or a cloud whose points at the origin are not misses, is left as it is.
#[must_use]
pub fn skip_origin_points(mesh: PolyMesh, scene: &Scene) -> (PolyMesh, usize) {
    if mesh.face_count() > 0 || scene.points.keep_origin {
        return (mesh, 0);
    }
    let Some(skipped) = meshlight_mesh::origin_samples(mesh.positions()) else {
        return (mesh, 0);
    };
    let (positions, _, _, a) = mesh.into_parts();
    let keep: Vec<bool> = positions.par_iter().map(|p| *p != Vec3::ZERO).collect();
    fn kept<T: Copy + Send + Sync>(v: &[T], keep: &[bool]) -> Vec<T> {
        v.iter()
            .zip(keep)
            .filter(|(_, k)| **k)
            .map(|(x, _)| *x)
            .collect()
    }
    let attributes = meshlight_mesh::VertexAttributes {
        normals: a.normals.map(|n| kept(&n, &keep)),
        colors: a.colors.map(|c| kept(&c, &keep)),
        uvs: a.uvs.map(|u| kept(&u, &keep)),
    };
    let mesh = PolyMesh::from_triangles(kept(&positions, &keep), Vec::new(), attributes)
        .expect("a subset of a valid cloud is valid");
    (mesh, skipped)
}

/// The note that says so.
#[must_use]
pub fn origin_note(skipped: usize) -> Option<String> {
    (skipped > 0).then(|| {
        format!(
            "{skipped} points at exactly (0, 0, 0) skipped: invalid depth samples (depth cameras write their misses there; [points] keep_origin = true keeps them)"
        )
    })
}

/// Whether a file read with this header can be drawn: its vertex element
/// has x and y (a missing z is the plane z = 0, and gives the note
/// returned). Without x or y the mesh view's zeros would draw a dot.
///
/// # Errors
/// [`PipelineError::NothingToDraw`] naming the element and what it has.
pub fn check_positions(header: &meshlight_ply::Header) -> Result<Option<String>, PipelineError> {
    let Some((element, missing)) = meshlight_ply::missing_axes(header) else {
        return Ok(None);
    };
    if missing.contains(&"x") || missing.contains(&"y") {
        let has: Vec<&str> = header
            .elements
            .iter()
            .find(|e| e.name == element)
            .map(|e| e.properties.iter().map(|p| p.name.as_str()).collect())
            .unwrap_or_default();
        return Err(PipelineError::NothingToDraw(format!(
            "element '{element}' has no x y z (its properties: {})",
            if has.is_empty() {
                "none".to_owned()
            } else {
                has.join(" ")
            }
        )));
    }
    Ok(
        (!missing.is_empty())
            .then(|| format!("element '{element}' has no z: drawn flat, at z = 0")),
    )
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

/// [`prepare`] for any shading mode, without orienting (a viewer orients
/// the polygons it keeps once, with [`orient`]): vertex normals when `smooth`, the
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
    meshlight_mesh::steps::finish(prepare_stepped(
        mesh,
        scene,
        smooth,
        flat,
        reuse,
        timings,
        &Pause::never(),
    ))
}

/// [`prepare_with`] in steps that stop at `pause`'s points: between its
/// passes (estimation, normals, flat data, tessellation, turning, the
/// sphere) and inside the estimation's and the crease normals'. The
/// same result; the times include the waits between steps.
///
/// # Errors
/// As [`prepare_with`].
pub async fn prepare_stepped(
    mesh: Cow<'_, PolyMesh>,
    scene: &Scene,
    smooth: bool,
    flat: bool,
    reuse: Reuse<'_>,
    timings: &mut Timings,
    pause: &Pause,
) -> Result<Prepared, PipelineError> {
    let t = Instant::now();
    let w = weighting(scene.normals.weighting);
    let primitive = primitive(&mesh, scene)?;
    // Estimated normals replace the file's; they come from the vertices
    // alone (a cloud, or a scan whose faces are broken).
    let estimated = smooth && estimates(&mesh, scene);
    let mesh = if estimated {
        let est = estimate_normals_stepped(mesh.positions(), &estimate_options(scene), pause).await;
        timings.add_ms("normals_knn_ms", est.knn_ms);
        timings.add_ms("normals_pca_ms", est.pca_ms);
        timings.add_ms("normals_orient_ms", est.orient_ms);
        let mut m = mesh.into_owned();
        m.attributes.normals = Some(est.normals);
        Cow::Owned(m)
    } else {
        mesh
    };
    // A file's normals that are (0, 0, 0) at some vertices (all zero is
    // none, see `PolyMesh::from_ply`) take the computed normal there.
    let mesh = match &mesh.attributes.normals {
        Some(n)
            if smooth
                && !computes_normals(&mesh, scene)
                && mesh.face_count() > 0
                && n.par_iter().any(|v| *v == Vec3::ZERO) =>
        {
            let fill = vertex_normals(mesh.positions(), mesh.faces(), w).normals;
            let mut m = mesh.into_owned();
            if let Some(n) = &mut m.attributes.normals {
                for (v, f) in n.iter_mut().zip(fill) {
                    if *v == Vec3::ZERO {
                        *v = f;
                    }
                }
            }
            Cow::Owned(m)
        }
        _ => mesh,
    };
    pause.point().await;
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
                s.normals_stepped(mesh.positions(), mesh.faces(), scene.normals.crease, pause)
                    .await
            }
            _ => {
                crease_normals_stepped(
                    mesh.positions(),
                    mesh.faces(),
                    w,
                    scene.normals.crease,
                    pause,
                )
                .await
            }
        };
        pause.point().await;
        match mesh {
            Cow::Owned(m) => m.split(c),
            Cow::Borrowed(m) => m.split_copy(c),
        }
    };
    timings.add("normals_ms", t);
    // Face colours (a PLY face element's, an MTL's Kd, an STL's attribute
    // bytes) are drawn as vertex colours, after the smooth normals.
    let mesh = mesh.face_colors_to_vertices();
    pause.point().await;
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
    pause.point().await;
    let t = Instant::now();
    let mut mesh = mesh;
    let images = std::mem::take(&mut mesh.textures);
    let (mut tri, tessellation) = tessellate(mesh);
    timings.add("tessellate_ms", t);
    let t = Instant::now();
    let textures = match (&reuse.textures, primitive) {
        (Some(kept), Primitive::Triangles) if !images.is_empty() => Some((*kept).clone()),
        (_, Primitive::Triangles) => texture_set(images, &tri).map(std::sync::Arc::new),
        _ => None,
    };
    if textures.is_some() {
        timings.add("textures_ms", t);
    }
    pause.point().await;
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
    pause.point().await;
    // The file's (or estimated) normals decide which side of a triangle is
    // lit: a triangle whose winding disagrees with them is drawn wound the
    // other way, so both renderers light it from the side they point to.
    let mut flat = flat;
    let turned = match (&normals, computed, primitive) {
        (Some(n), false, Primitive::Triangles) => {
            turn_to_normals(&mut tri, n, flat.as_mut().map(|f| &mut f.0))
        }
        _ => 0,
    };
    pause.point().await;
    let report = PrepareReport {
        tessellation,
        orientation: None,
        turned_triangles: turned,
        estimated_normals: estimated,
    };
    let mut prepared = finish(tri, normals, flat, primitive, report, reuse);
    prepared.textures = textures;
    Ok(prepared)
}

/// Reverses every triangle whose (area-weighted) normal points against the
/// sum of its corners' `normals`, and its flat normal with it. Returns how
/// many were turned.
fn turn_to_normals(tri: &mut TriMesh, normals: &[Vec3], flat: Option<&mut Vec<Vec3>>) -> usize {
    let p = &tri.positions;
    let against: Vec<bool> = tri
        .indices
        .par_chunks_exact(3)
        .map(|t| {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
            let face = (p[b] - p[a]).cross(p[c] - p[a]);
            face.dot(normals[a] + normals[b] + normals[c]) < 0.0
        })
        .collect();
    let turned = against.par_iter().filter(|&&x| x).count();
    if turned == 0 {
        return 0;
    }
    tri.indices
        .par_chunks_exact_mut(3)
        .zip(against.par_iter())
        .for_each(|(t, &x)| {
            if x {
                t.swap(1, 2);
            }
        });
    if let Some(f) = flat {
        f.par_iter_mut()
            .zip(against.par_iter())
            .for_each(|(n, &x)| {
                if x {
                    *n = -*n;
                }
            });
    }
    turned
}

/// The sphere, and the prepared mesh.
fn finish(
    tri: TriMesh,
    normals: Option<Vec<Vec3>>,
    flat: Option<(Vec<Vec3>, Vec<Vec3>)>,
    primitive: Primitive,
    report: PrepareReport,
    reuse: Reuse<'_>,
) -> Prepared {
    // Splitting and tessellating add no positions, only copies: the sphere of
    // the polygons' positions is the sphere of these (Ritter's pass keeps each
    // point it has seen inside, so the copies at the end never grow it).
    // Triangles are framed by the vertices they use: a stray vertex that no
    // face references changes nothing in the picture.
    let unit = Sphere {
        center: Vec3::ZERO,
        radius: 1.0,
    };
    let (sphere, bounds) = match primitive {
        Primitive::Triangles if tri.triangle_count() > 0 => {
            let s = reuse.sphere.unwrap_or_else(|| {
                Sphere::around_referenced(&tri.positions, &tri.indices).unwrap_or(unit)
            });
            (s, s)
        }
        _ => {
            let all = Sphere::around(&tri.positions).unwrap_or(unit);
            // A robust sphere of no size (one point, or most of them in
            // one place) frames nothing: the whole bound does.
            let framed = reuse.sphere.unwrap_or_else(|| {
                Sphere::robust(&tri.positions, 0.995)
                    .filter(|s| s.radius > 0.0)
                    .unwrap_or(all)
            });
            (framed, all)
        }
    };
    Prepared {
        primitive,
        report,
        tri,
        normals,
        flat,
        sphere,
        bounds,
        ground_from: None,
        closed_outward: false,
        textures: None,
    }
}

/// The textures of a mesh about to be tessellated into `tri`: each image
/// with its mipmaps (on all cores), and each triangle's image from its
/// face's. `None` without images or texture coordinates.
fn texture_set(images: meshlight_ply::Textures, tri: &TriMesh) -> Option<TextureSet> {
    if images.is_empty() || tri.attributes.uvs.is_none() {
        return None;
    }
    let textures: Vec<meshlight_shading::Texture> = images
        .images
        .par_iter()
        .filter_map(|i| {
            meshlight_shading::Texture::new(&i.name, i.width, i.height, &i.rgba, i.v_up)
        })
        .collect();
    if textures.len() != images.images.len() {
        return None;
    }
    let per_triangle = images.per_face.map(|faces| {
        (0..tri.triangle_count())
            .into_par_iter()
            .map(|t| {
                faces
                    .get(tri.source_of(t))
                    .copied()
                    .unwrap_or(TextureSet::NONE)
            })
            .collect()
    });
    Some(TextureSet {
        textures,
        per_triangle,
    })
}
