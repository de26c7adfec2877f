//! Shadow maps: each shadowed light's depth map, drawn by this crate's own
//! rasterizer from the light, and the visibility `v` in [0, 1] of a world
//! point, filtered over a square of texels (percentage-closer filtering).
//!
//! - A directional light gets an orthographic map fitted to the casters'
//!   bounding sphere along its direction.
//! - A spot light gets a perspective map from its position, its field of view
//!   the cone (twice the cutoff, at most 170 degrees).
//! - A point light gets a cube map: six 90-degree perspective faces; a point
//!   is looked up in the face of the major axis of its direction from the
//!   light. A face that cannot see the casters' bounding sphere is left
//!   empty (lit).
//!
//! Bias (against shadow acne, the surface shadowing itself): the receiver
//! point is moved off its surface before it is compared, by
//! `texel * sin(theta)` along its normal and by `texel * b` towards the light,
//! where `texel` is the world size of one map texel at the point, `theta` is
//! the angle between the normal and the source vector, and `b` is
//! `shadow_bias` when it is set, else `min(1 + (1 + r) tan(theta), 8 + 4 r)`
//! with `r` the filter radius (slope scaled: the filter's outer taps lie `r`
//! texels away, where a tilted surface is `r tan(theta)` texels deeper; the
//! constant texel covers a faceted surface lying inside the smooth one its
//! normals describe).
//! Facing the light both offsets are about a texel, so a surface resting on
//! another still casts a contact shadow (no peter-panning).

use glam::{Mat4, Vec3, Vec4};
use meshlight_shading::{BATCH, Batch, Light, LightKind};
use wide::f32x8;

use std::sync::atomic::{AtomicU32, Ordering};

use crate::raster::{Screen, cube_depth_maps, depth_bits, each3};

/// How shadows are drawn for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Shadows {
    /// Per light of [`crate::RenderSettings::lights`]: whether it casts
    /// shadows (a light past the end does not).
    pub casting: Vec<bool>,
    /// The side of each depth map in texels.
    pub map_size: u32,
    /// The filter radius in texels: `v` is the share of the `(2r + 1)^2`
    /// texels around the point that see it.
    pub softness: u32,
    /// The bias towards the light in texels; `None`: slope-scaled (see the
    /// module's documentation).
    pub bias: Option<f32>,
    /// The casters' bounding sphere in world space (centre, radius), which
    /// the directional and spot maps are fitted to.
    pub bounds: (Vec3, f32),
    /// The triangles that cast shadows: the first `casters` (a ground plane
    /// after them receives shadows and casts none).
    pub casters: usize,
    /// The casters bound closed surfaces facing outwards, so the maps skip
    /// the faces turned away from the light (the nearest surface along any
    /// ray is a front face): half the triangles.
    pub closed: bool,
}

/// How the world size of a map texel follows from a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShadowTexel {
    /// Orthographic: the same everywhere.
    Fixed(f32),
    /// Perspective from `eye`: `k` times the point's distance from it (along
    /// the face's axis, the largest component, for a cube).
    Distance {
        /// The light's position.
        eye: Vec3,
        /// The texel's size at distance 1.
        k: f32,
    },
}

/// Where a light's source vector comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShadowSource {
    /// A directional light: the unit source vector.
    Direction(Vec3),
    /// A point or spot light: its position.
    Position(Vec3),
}

/// Where one light's shadow map looks from: what every renderer (this crate,
/// the GPU pipeline) needs to draw it and look it up the same way.
#[derive(Debug, Clone, PartialEq)]
pub struct ShadowFrame {
    /// World to light clip space (depth in [0, 1]), per face: one, or six
    /// for a cube (+x, -x, +y, -y, +z, -z; see [`ShadowFrame::face_of`]).
    pub faces: Vec<Mat4>,
    /// A cube map (a point light).
    pub cube: bool,
    /// The world size of a texel.
    pub texel: ShadowTexel,
    /// The source vector's origin.
    pub source: ShadowSource,
}

/// One light's shadow map.
pub struct ShadowMap {
    frame: ShadowFrame,
    /// Per face, its depth in [0, 1] (1 where nothing is), rows from the
    /// top, as the bits the maps were drawn with; empty for a cube face that
    /// sees no caster (lit everywhere, as a map of 1s would be).
    depth: Vec<Vec<AtomicU32>>,
    size: u32,
    softness: i32,
    bias: Option<f32>,
}

