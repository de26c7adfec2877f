//! Fit to view: bounding box, bounding sphere, and a transform into the unit view volume.

use glam::{Mat4, Vec3};
use rayon::prelude::*;

/// Axis-aligned bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: Vec3,
    /// Largest corner.
    pub max: Vec3,
}

impl Aabb {
    /// Bounds of a set of points; `None` when there are none.
    #[must_use]
    pub fn of(points: &[Vec3]) -> Option<Aabb> {
        points
            .par_chunks(1 << 15)
            .map(|c| {
                c.iter()
                    .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
                        (lo.min(p), hi.max(p))
                    })
            })
            .reduce(
                || (Vec3::INFINITY, Vec3::NEG_INFINITY),
                |(a, b), (c, d)| (a.min(c), b.max(d)),
            )
            .into_option()
    }

    /// The centre of the box.
    #[must_use]
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// Half the diagonal: the radius of the sphere around the box.
    #[must_use]
    pub fn radius(&self) -> f32 {
        (self.max - self.min).length() * 0.5
    }
}

trait IntoAabb {
    fn into_option(self) -> Option<Aabb>;
}

impl IntoAabb for (Vec3, Vec3) {
    fn into_option(self) -> Option<Aabb> {
        (self.0.x <= self.1.x).then_some(Aabb {
            min: self.0,
            max: self.1,
        })
    }
}

/// A sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Centre.
    pub center: Vec3,
    /// Radius.
    pub radius: f32,
}

impl Sphere {
    /// The smallest sphere around the points' median (per axis) that holds
    /// `share` of them (0.995 frames a scan whose few stray points lie far
    /// away by the scan, not by the strays); `None` when there are none.
    /// Linear time: three selections for the median, one for the radius.
    #[must_use]
    pub fn robust(points: &[Vec3], share: f32) -> Option<Sphere> {
        if points.is_empty() {
            return None;
        }
        let mid = points.len() / 2;
        let mut axis: Vec<f32> = Vec::with_capacity(points.len());
        let mut median = |k: usize| {
            axis.clear();
            axis.extend(points.iter().map(|p| p[k]));
            *axis.select_nth_unstable_by(mid, f32::total_cmp).1
        };
        let center = Vec3::new(median(0), median(1), median(2));
        let mut d: Vec<f32> = points.par_iter().map(|p| p.distance(center)).collect();
        let k =
            ((share.clamp(0.0, 1.0) * points.len() as f32).ceil() as usize).clamp(1, points.len());
        let radius = *d.select_nth_unstable_by(k - 1, f32::total_cmp).1;
        Some(Sphere { center, radius })
    }

    /// A sphere that contains every point: Ritter's two passes, then growing it
    /// to take in any point still outside. At most a few percent larger than the
    /// smallest enclosing sphere; `None` when there are no points.
    #[must_use]
    pub fn around(points: &[Vec3]) -> Option<Sphere> {
        let first = *points.first()?;
        // The point farthest from `from` (the last of equals), on all cores:
        // a plain loop per block, then the blocks in order.
        let far = |from: Vec3| {
            points
                .par_chunks(1 << 14)
                .map(|block| {
                    let mut best = (f32::NEG_INFINITY, from);
                    for &p in block {
                        let d = p.distance_squared(from);
                        if d >= best.0 {
                            best = (d, p);
                        }
                    }
                    best
                })
                .reduce(
                    || (f32::NEG_INFINITY, from),
                    |a, b| if b.0 >= a.0 { b } else { a },
                )
                .1
        };
        let a = far(first);
        let b = far(a);
        let mut center = (a + b) * 0.5;
        let mut radius = a.distance(b) * 0.5;
        for &p in points {
            // Most points are well inside: a squared test (with a margin far
            // above rounding) skips their square roots.
            if p.distance_squared(center) <= radius * radius * (1.0 - 1e-5) {
                continue;
            }
            let d = p.distance(center);
            if d > radius {
                let grow = (d - radius) * 0.5;
                radius += grow;
                center += (p - center) * (grow / d);
            }
        }
        // Rounding may leave a point a hair outside.
        Some(Sphere {
            center,
            radius: radius * (1.0 + 1e-6),
        })
    }

