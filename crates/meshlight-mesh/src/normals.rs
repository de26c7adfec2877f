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

use crate::faces::FaceList;

/// How many partial sums smooth normals are split into (the parallelism of that step).
const SUM_PARTS: usize = 2;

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

/// The unnormalised normal of a face: the cross product for triangles, Newell's otherwise.
#[inline]
#[must_use]
pub fn face_normal(positions: &[Vec3], face: &[u32]) -> Vec3 {
    match *face {
        [a, b, c] => triangle_normal(
            positions[a as usize],
            positions[b as usize],
            positions[c as usize],
        ),
        _ => newell(face.iter().map(|&i| positions[i as usize])),
    }
}

/// What corner `k` of `face` adds to its vertex's normal, given the face normal `n`.
#[inline]
pub(crate) fn corner_weight(
    weighting: NormalWeighting,
    positions: &[Vec3],
    face: &[u32],
    n: Vec3,
    k: usize,
) -> Vec3 {
    match weighting {
        NormalWeighting::Area => n,
        NormalWeighting::Uniform => n.normalize_or_zero(),
        NormalWeighting::Angle => {
            let m = face.len();
            let p = |j: usize| positions[face[j % m] as usize];
            let (prev, here, next) = (p(k + m - 1), p(k), p(k + 1));
            let angle = (next - here).angle_between(prev - here);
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

/// Unnormalised normal of every face (twice the area in length for planar faces).
#[must_use]
pub fn face_normals(positions: &[Vec3], faces: FaceList<'_>) -> Vec<Vec3> {
    (0..faces.len())
        .into_par_iter()
        .map(|f| face_normal(positions, faces.face(f)))
        .collect()
}

/// Smooth vertex normals: each face adds its normal once to each of its
/// vertices, weighted as asked (on polygons, so a quad counts once at every
/// corner, whichever way it is later cut into triangles).
///
/// The faces are split into a fixed number of contiguous ranges; each is summed
/// into its own buffer on its own thread (no atomics, no locks), then the buffers
/// are added, in a fixed order, and normalised in parallel. The result is the same
/// for any thread count.
#[must_use]
pub fn vertex_normals(
    positions: &[Vec3],
    faces: FaceList<'_>,
    weighting: NormalWeighting,
) -> VertexNormals {
    let n = positions.len();
    let (normals, fallbacks) = finish(partial_sums(positions, faces, weighting, n), true);
    VertexNormals { normals, fallbacks }
}

/// The weighted sums of [`vertex_normals`] before normalising (zero where no
/// face with area touches a vertex), in a vector with room for `capacity`
/// vectors (so a caller can append without moving them).
pub(crate) fn summed_normals(
    positions: &[Vec3],
    faces: FaceList<'_>,
    weighting: NormalWeighting,
    capacity: usize,
) -> Vec<Vec3> {
    finish(partial_sums(positions, faces, weighting, capacity), false).0
}

fn partial_sums(
    positions: &[Vec3],
    faces: FaceList<'_>,
    weighting: NormalWeighting,
    capacity: usize,
) -> Vec<Partial> {
    let n = positions.len();
    let count = faces.len();
    // A fixed number of partial sums (not one per thread), so the result is the
    // same whatever the thread count.
    let parts = SUM_PARTS.min(count.div_ceil(1 << 15).max(1));
    let per = count.div_ceil(parts).max(1);
    // The output, zeroed on all threads (the page faults of a big fresh buffer
    // are a good part of the cost, and this spreads them).
    let mut out = Vec::with_capacity(capacity.max(n));
    out.par_extend(rayon::iter::repeat_n(Vec3::ZERO, n));
    let mut out = Some(out);
    let outs: Vec<Option<Vec<Vec3>>> = (0..parts)
        .map(|k| if k == 0 { out.take() } else { None })
        .collect();
    outs.into_par_iter()
        .enumerate()
        .map(|(k, out)| {
            let range = (k * per).min(count)..((k + 1) * per).min(count);
            let corners = &faces.indices()[faces.range_of(range.clone())];
            // Each part sums only over the vertices it touches: on meshes stored in
            // any sensible order the parts overlap little, so this halves the memory.
            // Part 0 sums straight into the output.
            let (base, mut acc) = match out {
                Some(out) => (0, out),
                None if corners.is_empty() => (0, Vec::new()),
                None => {
                    let (lo, hi) = corners
                        .iter()
                        .fold((u32::MAX, 0), |(lo, hi), &v| (lo.min(v), hi.max(v)));
                    (lo as usize, vec![Vec3::ZERO; (hi - lo) as usize + 1])
                }
            };
            match (faces.offsets(), weighting) {
                (None, NormalWeighting::Area) => {
                    // The hot case: area-weighted triangles, with nothing but adds.
                    for t in corners.chunks_exact(3) {
                        let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
                        let fnorm = triangle_normal(positions[a], positions[b], positions[c]);
                        acc[a - base] += fnorm;
                        acc[b - base] += fnorm;
                        acc[c - base] += fnorm;
                    }
                }
                _ => {
                    for f in range {
                        let face = faces.face(f);
                        let fnorm = face_normal(positions, face);
                        for (k, &v) in face.iter().enumerate() {
                            acc[v as usize - base] +=
                                corner_weight(weighting, positions, face, fnorm, k);
                        }
                    }
                }
            }
            Partial { base, acc }
        })
        .collect()
}

/// One part's sums, for vertices `base..base + acc.len()`.
struct Partial {
    base: usize,
    acc: Vec<Vec3>,
}

/// Adds the other parts' sums into part 0's (in part order) and, when asked,
/// normalises, in parallel over vertices. Returns the fallback count too.
fn finish(mut parts: Vec<Partial>, normalize: bool) -> (Vec<Vec3>, usize) {
    const CHUNK: usize = 1 << 15;
    let mut normals = std::mem::take(&mut parts[0].acc);
    let rest = &parts[1..];
    let fallbacks = normals
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(k, dst)| {
            let base = k * CHUNK;
            for part in rest {
                // The overlap of this chunk with the part's vertex range.
                let lo = base.max(part.base);
                let hi = (base + dst.len()).min(part.base + part.acc.len());
                for v in lo..hi {
                    dst[v - base] += part.acc[v - part.base];
                }
            }
            let mut fallbacks = 0;
            if !normalize {
                return 0;
            }
            for d in dst.iter_mut() {
                *d = match d.try_normalize() {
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
    (normals, fallbacks)
}

/// Unit normal of every face, for flat shading (Newell's for polygons).
/// Faces without area get [`FALLBACK_NORMAL`].
#[must_use]
pub fn flat_normals(positions: &[Vec3], faces: FaceList<'_>) -> Vec<Vec3> {
    face_normals(positions, faces)
        .into_par_iter()
        .map(|n| n.try_normalize().unwrap_or(FALLBACK_NORMAL))
        .collect()
}
