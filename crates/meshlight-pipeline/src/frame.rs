//! Each frame's camera and rasterizer settings, and rendering it.

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use meshlight_raster::{Image, PointSize, RasterMesh, RasterPoints, RenderSettings, ShadingMode};
use meshlight_scene::{ProjectionKind, Scene};
use meshlight_shading::{Camera, orbit_eye, up_frame};

use crate::{PipelineError, Prepared, Primitive};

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
/// An orbit (azimuth, elevation) turns around the scene's up axis: the
/// y-up orbit is turned by [`up_frame`].
#[must_use]
pub fn camera(scene: &Scene, center: Vec3, radius: f32, aspect: f32, azimuth: f32) -> Camera {
    let c = &scene.camera;
    let projection = scene.projection(2.0 * radius);
    let up = Vec3::from_array(c.up);
    let frame = up_frame(up);
    // Turns a point of the y-up orbit about the target (nothing to do for +y,
    // which keeps its bytes).
    let turn = |target: Vec3, p: Vec3| {
        if frame == glam::Quat::IDENTITY {
            p
        } else {
            target + frame * (p - target)
        }
    };
    let target = c.target.map_or(center, Vec3::from_array);
    let eye = match (c.eye, c.distance) {
        (Some(eye), _) => Some(Vec3::from_array(eye)),
        (None, Some(d)) => Some(turn(target, orbit_eye(target, d, azimuth, c.elevation))),
        (None, None) => None,
    };
    match eye {
        Some(eye) => Camera::looking_at(eye, target, up, projection, center, radius),
        None => {
            // Frame the sphere, widened to stay whole around another target.
            let r = radius + (target - center).length();
            let mut cam = Camera::framing(target, r, projection, azimuth, c.elevation, aspect);
            cam.eye = turn(target, cam.eye);
            cam.up = if c.elevation.abs() < 89.999 {
                up
            } else if frame == glam::Quat::IDENTITY {
                cam.up
            } else {
                frame * cam.up
            };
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
pub fn settings_for(prepared: &Prepared, scene: &Scene, mut cam: Camera) -> RenderSettings {
    let (model, center, radius) = world_frame(prepared, scene);
    if prepared.bounds != prepared.sphere {
        // Framed by a robust sphere: the depth range still takes in every
        // point, so the strays outside it are drawn.
        let c = model.transform_point3(prepared.bounds.center);
        let r = prepared.bounds.radius * model.x_axis.truncate().length();
        let d = (cam.eye - c).length();
        cam.far = cam.far.max(d + r);
        cam.near = cam.near.min((d - r).max(cam.far * 1e-5));
    }
    let r = &scene.render;
    let to_world = cam.view().inverse();
    let sections = scene.light_sections();
    let lights = sections
        .iter()
        .map(|l| l.light().to_world(to_world))
        .collect();
    let casting: Vec<bool> = sections.iter().map(|l| l.shadows).collect();
    let shadows = if casting.iter().any(|&c| c) {
        Some(meshlight_raster::Shadows {
            casting,
            map_size: r.shadow_map_size,
            softness: r.shadow_softness,
            bias: r.shadow_bias,
            bounds: (center, radius),
            casters: prepared
                .ground_from
                .unwrap_or_else(|| prepared.tri.triangle_count()),
            closed: prepared.closed_outward,
        })
    } else {
        None
    };
    RenderSettings {
        width: r.width,
        height: r.height,
        model,
        camera: cam,
        lights,
        material: scene.material(),
        vertex_colors: scene.material.vertex_colors,
        textures: scene.material.texture,
        texture_ambient: scene.material.texture_ambient,
        shading: ShadingMode::from(r.shading),
        specular: r.specular_model.into(),
        background: r.background.vec(),
        two_sided: r.two_sided,
        cull: r.cull,
        samples: r.samples,
        gamma: r.gamma,
        shadows,
        ground: ground_material(prepared, scene),
        edl: edl_of(prepared, scene),
    }
}

/// Eye-dome lighting for the prepared mesh, as the scene's `edl` says: for
/// `"auto"`, points drawn unlit (a cloud without normals); never a mesh.
#[must_use]
pub fn edl_of(prepared: &Prepared, scene: &Scene) -> Option<meshlight_raster::Edl> {
    let r = &scene.render;
    let unlit = prepared.normals.is_none();
    (prepared.primitive == Primitive::Points && r.edl.or(unlit)).then_some(meshlight_raster::Edl {
        strength: r.edl_strength,
        radius: r.edl_radius,
    })
}

/// The ground's own material, when it needs one: a `ground_color` on a mesh
/// drawn without vertex colours (with them, the ground's vertices carry
/// the colour).
fn ground_material(prepared: &Prepared, scene: &Scene) -> Option<meshlight_raster::Ground> {
    let first_triangle = prepared.ground_from?;
    let color = scene.render.ground_color?;
    let colored = scene.material.vertex_colors && prepared.tri.attributes.colors.is_some();
    (!colored).then(|| meshlight_raster::Ground {
        first_triangle,
        material: scene.material().with_color(color.vec()),
    })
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
        texture: match (&prepared.textures, &prepared.tri.attributes.uvs) {
            (Some(set), Some(uvs)) => Some(meshlight_raster::MeshTexture { uvs, set }),
            _ => None,
        },
    }
}

/// The prepared mesh's vertices as the point renderer sees them.
#[must_use]
pub fn raster_points(prepared: &Prepared) -> RasterPoints<'_> {
    RasterPoints {
        positions: &prepared.tri.positions,
        normals: prepared.normals.as_deref(),
        colors: prepared.tri.attributes.colors.as_deref(),
    }
}

/// How big the splats of the prepared points are in a frame: the scene's
/// `point_radius` (world units) or `point_size` (pixels), else a diameter
/// from the point density: `2 sqrt(A / N)` pixels, clamped to [1, 32], where
/// A is the area of the bounding sphere's projected disc in output pixels
/// and N the number of points. N points spread evenly over the disc are
/// `sqrt(A / N)` apart, so splats twice that wide close the gaps (also for
/// a closed surface, whose front half holds about half the points).
#[must_use]
pub fn point_size(prepared: &Prepared, scene: &Scene, settings: &RenderSettings) -> PointSize {
    let r = &scene.render;
    if let Some(radius) = r.point_radius {
        return PointSize::World(radius);
    }
    if let Some(d) = r.point_size {
        return PointSize::Pixels(d);
    }
    PointSize::Pixels(density_point_size(prepared, settings))
}

/// The splat diameter in output pixels that [`point_size`] gives when the
/// scene sets none (the density rule).
#[must_use]
pub fn density_point_size(prepared: &Prepared, settings: &RenderSettings) -> f32 {
    let (w, h) = (settings.width as f32, settings.height as f32);
    let cam = &settings.camera;
    let center = settings.model.transform_point3(prepared.sphere.center);
    let scale = settings.model.x_axis.truncate().length();
    let clip = cam.view_projection(w / h) * center.extend(1.0);
    let p11 = cam.projection_matrix(w / h).y_axis.y;
    let disc = prepared.sphere.radius * scale * p11 * 0.5 * h / clip.w.max(1e-6);
    let n = prepared.tri.positions.len().max(1) as f32;
    let area = std::f32::consts::PI * disc * disc;
    let d = 2.0 * (area / n).sqrt();
    if d.is_finite() {
        d.clamp(1.0, 32.0)
    } else {
        1.0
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
) -> Result<(Image, meshlight_raster::Stats), PipelineError> {
    let settings = frame_settings(prepared, scene, azimuth);
    render_with(prepared, scene, &settings)
}

/// Renders the prepared mesh with these settings (triangles or points, as
/// it was prepared) with the CPU rasterizer.
///
/// # Errors
/// When the scene's sizes do not fit the rasterizer.
pub fn render_with(
    prepared: &Prepared,
    scene: &Scene,
    settings: &RenderSettings,
) -> Result<(Image, meshlight_raster::Stats), PipelineError> {
    check_memory(scene, settings)?;
    if prepared.primitive == Primitive::Triangles && prepared.tri.triangle_count() == 0 {
        // Faces, but none with an area: an empty picture would say nothing.
        return Err(PipelineError::NothingToDraw(
            "every face of the mesh is degenerate".into(),
        ));
    }
    Ok(match prepared.primitive {
        Primitive::Triangles => {
            meshlight_raster::render_with_stats(&raster_mesh(prepared), settings)?
        }
        Primitive::Points => meshlight_raster::render_points(
            &raster_points(prepared),
            settings,
            point_size(prepared, scene, settings),
        )?,
    })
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

/// An error, before anything is allocated, when a render with these
/// settings would not fit in the memory this process may still use.
///
/// # Errors
/// [`PipelineError::OutOfMemory`].
pub fn check_memory(scene: &Scene, settings: &RenderSettings) -> Result<(), PipelineError> {
    let maps = scene.light_sections().iter().filter(|l| l.shadows).count() as u64 * 6;
    let need = crate::render_bytes(
        settings.width,
        settings.height,
        settings.samples,
        maps,
        scene.render.shadow_map_size,
    );
    // Small renders (the usual case) skip the look-up.
    if need < 256 << 20 {
        return Ok(());
    }
    crate::check_fits(
        need,
        settings.width,
        settings.height,
        crate::available_bytes(),
    )
}