/// The cube faces' view directions and up vectors, in the order of
/// [`ShadowMap::face_of`].
pub(crate) const CUBE: [(Vec3, Vec3); 6] = [
    (Vec3::X, Vec3::NEG_Y),
    (Vec3::NEG_X, Vec3::NEG_Y),
    (Vec3::Y, Vec3::Z),
    (Vec3::NEG_Y, Vec3::NEG_Z),
    (Vec3::Z, Vec3::NEG_Y),
    (Vec3::NEG_Z, Vec3::NEG_Y),
];

fn look(eye: Vec3, dir: Vec3, up: Vec3) -> Mat4 {
    let up = if dir.cross(up).length_squared() > 1e-12 {
        up
    } else {
        dir.any_orthonormal_vector()
    };
    glam::camera::rh::view::look_to_mat4(eye, dir, up)
}

/// The bias towards the light in texels, for a surface whose normal makes
/// an angle with cosine `cos` with the source vector, filtered with radius
/// `softness`: `fixed` when set, else slope-scaled (see the module's
/// documentation).
#[must_use]
pub fn bias_texels(cos: f32, softness: u32, fixed: Option<f32>) -> f32 {
    fixed.unwrap_or_else(|| {
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        // The filter's outer taps lie r texels away, where a surface at
        // angle theta is r tan(theta) texels deeper.
        let tan = if cos > 1e-3 { sin / cos } else { 1e3 };
        let r = softness.min(64) as f32;
        (1.0 + (1.0 + r) * tan).min(8.0 + 4.0 * r)
    })
}

impl ShadowFrame {
    /// The frame of `light`'s map for these shadows (fitted to
    /// [`Shadows::bounds`]). `None` for a light that sends no direct light
    /// (a zero direction).
    #[must_use]
    pub fn for_light(light: &Light, shadows: &Shadows) -> Option<ShadowFrame> {
        let (center, radius) = shadows.bounds;
        let radius = radius.max(1e-6);
        let size = shadows.map_size.max(1);
        let (faces, texel, source, cube): (Vec<Mat4>, ShadowTexel, ShadowSource, bool) =
            match light.kind {
                LightKind::Directional { direction } => {
                    let d = direction.try_normalize()?;
                    let eye = center - d * (2.0 * radius);
                    let proj = glam::camera::rh::proj::directx::orthographic(
                        -radius,
                        radius,
                        -radius,
                        radius,
                        0.5 * radius,
                        3.5 * radius,
                    );
                    (
                        vec![proj * look(eye, d, Vec3::Y)],
                        ShadowTexel::Fixed(2.0 * radius / size as f32),
                        ShadowSource::Direction(-d),
                        false,
                    )
                }
                LightKind::Spot {
                    position,
                    direction,
                    cutoff_degrees,
                    ..
                } => {
                    let d = direction.try_normalize()?;
                    let fov = (2.0 * cutoff_degrees.clamp(0.5, 85.0)).to_radians();
                    let (near, far) = depth_range(position, center, radius, fov);
                    let proj = glam::camera::rh::proj::directx::perspective(fov, 1.0, near, far);
                    (
                        vec![proj * look(position, d, Vec3::Y)],
                        ShadowTexel::Distance {
                            eye: position,
                            k: 2.0 * (0.5 * fov).tan() / size as f32,
                        },
                        ShadowSource::Position(position),
                        false,
                    )
                }
                LightKind::Point { position } => {
                    let (near, far) =
                        depth_range(position, center, radius, std::f32::consts::FRAC_PI_2);
                    let proj = glam::camera::rh::proj::directx::perspective(
                        std::f32::consts::FRAC_PI_2,
                        1.0,
                        near,
                        far,
                    );
                    (
                        CUBE.iter()
                            .map(|&(dir, up)| proj * look(position, dir, up))
                            .collect(),
                        ShadowTexel::Distance {
                            eye: position,
                            k: 2.0 / size as f32,
                        },
                        ShadowSource::Position(position),
                        true,
                    )
                }
            };
        Some(ShadowFrame {
            faces,
            cube,
            texel,
            source,
        })
    }