    /// [`Sphere::around`] the vertices that `indices` use: a stray vertex no
    /// face references (left behind by an editor, or far away) neither moves
    /// nor grows the sphere. When every vertex is used, this is
    /// `Sphere::around(points)` exactly. `None` when no vertex is used.
    #[must_use]
    pub fn around_referenced(points: &[Vec3], indices: &[u32]) -> Option<Sphere> {
        let used = crate::used_vertices(points.len(), indices);
        if used.par_iter().all(|&u| u) {
            return Sphere::around(points);
        }
        let kept: Vec<Vec3> = points
            .par_iter()
            .zip(used.par_iter())
            .filter_map(|(p, &u)| u.then_some(*p))
            .collect();
        Sphere::around(&kept)
    }

    /// The transform that maps this sphere onto the unit sphere at the origin
    /// (and so the mesh into the [-1, 1] view volume). Identity scale for a point.
    #[must_use]
    pub fn unit_transform(&self) -> Mat4 {
        let s = if self.radius > 0.0 {
            1.0 / self.radius
        } else {
            1.0
        };
        Mat4::from_scale(Vec3::splat(s)) * Mat4::from_translation(-self.center)
    }
}

/// Below this many corners [`used_vertices`] runs on one core.
const SERIAL_CORNERS: usize = 1 << 19;

/// Which vertices `indices` use (an index past `n` is ignored), on all cores
/// (on one for a small mesh).
#[must_use]
pub fn used_vertices(n: usize, indices: &[u32]) -> Vec<bool> {
    use std::sync::atomic::{AtomicU8, Ordering::Relaxed};
    if indices.len() < SERIAL_CORNERS {
        // One core, plain stores: no test of the slot first (a branch on
        // whether a vertex was seen, a coin toss) and no atomics.
        let mut used = vec![false; n];
        for &i in indices {
            if let Some(u) = used.get_mut(i as usize) {
                *u = true;
            }
        }
        return used;
    }
    let used: Vec<AtomicU8> = bytemuck::zeroed_vec(n);
    indices.par_chunks(1 << 14).for_each(|c| {
        for &i in c {
            if let Some(u) = used.get(i as usize)
                && u.load(Relaxed) == 0
            {
                u.store(1, Relaxed);
            }
        }
    });
    used.into_iter().map(|u| u.into_inner() != 0).collect()
}

/// How many of a cloud's points are invalid depth samples at exactly
/// (0, 0, 0), or `None` when those points are not: depth cameras write
/// their misses as the origin, so when more than 1% of the points sit
/// there and the others keep away from it (fewer than 0.01% of them within
/// 2% of their bounding box's diagonal of the origin: a camera sees nothing
/// that close), the origin's points are misses, not samples. A cloud whose
/// samples fill the space around the origin keeps its points there.
#[must_use]
pub fn origin_samples(positions: &[Vec3]) -> Option<usize> {
    let at = positions.par_iter().filter(|p| **p == Vec3::ZERO).count();
    let rest = positions.len() - at;
    if at * 100 <= positions.len() || rest == 0 {
        return None;
    }
    let (lo, hi) = positions
        .par_iter()
        .filter(|p| **p != Vec3::ZERO && p.is_finite())
        .fold(
            || (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        )
        .reduce(
            || (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |a, b| (a.0.min(b.0), a.1.max(b.1)),
        );
    let near = 0.02 * (hi - lo).length();
    let crowd = positions
        .par_iter()
        .filter(|p| **p != Vec3::ZERO && p.length() < near)
        .count();
    (crowd * 10_000 < rest).then_some(at)
}

#[cfg(test)]
mod used_tests {
    use super::*;

    /// On one core (a small mesh) and on all (past `SERIAL_CORNERS`), the
    /// vertices the indices name, an index past the end ignored.
    #[test]
    fn used_vertices_marks_exactly_the_named_vertices_on_either_path() {
        let mut seed = 0x853c_49e6_748f_ea9bu64;
        for corners in [0, 1, 999, SERIAL_CORNERS - 1, SERIAL_CORNERS + 12_345] {
            let n = 1 + corners / 3;
            let indices: Vec<u32> = (0..corners)
                .map(|_| {
                    seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                    // About one index in 50 past the end.
                    ((seed >> 33) % (n as u64 + n as u64 / 50 + 1)) as u32
                })
                .collect();
            let mut want = vec![false; n];
            for &i in &indices {
                if (i as usize) < n {
                    want[i as usize] = true;
                }
            }
            assert_eq!(used_vertices(n, &indices), want, "{corners} corners");
            if corners > 1000 {
                assert!(want.iter().any(|&u| !u) && want.iter().any(|&u| u));
            }
        }
    }
}
