//! What the viewer draws over the mesh, as world-space line segments: the
//! wireframe's edges, normals, light gizmos and the lighting inspector's
//! vectors; and moving a light's handle with the mouse.

use glam::{Mat3, Mat4, Vec3};
use meshlight_shading::{Camera, Light, LightKind};
use rayon::prelude::*;

use crate::{Ray, pixel_ray};

/// A coloured line segment in world space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// One end.
    pub a: Vec3,
    /// The other end.
    pub b: Vec3,
    /// RGBA, 8 bits per channel.
    pub color: [u8; 4],
}

/// The edges to draw for a wireframe, as pairs of vertex indices, each edge
/// once (sorted). With `source_face` (the triangle to polygon map of a
/// tessellated mesh), the diagonals cut inside a polygon are left out, so a
/// quad mesh shows its quads. Triangles of one polygon are expected to be
/// consecutive, as tessellation writes them.
#[must_use]
pub fn wire_edges(indices: &[u32], source_face: Option<&[u32]>) -> Vec<u32> {
    let (tris, _) = indices.as_chunks::<3>();
    let same_polygon_has = |t: usize, a: u32, b: u32| -> bool {
        let Some(src) = source_face else {
            return false;
        };
        let f = src[t];
        let has = |u: usize| {
            let [x, y, z] = tris[u];
            (x == a && y == b) || (y == a && z == b) || (z == a && x == b)
        };
        let mut u = t;
        while u > 0 && src[u - 1] == f {
            u -= 1;
            if has(u) {
                return true;
            }
        }
        let mut u = t + 1;
        while u < tris.len() && src[u] == f {
            if has(u) {
                return true;
            }
            u += 1;
        }
        false
    };
    let mut keys: Vec<u64> = tris
        .par_iter()
        .enumerate()
        .with_min_len(1 << 14)
        .flat_map_iter(|(t, &[a, b, c])| {
            [(a, b), (b, c), (c, a)]
                .into_iter()
                .filter(move |&(x, y)| x != y && !same_polygon_has(t, y, x))
                .map(|(x, y)| (u64::from(x.min(y)) << 32) | u64::from(x.max(y)))
        })
        .collect();
    keys.par_sort_unstable();
    keys.dedup();
    let mut out = Vec::with_capacity(keys.len() * 2);
    for k in keys {
        out.push((k >> 32) as u32);
        out.push(k as u32);
    }
    out
}

/// Normals drawn as segments of `length` from their points (both in model
/// space, carried to the world by `model`), at most about `max` of them: every
/// k-th one when there are more. Returns the segments and k.
#[must_use]
pub fn normal_segments(
    points: &[Vec3],
    normals: &[Vec3],
    model: Mat4,
    length: f32,
    max: usize,
    color: [u8; 4],
) -> (Vec<Segment>, usize) {
    let n = points.len().min(normals.len());
    let stride = n.div_ceil(max.max(1)).max(1);
    let normal_matrix = Mat3::from_mat4(model).inverse().transpose();
    let segments = (0..n)
        .into_par_iter()
        .step_by(stride)
        .map(|i| {
            let a = model.transform_point3(points[i]);
            let d = (normal_matrix * normals[i]).normalize_or_zero();
            Segment {
                a,
                b: a + d * length,
                color,
            }
        })
        .collect();
    (segments, stride)
}

/// Where a light's drag handle sits in the world: a point or spot light's
/// position; for a directional light, a point on the sphere of radius
/// `1.6 radius` around `center`, on the side the light comes from.
#[must_use]
pub fn light_handle(light: &Light, center: Vec3, radius: f32) -> Vec3 {
    light_handle_at(light, center, radius, REACH)
}

/// How far from the centre (in radii) a directional light's handle sits
/// when the view leaves it room.
pub const REACH: f32 = 1.6;

/// [`light_handle`] with a directional light's handle `reach` radii from
/// the centre (any point on that ray gives the light the same direction).
#[must_use]
pub fn light_handle_at(light: &Light, center: Vec3, radius: f32, reach: f32) -> Vec3 {
    match light.kind {
        LightKind::Point { position } | LightKind::Spot { position, .. } => position,
        LightKind::Directional { direction } => {
            center - direction.normalize_or(Vec3::NEG_Z) * reach * radius
        }
    }
}

/// The reach (radii from the centre, at most [`REACH`]) at which a
/// directional light's handle shows inside the view of `camera` (within
/// 85% of the image's half-width and half-height), so that it can be
/// grabbed: a light from behind the camera would otherwise put it beside
/// or behind the eye. Steps in by a tenth of a radius down to 0.3; when no
/// reach is inside, [`REACH`]. Other lights: [`REACH`] (unused).
#[must_use]
pub fn handle_reach(light: &Light, center: Vec3, radius: f32, camera: &Camera, aspect: f32) -> f32 {
    let LightKind::Directional { direction } = light.kind else {
        return REACH;
    };
    let d = direction.normalize_or(Vec3::NEG_Z);
    let vp = camera.view_projection(aspect);
    (0..=13)
        .map(|k| REACH - 0.1 * k as f32)
        .find(|t| {
            let c = vp * (center - d * t * radius).extend(1.0);
            c.w > 0.0 && (c.x / c.w).abs() <= 0.85 && (c.y / c.w).abs() <= 0.85
        })
        .unwrap_or(REACH)
}

