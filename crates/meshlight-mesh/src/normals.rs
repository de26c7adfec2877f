//! Face and vertex normals, as the lecture defines them.
//!
//! - A triangle's normal is `n = (P1 - P0) × (P2 - P0)`, the lecture's
//!   `(P[i+1] - P[i]) × (P[i-1] - P[i])` at `i = 0`, for counter-clockwise
//!   winding. Its length is twice the triangle's area.
//! - A polygon's normal is Newell's: `n.x = Σ (y_i - y_j)(z_i + z_j)`, and so on
//!   cyclically, with `j = i + 1`. It is exact for planar polygons (twice the area
//!   times the unit normal) and robust for non-convex and non-planar ones.
//! - A vertex normal is a weighted average of the normals of the faces around it:
//!   `Area` sums the unnormalised face normals (the lecture's weighted average),
//!   `Angle` weights unit normals by the corner angle, `Uniform` averages them.
//! - Zero-length vectors never become NaN: a degenerate face adds nothing, and a
//!   vertex with no valid faces gets [`FALLBACK_NORMAL`], counted in the result.

use glam::Vec3;
use rayon::prelude::*;

use crate::tri::TriMesh;

/// The normal given to a vertex that no face with area touches.
pub const FALLBACK_NORMAL: Vec3 = Vec3::Z;

/// How face normals are weighted into a vertex normal.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum NormalWeighting {
    /// Sum of unnormalised face normals: each face counts by its area.
    #[default]
    Area,
    /// Unit face normals weighted by the face's corner angle at the vertex.
    Angle,
    /// Plain average of unit face normals.
    Uniform,
}

/// The unnormalised normal of triangle `a b c` (counter-clockwise): twice its area
/// in length. Zero for degenerate triangles.
#[inline]
#[must_use]
pub fn triangle_normal(a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    (b - a).cross(c - a)
}

/// Newell's normal of a polygon given by its corners in order: twice the area
/// times the unit normal for planar polygons. Zero when the polygon has no area.
#[must_use]
pub fn newell(corners: impl IntoIterator<Item = Vec3>) -> Vec3 {
    let mut it = corners.into_iter();
    let Some(first) = it.next() else {
        return Vec3::ZERO;
    };
    // Relative to the first corner, for precision far from the origin.
    let mut n = Vec3::ZERO;
    let mut prev = Vec3::ZERO;
    for p in it {
        let cur = p - first;
        n += newell_term(prev, cur);
        prev = cur;
    }
    n + newell_term(prev, Vec3::ZERO)
}

#[inline]
fn newell_term(i: Vec3, j: Vec3) -> Vec3 {
    Vec3::new(
        (i.y - j.y) * (i.z + j.z),
        (i.z - j.z) * (i.x + j.x),
        (i.x - j.x) * (i.y + j.y),
    )
}

/// Weight of triangle `t`'s contribution at its corner `k`.
#[inline]
pub(crate) fn corner_weight(weighting: NormalWeighting, p: [Vec3; 3], n: Vec3, k: usize) -> Vec3 {
    match weighting {
        NormalWeighting::Area => n,
        NormalWeighting::Uniform => n.normalize_or_zero(),
        NormalWeighting::Angle => {
            let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
            let angle = (b - a).angle_between(c - a);
            if angle.is_finite() {
                n.normalize_or_zero() * angle
            } else {
                Vec3::ZERO
            }
        }
    }
}

/// Per-vertex normals and how many vertices had to take the fallback.
#[derive(Debug, Clone, PartialEq)]
pub struct VertexNormals {
    /// One unit normal per vertex.
    pub normals: Vec<Vec3>,
    /// Vertices with no face of non-zero area: they got [`FALLBACK_NORMAL`].
    pub fallbacks: usize,
}

/// Per-triangle unnormalised normals (twice the area in length).
#[must_use]
pub fn triangle_normals(mesh: &TriMesh) -> Vec<Vec3> {
    let p = &mesh.positions;
    mesh.triangles()
        .par_iter()
        .map(|t| triangle_normal(p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]))
        .collect()
}

/// Smooth vertex normals: every face around a vertex contributes, weighted as asked.
///
/// The triangles are split into one contiguous range per thread; each thread sums
/// into its own buffer (no atomics, no locks), then the buffers are added and
/// normalised in parallel. The result does not depend on the thread count beyond
/// the rounding of that final sum, which is in a fixed order.
#[must_use]
pub fn vertex_normals(mesh: &TriMesh, weighting: NormalWeighting) -> VertexNormals {
    let n = mesh.positions.len();
    let p = &mesh.positions;
    let tris = mesh.triangles();
    let parts = rayon::current_num_threads()
        .clamp(1, 8)
        .min(tris.len().div_ceil(1 << 15).max(1));
    let per = tris.len().div_ceil(parts).max(1);
    let sums: Vec<Vec<Vec3>> = tris
        .par_chunks(per)
        .map(|chunk| {
            let mut acc = vec![Vec3::ZERO; n];
            for t in chunk {
                let c = [p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]];
                let fnorm = triangle_normal(c[0], c[1], c[2]);
                for k in 0..3 {
                    acc[t[k] as usize] += corner_weight(weighting, c, fnorm, k);
                }
            }
            acc
        })
        .collect();
    finish(sums, n)
}

/// Adds the per-thread sums and normalises, in parallel over vertices.
fn finish(mut sums: Vec<Vec<Vec3>>, n: usize) -> VertexNormals {
    let Some(mut total) = sums.pop() else {
        return VertexNormals {
            normals: vec![FALLBACK_NORMAL; n],
            fallbacks: n,
        };
    };
    const CHUNK: usize = 1 << 15;
    let fallbacks = total
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(k, dst)| {
            let base = k * CHUNK;
            let mut fallbacks = 0;
            for (i, d) in dst.iter_mut().enumerate() {
                let mut s = *d;
                for other in &sums {
                    s += other[base + i];
                }
                *d = match s.try_normalize() {
                    Some(u) => u,
                    None => {
                        fallbacks += 1;
                        FALLBACK_NORMAL
                    }
                };
            }
            fallbacks
        })
        .sum();
    VertexNormals {
        normals: total,
        fallbacks,
    }
}

/// Unit normal of each polygon the triangles came from (Newell's for polygons),
/// one per triangle: the normals for flat shading. Degenerate faces get [`FALLBACK_NORMAL`].
#[must_use]
pub fn flat_normals(mesh: &TriMesh, polygon_normals: Option<&[Vec3]>) -> Vec<Vec3> {
    let p = &mesh.positions;
    mesh.triangles()
        .par_iter()
        .enumerate()
        .map(|(t, tri)| {
            let n = match polygon_normals {
                Some(pn) => pn[mesh.source_of(t)],
                None => triangle_normal(p[tri[0] as usize], p[tri[1] as usize], p[tri[2] as usize]),
            };
            n.try_normalize().unwrap_or(FALLBACK_NORMAL)
        })
        .collect()
}

/// Newell normals (unnormalised) of every face of a polygon mesh.
#[must_use]
pub fn polygon_normals(mesh: &crate::PolyMesh) -> Vec<Vec3> {
    let p = mesh.positions();
    (0..mesh.face_count())
        .into_par_iter()
        .map(|f| {
            let face = mesh.face(f);
            if face.len() == 3 {
                triangle_normal(
                    p[face[0] as usize],
                    p[face[1] as usize],
                    p[face[2] as usize],
                )
            } else {
                newell(face.iter().map(|&i| p[i as usize]))
            }
        })
        .collect()
}