    /// Which faces of a cube map from `eye` see some point of the sphere
    /// (`center`, `radius`), by cones: a face's frustum lies inside the cone
    /// around its axis reaching its corners (`atan(sqrt 2)`, 54.7 degrees),
    /// and the sphere inside the cone around the direction of its centre of
    /// half-angle `asin(radius / distance)`; a face is seen when the two
    /// cones meet, with a margin of about a degree (and the radius widened
    /// by 1%, as the depth range is). All six from inside the sphere.
    #[must_use]
    pub fn cube_faces_seeing(eye: Vec3, (center, radius): (Vec3, f32)) -> [bool; 6] {
        let v = center - eye;
        let (d, r) = (v.length(), radius.max(0.0) * RADIUS_SLACK);
        if !d.is_finite() || d <= r {
            return [true; 6];
        }
        let sphere = (r / d).min(1.0).asin();
        let corner = std::f32::consts::SQRT_2.atan();
        CUBE.map(|(axis, _)| {
            let angle = (v.dot(axis) / d).clamp(-1.0, 1.0).acos();
            angle < corner + sphere + 0.02
        })
    }

    /// The cube face that sees direction `d` from the light.
    #[must_use]
    pub fn face_of(d: Vec3) -> usize {
        let a = d.abs();
        if a.x >= a.y && a.x >= a.z {
            usize::from(d.x < 0.0)
        } else if a.y >= a.z {
            2 + usize::from(d.y < 0.0)
        } else {
            4 + usize::from(d.z < 0.0)
        }
    }

    /// The world size of a texel at `p`.
    #[must_use]
    pub fn texel_at(&self, p: Vec3) -> f32 {
        match self.texel {
            ShadowTexel::Fixed(t) => t,
            ShadowTexel::Distance { eye, k } => {
                let d = p - eye;
                k * if self.cube {
                    d.abs().max_element()
                } else {
                    d.length()
                }
            }
        }
    }

    /// The unit source vector at `p` (zero at a point light's position).
    #[must_use]
    pub fn source_at(&self, p: Vec3) -> Vec3 {
        match self.source {
            ShadowSource::Direction(s) => s,
            ShadowSource::Position(at) => (at - p).normalize_or_zero(),
        }
    }
}

impl ShadowMap {
    /// Draws the light's map of the casters (`positions` in object space,
    /// taken to world space by `model`), on all cores. `None` for a light
    /// that sends no direct light (a zero direction).
    #[must_use]
    pub fn build(
        positions: &[Vec3],
        indices: &[u32],
        model: Mat4,
        light: &Light,
        shadows: &Shadows,
    ) -> Option<ShadowMap> {
        Self::build_into(positions, indices, model, light, shadows, &mut Vec::new())
    }

    /// [`ShadowMap::build`], the snapped vertices drawn into `screen`'s
    /// memory (an earlier pass's, reused).
    fn build_into(
        positions: &[Vec3],
        indices: &[u32],
        model: Mat4,
        light: &Light,
        shadows: &Shadows,
        screen: &mut Screen,
    ) -> Option<ShadowMap> {
        let frame = ShadowFrame::for_light(light, shadows)?;
        let size = shadows.map_size.max(1);
        let casters = &indices[..shadows.casters.saturating_mul(3).min(indices.len())];
        let depth = match (frame.source, <&[Mat4; 6]>::try_from(frame.faces.as_slice())) {
            // A cube's six faces in one pass over the casters.
            (ShadowSource::Position(eye), Ok(faces)) if frame.cube => cube_depth_maps(
                positions,
                casters,
                model,
                eye,
                faces,
                ShadowFrame::face_of,
                size,
                shadows.closed,
                ShadowFrame::cube_faces_seeing(eye, shadows.bounds),
                screen,
            ),
            _ => frame
                .faces
                .iter()
                .map(|&vp| {
                    let mvp = vp * model;
                    depth_bits(positions, casters, mvp, size, size, shadows.closed, screen)
                })
                .collect(),
        };
        Some(ShadowMap {
            frame,
            depth,
            size,
            softness: shadows.softness.min(64) as i32,
            bias: shadows.bias,
        })
    }

    /// Where the map looks from.
    #[must_use]
    pub fn frame(&self) -> &ShadowFrame {
        &self.frame
    }