/// A spot light's second handle, on its axis: dragging it aims the spot.
#[must_use]
pub fn spot_aim_handle(light: &Light, radius: f32) -> Option<Vec3> {
    match light.kind {
        LightKind::Spot {
            position,
            direction,
            ..
        } => Some(position + direction.normalize_or(Vec3::NEG_Z) * 0.5 * radius),
        _ => None,
    }
}

/// Unit vectors spanning the plane perpendicular to `d`.
fn basis(d: Vec3) -> (Vec3, Vec3) {
    let d = d.normalize_or(Vec3::Z);
    let other = if d.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
    let u = d.cross(other).normalize();
    (u, d.cross(u))
}

/// A light drawn in the scene, sized by the mesh's `radius`: a star at a
/// point light; an arrow along a directional light's direction, ending at
/// the bounding sphere; for a spot, the star, its axis and the cone's outline
/// at the cutoff.
#[must_use]
pub fn light_gizmo(light: &Light, center: Vec3, radius: f32, color: [u8; 4]) -> Vec<Segment> {
    light_gizmo_at(light, center, radius, color, REACH)
}

/// [`light_gizmo`] with a directional light's handle (the arrow's tail)
/// `reach` radii out ([`light_handle_at`]).
#[must_use]
pub fn light_gizmo_at(
    light: &Light,
    center: Vec3,
    radius: f32,
    color: [u8; 4],
    reach: f32,
) -> Vec<Segment> {
    let mut out = Vec::new();
    let mut seg = |a: Vec3, b: Vec3| out.push(Segment { a, b, color });
    let star = |seg: &mut dyn FnMut(Vec3, Vec3), p: Vec3| {
        let r = 0.06 * radius;
        for d in [Vec3::X, Vec3::Y, Vec3::Z] {
            seg(p - d * r, p + d * r);
        }
        let k = r * 0.6;
        for d in [
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(1.0, -1.0, 1.0),
            Vec3::new(-1.0, 1.0, 1.0),
            Vec3::new(-1.0, -1.0, 1.0),
        ] {
            seg(p - d * k, p + d * k);
        }
    };
    match light.kind {
        LightKind::Point { position } => star(&mut seg, position),
        LightKind::Directional { direction } => {
            let d = direction.normalize_or(Vec3::NEG_Z);
            let tail = light_handle_at(light, center, radius, reach);
            // The head stays short of the tail when the tail comes in close.
            let head = center - d * 1.05f32.min(reach - 0.2) * radius;
            seg(tail, head);
            let (u, w) = basis(d);
            let back = head - d * 0.12 * radius;
            for e in [u, -u, w, -w] {
                seg(head, back + e * 0.05 * radius);
            }
            star(&mut seg, tail);
        }
        LightKind::Spot {
            position,
            direction,
            cutoff_degrees,
            ..
        } => {
            star(&mut seg, position);
            let d = direction.normalize_or(Vec3::NEG_Z);
            let len = 0.5 * radius;
            seg(position, position + d * len);
            let cut = cutoff_degrees.clamp(0.0, 89.0).to_radians();
            let (u, w) = basis(d);
            let ring_r = len * cut.tan();
            let ring_c = position + d * len;
            let steps = 24;
            let at = |k: usize| {
                let a = k as f32 / steps as f32 * std::f32::consts::TAU;
                ring_c + (u * a.cos() + w * a.sin()) * ring_r
            };
            for k in 0..steps {
                seg(at(k), at(k + 1));
            }
            for k in [0, steps / 4, steps / 2, 3 * steps / 4] {
                seg(position, at(k));
            }
        }
    }
    out
}

/// Where the plane through `anchor`, parallel to the image plane, meets
/// the ray through pixel `(x, y)`: dragging a handle with the cursor moves it
/// there, so it stays under the cursor.
#[must_use]
pub fn drag_in_view_plane(
    camera: &Camera,
    anchor: Vec3,
    x: f32,
    y: f32,
    width: f32,
    height: f32,
) -> Vec3 {
    let ray: Ray = pixel_ray(camera, x, y, width, height);
    let n = (camera.target - camera.eye).normalize_or(Vec3::NEG_Z);
    let denom = ray.dir.dot(n);
    if denom.abs() < 1e-8 {
        return anchor;
    }
    // The ray as a line: a handle nearer than the near plane (where rays start) still moves.
    let t = (anchor - ray.origin).dot(n) / denom;
    if !t.is_finite() {
        return anchor;
    }
    ray.at(t)
}
