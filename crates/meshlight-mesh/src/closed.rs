//! Whether a mesh is a closed surface seen from outside: every edge shared by
//! exactly two faces that run it in opposite directions, and the faces
//! pointing outwards (positive signed volume). From outside such a mesh no
//! back face can be seen (a ray meets a front face first), so a renderer may
//! skip them without changing the image.

use glam::Vec3;
use rayon::prelude::*;

use crate::faces::FaceList;

/// The shape of a mesh's surface, for culling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closure {
    /// Every edge is shared by exactly two faces, in opposite directions.
    pub closed: bool,
    /// The enclosed volume, signed: positive when the faces point outwards
    /// (counter-clockwise seen from outside). Meaningful when `closed`.
    pub volume: f64,
}

impl Closure {
    /// Closed and pointing outwards: back faces are never visible from outside.
    #[must_use]
    pub fn back_faces_hidden(&self) -> bool {
        self.closed && self.volume > 0.0
    }
}

/// Checks the faces' edges (each polygon's, cyclically) and sums the signed
/// volume (fans from each polygon's first corner). All cores; one sort of the
/// edges.
#[must_use]
pub fn closure(positions: &[Vec3], faces: FaceList<'_>) -> Closure {
    let count = faces.len();
    // Per edge: (min << 33) | (max << 1) | (1 when it runs from max to min).
    let mut keys: Vec<u64> = (0..count)
        .into_par_iter()
        .with_min_len(1 << 14)
        .flat_map_iter(|f| {
            let face = faces.face(f);
            let n = face.len();
            (0..n).map(move |k| {
                let (a, b) = (face[k], face[(k + 1) % n]);
                let (lo, hi) = (a.min(b), a.max(b));
                (u64::from(lo) << 33) | (u64::from(hi) << 1) | u64::from(a > b)
            })
        })
        .collect();
    keys.par_sort_unstable();
    let edge = |k: u64| k >> 1;
    let closed = !keys.is_empty()
        && keys.len().is_multiple_of(2)
        && keys.par_chunks(2).enumerate().all(|(i, pair)| {
            let (a, b) = (pair[0], pair[1]);
            // A pair of one edge, once each way, not shared with a third face,
            // and no degenerate edge.
            let lo = (a >> 33) as u32;
            let hi = ((a >> 1) & 0xffff_ffff) as u32;
            edge(a) == edge(b)
                && a & 1 == 0
                && b & 1 == 1
                && lo != hi
                && keys.get(2 * i + 2).is_none_or(|&c| edge(c) != edge(a))
        });
    let volume = (0..count)
        .into_par_iter()
        .with_min_len(1 << 14)
        .map(|f| {
            let face = faces.face(f);
            let p0 = positions[face[0] as usize].as_dvec3();
            let mut v = 0.0;
            for k in 1..face.len().saturating_sub(1) {
                let p1 = positions[face[k] as usize].as_dvec3();
                let p2 = positions[face[k + 1] as usize].as_dvec3();
                v += p0.dot(p1.cross(p2));
            }
            v
        })
        .sum::<f64>()
        / 6.0;
    Closure { closed, volume }
}