    /// How much of the light reaches world point `p` with unit normal `n`
    /// (the normal the point is lit with): the share of the filter's texels
    /// whose depth is not nearer the light than the (biased) point. 1 outside
    /// the map, where no caster is.
    #[must_use]
    pub fn visibility(&self, p: Vec3, n: Vec3) -> f32 {
        let frame = &self.frame;
        let s = frame.source_at(p);
        let cos = n.dot(s).clamp(-1.0, 1.0);
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let texel = frame.texel_at(p);
        let b = bias_texels(cos, self.softness as u32, self.bias);
        let q = p + n * (texel * sin) + s * (texel * b);
        let face = match frame.source {
            ShadowSource::Position(at) if frame.cube => ShadowFrame::face_of(q - at),
            _ => 0,
        };
        let depth = &self.depth[face];
        let c: Vec4 = frame.faces[face] * q.extend(1.0);
        if c.w <= 0.0 {
            return 1.0;
        }
        let (nx, ny, z) = (c.x / c.w, c.y / c.w, c.z / c.w);
        // Nearer the light than the near plane: nothing is in front of it.
        // Beyond the far plane (a long shadow on the ground): behind every
        // caster the map holds, so compared as at the far plane.
        if z.is_nan() || z < 0.0 {
            return 1.0;
        }
        let z = z.min(1.0);
        let size = self.size as f32;
        let (sx, sy) = ((nx * 0.5 + 0.5) * size, (0.5 - ny * 0.5) * size);
        if !(sx.is_finite() && sy.is_finite()) {
            return 1.0;
        }
        self.filter(depth, z, sx, sy)
    }

    /// The share of the filter's texels around map position (`sx`, `sy`)
    /// whose depth is not nearer the light than `z` (texels off the map see
    /// the light).
    #[inline]
    fn filter(&self, depth: &[AtomicU32], z: f32, sx: f32, sy: f32) -> f32 {
        // A cube face that sees no caster.
        if depth.is_empty() {
            return 1.0;
        }
        let (tx, ty) = (sx.floor() as i64, sy.floor() as i64);
        let r = i64::from(self.softness);
        let side = i64::from(self.size);
        let (mut seen, mut all) = (0u32, 0u32);
        for y in ty - r..=ty + r {
            for x in tx - r..=tx + r {
                all += 1;
                if x < 0 || y < 0 || x >= side || y >= side {
                    seen += 1;
                    continue;
                }
                if z <= f32::from_bits(depth[(y * side + x) as usize].load(Ordering::Relaxed)) {
                    seen += 1;
                }
            }
        }
        seen as f32 / all as f32
    }

