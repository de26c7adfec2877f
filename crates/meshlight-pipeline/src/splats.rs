//! 3D Gaussian Splatting scenes from a file to an image: recognised from
//! the header, read whole, framed by a robust sphere of their centres, and
//! drawn by `meshlight_splat`'s CPU renderer. Splats carry their own
//! radiance: the scene's lights, shadows and ground do not apply.

use glam::Vec3;
use meshlight_mesh::Sphere;
use meshlight_ply::{Header, ReadOptions, Warning};
use meshlight_raster::Image;
use meshlight_scene::Scene;
use meshlight_splat::{Gaussians, SplatTimings};
use rayon::prelude::*;

use crate::PipelineError;

/// Whether a file's header declares a splat scene (plain or PlayCanvas's
/// compressed layout).
#[must_use]
pub fn is_splat_scene(header: &Header) -> bool {
    meshlight_splat::is_splat_scene(&header.elements)
}

/// Whether a file's bytes begin with a header that declares a splat scene.
/// A header that cannot be read is no splat scene: the mesh reader then
/// says what is wrong with it.
#[must_use]
pub fn declares_splats(bytes: &[u8], opts: &ReadOptions<'_>) -> bool {
    meshlight_ply::read_header(bytes, opts).is_ok_and(|(h, _)| is_splat_scene(&h))
}

/// Reads a splat scene (the header said it is one).
///
/// # Errors
/// [`PipelineError::Ply`] for what the reader refuses,
/// [`PipelineError::NothingToDraw`] naming what makes it no splat scene
/// (an f_rest count of no SH degree, say).
pub fn read_gaussians(
    bytes: &[u8],
    opts: &ReadOptions<'_>,
) -> Result<(Gaussians, Vec<Warning>), PipelineError> {
    let mut data = meshlight_ply::read(bytes, opts)?;
    let warnings = std::mem::take(&mut data.warnings);
    let g = Gaussians::from_ply(data).map_err(|e| PipelineError::NothingToDraw(e.to_string()))?;
    Ok((g, warnings))
}

/// A splat scene's up axis: captures come in COLMAP's camera frame, y
/// down, so up is -y unless the scene file or a flag said otherwise
/// (`up_given`).
pub fn default_up(scene: &mut Scene, up_given: bool) {
    if !up_given {
        scene.camera.up = [0.0, -1.0, 0.0];
    }
}

/// The sphere a splat scene is framed by: the smallest around the centres'
/// median that holds 99.5% of them (stray splats far out do not shrink the
/// scene), or the unit sphere when there are none.
#[must_use]
pub fn splat_sphere(g: &Gaussians) -> Sphere {
    let finite: Vec<Vec3> = g
        .means
        .par_iter()
        .copied()
        .filter(|p| p.is_finite())
        .collect();
    Sphere::robust(&finite, 0.995)
        .filter(|s| s.radius > 0.0)
        .or_else(|| Sphere::around(&finite))
        .unwrap_or(Sphere {
            center: Vec3::ZERO,
            radius: 1.0,
        })
}

/// The camera of a scene's frame around `sphere` at `azimuth`, for an
/// image of the scene's size. With `camera.fit` (the default) the scene's
/// camera is in the unit sphere's frame, as for a mesh.
#[must_use]
pub fn splat_camera(scene: &Scene, sphere: Sphere, azimuth: f32) -> meshlight_shading::Camera {
    let aspect = scene.render.width as f32 / scene.render.height.max(1) as f32;
    if !scene.camera.fit {
        return crate::camera(scene, sphere.center, sphere.radius, aspect, azimuth);
    }
    to_world(
        crate::camera(scene, Vec3::ZERO, 1.0, aspect, azimuth),
        sphere,
    )
}

/// A camera of the unit sphere's frame (a fitted scene's, as
/// [`crate::world_frame`] gives it) in the frame of the splats themselves,
/// around `sphere`: splats are drawn where they are, not moved.
#[must_use]
pub fn to_world(mut cam: meshlight_shading::Camera, sphere: Sphere) -> meshlight_shading::Camera {
    let r = sphere.radius;
    cam.eye = sphere.center + cam.eye * r;
    cam.target = sphere.center + cam.target * r;
    cam.near *= r;
    cam.far *= r;
    if let meshlight_shading::Projection::Orthographic { height } = &mut cam.projection {
        *height *= r;
    }
    cam
}

/// One frame of a splat scene framed by `sphere` ([`splat_sphere`], found
/// once for every frame): the scene's size and supersampling, its
/// background behind the splats.
#[must_use]
pub fn render_gaussians(
    g: &Gaussians,
    sphere: Sphere,
    scene: &Scene,
    azimuth: f32,
) -> (Image, SplatTimings) {
    render_camera(g, &splat_camera(scene, sphere, azimuth), scene)
}

/// One frame of a splat scene as `cam` sees it, at the scene's size and
/// supersampling, over its background.
#[must_use]
pub fn render_camera(
    g: &Gaussians,
    cam: &meshlight_shading::Camera,
    scene: &Scene,
) -> (Image, SplatTimings) {
    let r = &scene.render;
    let s = r.samples.max(1);
    let bg = Vec3::from_array(r.background.0);
    let (img, timings) = meshlight_splat::render(g, cam, r.width * s, r.height * s, bg);
    (resolve(&img, s), timings)
}

/// The supersampled image averaged `s` x `s`, clamped and rounded to 8 bits.
fn resolve(img: &meshlight_splat::SplatImage, s: u32) -> Image {
    let (w, h) = (img.width / s, img.height / s);
    let s = s as usize;
    let wide = img.width as usize;
    let mut rgba = vec![0u8; (w * h * 4) as usize];
    rgba.par_chunks_exact_mut(4 * w as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, px) in row.chunks_exact_mut(4).enumerate() {
                let mut sum = Vec3::ZERO;
                for dy in 0..s {
                    let start = (y * s + dy) * wide + x * s;
                    sum += img.rgb[start..start + s].iter().copied().sum::<Vec3>();
                }
                let c = sum / (s * s) as f32;
                let byte = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
                px.copy_from_slice(&[byte(c.x), byte(c.y), byte(c.z), 255]);
            }
        });
    Image {
        width: w,
        height: h,
        rgba,
    }
}
