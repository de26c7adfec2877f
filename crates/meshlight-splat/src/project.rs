//! Each splat taken to the image, as the reference's `preprocessCUDA` does:
//! Σ = R S Sᵀ Rᵀ, the EWA projection J W Σ Wᵀ Jᵀ with 0.3 added to its
//! diagonal, the conic (its inverse), a 3σ radius, and the SH colour seen
//! from the camera.

use glam::{Mat3, Vec2, Vec3};
use meshlight_shading::{Camera, Projection};
use rayon::prelude::*;

use crate::Gaussians;

/// How the camera maps its frame to pixels (the reference's camera frame:
/// x right, y down, z forward).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection2 {
    /// World to camera (rows: right, down, forward).
    pub rotation: Mat3,
    /// The camera's position in its own frame's axes, negated: `t = R p + offset`.
    pub offset: Vec3,
    /// Pixels per unit of `x / z` (perspective) or of `x` (orthographic).
    pub focal: Vec2,
    /// The pixel at the view's centre (pixel centres are whole numbers).
    pub center: Vec2,
    /// `tan` of half the field of view, across and up (perspective).
    pub tan_half_fov: Vec2,
    /// Orthographic: no perspective terms.
    pub orthographic: bool,
    /// Splats nearer than this (in front of the camera) are left out.
    pub near: f32,
    /// The camera's position (the SH colours' directions start there).
    pub eye: Vec3,
}

impl Projection2 {
    /// The projection of `camera` onto a `width` x `height` image.
    #[must_use]
    pub fn new(camera: &Camera, width: u32, height: u32) -> Projection2 {
        let (w, h) = (width.max(1) as f32, height.max(1) as f32);
        let view = camera.view();
        let p = camera.projection_matrix(w / h);
        // OpenGL's view frame (x right, y up, -z forward) to the reference's.
        let flip = Mat3::from_diagonal(Vec3::new(1.0, -1.0, -1.0));
        let rotation = flip * Mat3::from_mat4(view);
        let offset = flip * view.w_axis.truncate();
        let focal = Vec2::new(p.x_axis.x * w / 2.0, p.y_axis.y * h / 2.0);
        Projection2 {
            rotation,
            offset,
            focal,
            center: Vec2::new((w - 1.0) / 2.0, (h - 1.0) / 2.0),
            tan_half_fov: Vec2::new(1.0 / p.x_axis.x, 1.0 / p.y_axis.y),
            orthographic: matches!(camera.projection, Projection::Orthographic { .. }),
            near: camera.near,
            eye: camera.eye,
        }
    }
}

/// One splat on the image.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Projected {
    /// Its centre, in pixels.
    pub mean: Vec2,
    /// The inverse of its 2-D covariance: (a, b, c) of a x² + 2 b x y + c y².
    pub conic: Vec3,
    /// Its 3σ radius in pixels (0: not drawn).
    pub radius: u32,
    /// Its depth along the view (the sort key).
    pub depth: f32,
    /// Its opacity.
    pub opacity: f32,
    /// Its colour seen from the camera.
    pub color: Vec3,
}

/// The 3-D covariance R S Sᵀ Rᵀ of a splat.
#[must_use]
pub fn covariance(scale: Vec3, rotation: glam::Quat) -> Mat3 {
    let m = Mat3::from_quat(rotation) * Mat3::from_diagonal(scale);
    m * m.transpose()
}

/// Every splat projected (radius 0 for those not drawn: behind the near
/// plane, or of no area), on all cores.
#[must_use]
pub fn project(g: &Gaussians, proj: &Projection2) -> Vec<Projected> {
    (0..g.len())
        .into_par_iter()
        .with_min_len(1 << 12)
        .map(|i| project_one(g, proj, i))
        .collect()
}

/// Splat `i` projected.
fn project_one(g: &Gaussians, proj: &Projection2, i: usize) -> Projected {
    let mean = g.means[i];
    let t = proj.rotation * mean + proj.offset;
    if !t.is_finite() || t.z <= proj.near {
        return Projected::default();
    }
    let sigma = covariance(g.scales[i], g.rotations[i]);
    let (f, w) = (proj.focal, proj.rotation);
    // The Jacobian's rows (its third is zero).
    let (j0, j1) = if proj.orthographic {
        (Vec3::new(f.x, 0.0, 0.0), Vec3::new(0.0, f.y, 0.0))
    } else {
        // The reference clamps the direction to 1.3 times the view's edge.
        let lim = 1.3 * proj.tan_half_fov;
        let tx = (t.x / t.z).clamp(-lim.x, lim.x) * t.z;
        let ty = (t.y / t.z).clamp(-lim.y, lim.y) * t.z;
        (
            Vec3::new(f.x / t.z, 0.0, -f.x * tx / (t.z * t.z)),
            Vec3::new(0.0, f.y / t.z, -f.y * ty / (t.z * t.z)),
        )
    };
    // T = J W: its rows are the Jacobian's rows times W.
    let (r0, r1) = (w.transpose() * j0, w.transpose() * j1);
    let (s0, s1) = (sigma * r0, sigma * r1);
    let a = r0.dot(s0) + 0.3;
    let b = r0.dot(s1);
    let c = r1.dot(s1) + 0.3;
    let det = a * c - b * b;
    if det == 0.0 || !det.is_finite() {
        return Projected::default();
    }
    let conic = Vec3::new(c / det, -b / det, a / det);
    let mid = 0.5 * (a + c);
    let spread = (mid * mid - det).max(0.1).sqrt();
    let (l1, l2) = (mid + spread, mid - spread);
    let radius = (3.0 * l1.max(l2).sqrt()).ceil();
    let xy = if proj.orthographic {
        proj.center + f * Vec2::new(t.x, t.y)
    } else {
        proj.center + f * Vec2::new(t.x / t.z, t.y / t.z)
    };
    let dir = (mean - proj.eye).normalize_or_zero();
    Projected {
        mean: xy,
        conic,
        radius: if radius.is_finite() { radius as u32 } else { 0 },
        depth: t.z,
        opacity: g.opacities[i],
        color: crate::sh::color(&g.sh_of(i), g.sh_degree, dir),
    }
}