    /// [`ShadowMap::visibility`] at eight points at once (`p`, and `n` unit
    /// normals, by axis), bit for bit: the same operations in the same
    /// order, in lanes, up to the filter, which reads the map point by
    /// point (a cube's face chosen per point). The scalar version's chain of
    /// square roots and divisions per point was most of what shadows added
    /// to the shading.
    fn visibility_lanes(&self, p: [f32x8; 3], n: [f32x8; 3]) -> [f32; 8] {
        let splat = f32x8::splat;
        let (zero, one) = (f32x8::ZERO, f32x8::ONE);
        let frame = &self.frame;
        let dot = |a: &[f32x8; 3], b: &[f32x8; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        // source_at: the direction, or towards the light's position
        // (normalize_or_zero: times the reciprocal length when that is
        // finite and positive).
        let s: [f32x8; 3] = match frame.source {
            ShadowSource::Direction(s) => s.to_array().map(splat),
            ShadowSource::Position(at) => {
                let d = each3([0, 1, 2], |k| splat(at[k]) - p[k]);
                let rcp = one / dot(&d, &d).sqrt();
                let ok = rcp.is_finite() & rcp.simd_gt(zero);
                d.map(|c| ok.select(c * rcp, zero))
            }
        };
        // texel_at.
        let texel = match frame.texel {
            ShadowTexel::Fixed(t) => splat(t),
            ShadowTexel::Distance { eye, k } => {
                let d = each3([0, 1, 2], |c| p[c] - splat(eye[c]));
                splat(k)
                    * if frame.cube {
                        let a = d.map(f32x8::abs);
                        a[0].max(a[1].max(a[2]))
                    } else {
                        dot(&d, &d).sqrt()
                    }
            }
        };
        // f32::clamp to [-1, 1] (a NaN stays one).
        let cos = dot(&n, &s);
        let cos = cos.simd_lt(splat(-1.0)).select(splat(-1.0), cos);
        let cos = cos.simd_gt(one).select(one, cos);
        // f32::max(_, 0.0) (a NaN gives 0), then the root.
        let sq = one - cos * cos;
        let sin = sq.simd_gt(zero).select(sq, zero).sqrt();
        let b = match self.bias {
            Some(b) => splat(b),
            None => {
                // bias_texels, lane by lane.
                let tan = cos.simd_gt(splat(1e-3)).select(sin / cos, splat(1e3));
                let r = self.softness as f32;
                let b = one + splat(1.0 + r) * tan;
                let cap = splat(8.0 + 4.0 * r);
                b.simd_lt(cap).select(b, cap)
            }
        };
        let (t1, t2) = (texel * sin, texel * b);
        let q = each3([0, 1, 2], |k| (p[k] + n[k] * t1) + s[k] * t2);
        // A cube's face per point, from where q lies from the light.
        let faces: [usize; 8] = match frame.source {
            ShadowSource::Position(at) if frame.cube => {
                let q = q.map(f32x8::to_array);
                std::array::from_fn(|i| {
                    ShadowFrame::face_of(Vec3::new(q[0][i], q[1][i], q[2][i]) - at)
                })
            }
            _ => [0; 8],
        };
        // Mat4 * Vec4 as glam computes it: the columns times x, y, z, w
        // (here 1), summed in that order; each lane with its face's matrix.
        let column = |axis: fn(&Mat4) -> Vec4, k: usize| {
            if faces == [0; 8] {
                splat(axis(&frame.faces[0])[k])
            } else {
                f32x8::from(faces.map(|f| axis(&frame.faces[f])[k]))
            }
        };
        let row = |k: usize| {
            (column(|m| m.x_axis, k) * q[0] + column(|m| m.y_axis, k) * q[1])
                + column(|m| m.z_axis, k) * q[2]
                + column(|m| m.w_axis, k)
        };
        let (cx, cy, cz, cw) = (row(0), row(1), row(2), row(3));
        let (nx, ny, z) = (cx / cw, cy / cw, cz / cw);
        let size = splat(self.size as f32);
        let half = splat(0.5);
        let sx = (nx * half + half) * size;
        let sy = (half - ny * half) * size;
        // Lanes that see the light without a lookup: w <= 0, a depth that is
        // NaN or in front of the near plane, a position that is not finite.
        let lit =
            cw.simd_le(zero) | z.is_nan() | z.simd_lt(zero) | !(sx.is_finite() & sy.is_finite());
        let z = z.simd_lt(one).select(z, one);
        let (lit, z, sx, sy) = (lit.to_bitmask(), z.to_array(), sx.to_array(), sy.to_array());
        std::array::from_fn(|i| {
            if lit & (1 << i) != 0 {
                1.0
            } else {
                self.filter(&self.depth[faces[i]], z[i], sx[i], sy[i])
            }
        })
    }
}

/// How much wider than the casters' bounding sphere a cube or spot map's
/// depth range, and the cube faces it keeps, take it to be (1%: slack for
/// rounding in the sphere and the casters' transform).
const RADIUS_SLACK: f32 = 1.01;

/// Near and far planes from a light at `eye` that hold the sphere, for a
/// square frustum of field of view `fov` (radians). Depth is measured along
/// the axis, and towards the frustum's corners a point is nearer along it
/// than its distance, by `1 / sqrt(1 + 2 tan^2(fov / 2))` (1/sqrt(3) for a
/// cube face): the near plane is the sphere's nearest distance times that
/// (at the distance itself, casters towards the corners were cut open, and
/// receivers in front of the plane counted as lit). A light inside the
/// sphere gets a near plane at 1/256 of the far one: a nearer plane would
/// spend the depth map's precision next to the light, and casters that
/// close to a light are rare.
fn depth_range(eye: Vec3, center: Vec3, radius: f32, fov: f32) -> (f32, f32) {
    let d = eye.distance(center);
    let far = d + radius * RADIUS_SLACK;
    let t = (0.5 * fov).tan();
    let corner = 1.0 / (1.0 + 2.0 * t * t).sqrt();
    let near = ((d - radius * RADIUS_SLACK) * corner).max(far / 256.0);
    (near, far)
}

/// Every shadowed light's map (`None` for the others), drawn one light after
/// another, each on all cores.
#[must_use]
pub fn build_maps(
    positions: &[Vec3],
    indices: &[u32],
    model: Mat4,
    lights: &[Light],
    shadows: &Shadows,
) -> Vec<Option<ShadowMap>> {
    build_maps_into(positions, indices, model, lights, shadows, &mut Vec::new())
}

/// [`build_maps`], the snapped vertices of every map drawn into `screen`'s
/// memory (the image's, already paged in: fresh pages cost about as much
/// as the vertex stage itself).
pub(crate) fn build_maps_into(
    positions: &[Vec3],
    indices: &[u32],
    model: Mat4,
    lights: &[Light],
    shadows: &Shadows,
    screen: &mut Screen,
) -> Vec<Option<ShadowMap>> {
    lights
        .iter()
        .enumerate()
        .map(|(k, l)| {
            if shadows.casting.get(k).copied().unwrap_or(false) {
                ShadowMap::build_into(positions, indices, model, l, shadows, screen)
            } else {
                None
            }
        })
        .collect()
}

/// Each light's visibility at the first `batch.len` points of a batch, for
/// [`meshlight_shading::Batch::visible`]: [`ShadowMap::visibility`] at each
/// point with its normal made unit, eight points at a time. Nothing
/// without maps.
#[allow(clippy::needless_range_loop)] // one index into the batch's arrays by axis
pub(crate) fn fill_visible_batch(maps: &[Option<ShadowMap>], batch: &mut Batch) {
    if maps.is_empty() {
        return;
    }
    let len = batch.len;
    if batch.visible.len() < maps.len() {
        batch.visible.resize(maps.len(), [1.0; BATCH]);
    }
    let mut unit = [[0.0f32; BATCH]; 3];
    for i in 0..len {
        let n = Vec3::new(batch.normal[0][i], batch.normal[1][i], batch.normal[2][i]);
        let n = n.normalize_or_zero();
        (unit[0][i], unit[1][i], unit[2][i]) = (n.x, n.y, n.z);
    }
    let lanes = |a: &[f32; BATCH], at: usize| {
        f32x8::from(<[f32; 8]>::try_from(&a[at..at + 8]).unwrap_or_default())
    };
    for (k, m) in maps.iter().enumerate() {
        let out = &mut batch.visible[k];
        let Some(m) = m else {
            out[..len].fill(1.0);
            continue;
        };
        for at in (0..len).step_by(8) {
            let p = each3([0, 1, 2], |a| lanes(&batch.point[a], at));
            let n = each3([0, 1, 2], |a| lanes(&unit[a], at));
            let v = m.visibility_lanes(p, n);
            let end = (at + 8).min(len);
            out[at..end].copy_from_slice(&v[..end - at]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic generator (xorshift) of values in [-1, 1).
    fn signed_units(mut seed: u64) -> impl FnMut() -> f32 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        }
    }

    /// `n` small triangles (each vertex within `size` of its centre),
    /// centred within `spread` of the origin, and their indices.
    fn cloud(
        unit: &mut impl FnMut() -> f32,
        n: usize,
        spread: f32,
        size: f32,
    ) -> (Vec<Vec3>, Vec<u32>) {
        let mut positions = Vec::new();
        for _ in 0..n {
            let c = Vec3::new(unit(), unit(), unit()) * spread;
            for _ in 0..3 {
                positions.push(c + Vec3::new(unit(), unit(), unit()) * size);
            }
        }
        let indices = (0..positions.len() as u32).collect();
        (positions, indices)
    }

    #[test]
    fn a_cube_face_left_empty_sees_no_point_of_the_casters_sphere() {
        // Eyes near and far from spheres of several sizes, in every
        // direction: every point in the sphere (inside and on it) lies in a
        // face that is kept; from far away at most three faces are.
        let mut signed = signed_units(0x2545_f491_4f6c_dd1d);
        let mut unit = move || 0.5 * (signed() + 1.0);
        let on_sphere = |unit: &mut dyn FnMut() -> f32| loop {
            let v = Vec3::new(unit(), unit(), unit()) * 2.0 - Vec3::ONE;
            if let Some(v) = v.try_normalize() {
                break v;
            }
        };
        let (mut dropped, mut far_cases) = (0, 0);
        for case in 0..400 {
            let center = Vec3::new(unit(), unit(), unit()) * 4.0 - Vec3::splat(2.0);
            let radius = 0.1 + unit() * 2.0;
            let distance = radius * [0.5, 1.05, 1.5, 3.0, 20.0][case % 5];
            let eye = center + on_sphere(&mut unit) * distance;
            let seen = ShadowFrame::cube_faces_seeing(eye, (center, radius));
            dropped += seen.iter().filter(|&&s| !s).count();
            if case % 5 == 4 {
                far_cases += 1;
                assert!(
                    seen.iter().filter(|&&s| s).count() <= 3,
                    "{seen:?} from far"
                );
            }
            for k in 0..3000 {
                let depth = if k % 2 == 0 { 1.0 } else { unit().cbrt() };
                let p = center + on_sphere(&mut unit) * radius * depth;
                let face = ShadowFrame::face_of(p - eye);
                assert!(
                    seen[face],
                    "case {case}: {p} from {eye} in face {face}, not kept"
                );
            }
        }
        assert!(far_cases == 80 && dropped > 400, "{dropped} faces dropped");
    }

    #[test]
    fn a_point_light_outside_its_casters_draws_only_the_faces_that_see_them() {
        // A cloud of triangles beside the light: the faces turned away from
        // it are left empty, the others are the full cube's bit for bit,
        // and a point anywhere around the light (on an empty face too) is
        // lit exactly as with all six maps drawn.
        let mut unit = signed_units(0x1234_5678_9abc_def1);
        let (positions, indices) = cloud(&mut unit, 500, 0.45, 0.12);
        let eye = Vec3::new(2.5, 0.3, -0.4);
        let light = Light::point(eye);
        let shadows = Shadows {
            casting: vec![true],
            map_size: 64,
            softness: 1,
            bias: None,
            bounds: (Vec3::ZERO, 0.8),
            casters: positions.len() / 3,
            closed: false,
        };
        let model = Mat4::IDENTITY;
        let map = ShadowMap::build(&positions, &indices, model, &light, &shadows).expect("a map");
        let faces: &[Mat4; 6] = map.frame.faces.as_slice().try_into().expect("a cube");
        let all = crate::raster::cube_depth_maps(
            &positions,
            &indices,
            model,
            eye,
            faces,
            ShadowFrame::face_of,
            64,
            false,
            [true; 6],
            &mut Vec::new(),
        );
        let bits = |d: &[AtomicU32]| {
            d.iter()
                .map(|v| v.load(Ordering::Relaxed))
                .collect::<Vec<_>>()
        };
        let empty: Vec<usize> = (0..6).filter(|&k| map.depth[k].is_empty()).collect();
        assert_eq!(empty, [0, 2, 3, 4, 5], "only the -x face sees the cloud");
        for (k, (drawn, full)) in map.depth.iter().zip(&all).enumerate() {
            if drawn.is_empty() {
                assert!(
                    bits(full).iter().all(|&b| b == 1.0f32.to_bits()),
                    "face {k}"
                );
            } else {
                assert_eq!(bits(drawn), bits(full), "face {k}");
            }
        }
        let full = ShadowMap {
            frame: map.frame.clone(),
            depth: all,
            size: map.size,
            softness: map.softness,
            bias: map.bias,
        };
        let (maps, full) = (vec![Some(map)], vec![Some(full)]);
        let mut batch = Batch::default();
        let mut lit_on_empty_faces = 0;
        for round in 0..60 {
            batch.len = 0;
            for _ in 0..BATCH {
                // Around the light, out to beyond the cloud.
                let p = eye + Vec3::new(unit(), unit(), unit()) * 4.0;
                batch.push(p, Vec3::new(unit(), unit(), unit()), Vec3::ONE);
            }
            let mut other = batch.clone();
            fill_visible_batch(&maps, &mut batch);
            fill_visible_batch(&full, &mut other);
            for i in 0..BATCH {
                let p = Vec3::new(batch.point[0][i], batch.point[1][i], batch.point[2][i]);
                let (got, want) = (batch.visible[0][i], other.visible[0][i]);
                assert_eq!(got.to_bits(), want.to_bits(), "round {round}, {p}");
                if ShadowFrame::face_of(p - eye) != 1 {
                    lit_on_empty_faces += usize::from(got == 1.0);
                }
            }
        }
        assert!(lit_on_empty_faces > 1000, "{lit_on_empty_faces}");
    }

    #[test]
    fn the_filter_counts_the_windows_texels_on_and_off_the_map() {
        // Random depths on a small map; windows of radius 0 to 3 inside it,
        // across each edge and corner, and off it: the share of texels not
        // nearer than z, a texel off the map counting as seen.
        let mut unit = signed_units(0x5851_f42d_4c95_7f2d);
        let size = 13u32;
        let depth: Vec<AtomicU32> = (0..size * size)
            .map(|_| AtomicU32::new((0.5 + 0.5 * unit()).to_bits()))
            .collect();
        let light = Light::directional(Vec3::new(0.0, -1.0, 0.0));
        let shadows = Shadows {
            casting: vec![true],
            map_size: size,
            softness: 0,
            bias: None,
            bounds: (Vec3::ZERO, 1.0),
            casters: 0,
            closed: false,
        };
        let frame = ShadowFrame::for_light(&light, &shadows).expect("a frame");
        let mut checked = 0;
        for r in 0..=3i64 {
            let map = ShadowMap {
                frame: frame.clone(),
                depth: vec![],
                size,
                softness: r as i32,
                bias: None,
            };
            for k in 0..3000 {
                let (sx, sy) = (unit() * 10.0 + 6.5, unit() * 10.0 + 6.5);
                // A quarter of the points at a texel's own depth (on the
                // surface that drew it).
                let z = match k % 4 {
                    0 => {
                        let (x, y) = (sx.clamp(0.0, 12.0) as usize, sy.clamp(0.0, 12.0) as usize);
                        f32::from_bits(depth[y * size as usize + x].load(Ordering::Relaxed))
                    }
                    _ => 0.5 + 0.5 * unit(),
                };
                let (tx, ty) = (sx.floor() as i64, sy.floor() as i64);
                let mut seen = 0;
                for y in ty - r..=ty + r {
                    for x in tx - r..=tx + r {
                        let on =
                            (0..i64::from(size)).contains(&x) && (0..i64::from(size)).contains(&y);
                        let d = |x: i64, y: i64| {
                            f32::from_bits(
                                depth[(y * i64::from(size) + x) as usize].load(Ordering::Relaxed),
                            )
                        };
                        seen += u32::from(!on || z <= d(x, y));
                    }
                }
                let want = seen as f32 / ((2 * r + 1) * (2 * r + 1)) as f32;
                let got = map.filter(&depth, z, sx, sy);
                assert_eq!(got.to_bits(), want.to_bits(), "r {r} at ({sx}, {sy}) z {z}");
                checked += usize::from(want > 0.0 && want < 1.0);
            }
        }
        assert!(checked > 3000, "{checked} windows partly seen");
    }

    #[test]
    fn a_batchs_visibilities_are_the_point_by_point_ones_bit_for_bit() {
        // A cloud of small triangles around the origin casting on each
        // other; points on and off the map, in shadow and lit, at every
        // angle to the light, with normals of any length (and zero), for a
        // directional light, a spot and a point light (a cube), with
        // the slope-scaled bias and a fixed one, and three filter radii.
        let mut unit = signed_units(0x9e37_79b9_7f4a_7c15);
        let (positions, indices) = cloud(&mut unit, 600, 0.8, 0.15);
        let lights = [
            Light::directional(Vec3::new(0.3, -1.0, -0.4)),
            Light::spot(
                Vec3::new(0.5, 2.5, 1.0),
                Vec3::new(-0.2, -1.0, -0.4),
                40.0,
                2.0,
            ),
            // Inside the cloud: points all round it, on every cube face.
            Light::point(Vec3::new(0.1, 0.2, -0.1)),
        ];
        let mut batch = Batch::default();
        let mut checked = [[0usize; 3]; 3];
        for (softness, bias) in [(0, None), (1, None), (2, Some(1.5))] {
            let shadows = Shadows {
                casting: vec![true, true, true],
                map_size: 97,
                softness,
                bias,
                bounds: (Vec3::ZERO, 1.3),
                casters: positions.len() / 3,
                closed: false,
            };
            let maps = build_maps(&positions, &indices, Mat4::IDENTITY, &lights, &shadows);
            for round in 0..40 {
                batch.len = 0;
                let len = 1 + (round * 7) % BATCH;
                for i in 0..len {
                    let p = Vec3::new(unit(), unit(), unit()) * 1.6;
                    let n = match i % 9 {
                        0 => Vec3::ZERO,
                        _ => Vec3::new(unit(), unit(), unit()) * (1.0 + 3.0 * unit().abs()),
                    };
                    batch.push(p, n, Vec3::ONE);
                }
                fill_visible_batch(&maps, &mut batch);
                for (k, m) in maps.iter().enumerate() {
                    let m = m.as_ref().expect("a map");
                    for i in 0..len {
                        let p = Vec3::new(batch.point[0][i], batch.point[1][i], batch.point[2][i]);
                        let n =
                            Vec3::new(batch.normal[0][i], batch.normal[1][i], batch.normal[2][i]);
                        let want = m.visibility(p, n.normalize_or_zero());
                        let got = batch.visible[k][i];
                        assert_eq!(
                            got.to_bits(),
                            want.to_bits(),
                            "light {k}, point {i}: {got} vs {want}"
                        );
                        checked[k][usize::from(want > 0.0) + usize::from(want >= 1.0)] += 1;
                    }
                }
            }
        }
        // Shadowed, partly shadowed and lit points were all among them, for
        // every light.
        assert!(checked.iter().flatten().all(|&c| c > 30), "{checked:?}");
    }
}
