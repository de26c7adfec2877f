//! Normals of a point cloud: the k nearest neighbours of every point (a
//! uniform grid), the smallest principal axis of their covariance (PCA), and
//! a consistent orientation by propagation over the neighbour graph along a
//! minimum spanning tree of 1 - |n_i . n_j| (Hoppe et al. 1992, "Surface
//! reconstruction from unorganized points"). The global sign makes most
//! normals point away from the centroid, or towards a viewpoint (a
//! scanner's position) when one is given.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::steps::Pause;

/// How [`estimate_normals`] works.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateOptions {
    /// Neighbours per point (the point itself not counted), at least 3.
    pub neighbours: usize,
    /// Only neighbours closer than this (world units) count, when given.
    pub radius: Option<f32>,
    /// Orient normals towards this point (a scanner's position) instead of
    /// away from the centroid.
    pub viewpoint: Option<Vec3>,
}

impl Default for EstimateOptions {
    fn default() -> EstimateOptions {
        EstimateOptions {
            neighbours: 16,
            radius: None,
            viewpoint: None,
        }
    }
}

/// Estimated normals and where the time went.
#[derive(Debug, Clone, Default)]
pub struct Estimated {
    /// One unit normal per point (+z for a point with fewer than two
    /// neighbours, or none that span a plane).
    pub normals: Vec<Vec3>,
    /// Points whose neighbourhood gave no plane (they got +z).
    pub fallbacks: usize,
    /// Finding the neighbours, ms.
    pub knn_ms: f64,
    /// The principal axes, ms.
    pub pca_ms: f64,
    /// The orientation, ms.
    pub orient_ms: f64,
}

fn ms(t: web_time::Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1000.0
}

/// Estimates a unit normal for every point (all finite) from its
/// neighbours, consistently oriented. The result does not depend on the
/// thread count.
#[must_use]
pub fn estimate_normals(points: &[Vec3], opts: &EstimateOptions) -> Estimated {
    crate::steps::finish(estimate_normals_stepped(points, opts, &Pause::never()))
}

/// [`estimate_normals`] in steps that stop at `pause`'s points (between its
/// passes, and between chunks of the neighbour search and the plane fits);
/// the same normals. The times run from a pass's start to its end, waits
/// between steps included.
pub async fn estimate_normals_stepped(
    points: &[Vec3],
    opts: &EstimateOptions,
    pause: &Pause,
) -> Estimated {
    let n = points.len();
    if n == 0 {
        return Estimated::default();
    }
    let k = opts.neighbours.clamp(3, 64);
    let t = web_time::Instant::now();
    let grid = Grid::new(points, k);
    // Everything below runs in the grid's order (points sorted by cell), so
    // neighbours sit near each other in memory; the normals are put back in
    // the points' order at the end.
    let sorted: Vec<Vec3> = grid.order.par_iter().map(|&i| points[i as usize]).collect();
    let mut knn_ms = ms(t);
    pause.point().await;
    let t = web_time::Instant::now();
    let neighbours = grid.knn_sorted(&sorted, k, opts.radius, pause).await;
    knn_ms += ms(t);

    let t = web_time::Instant::now();
    let mut fits: Vec<Option<(Vec3, f32)>> = Vec::with_capacity(n);
    for range in crate::steps::chunks(n, pause) {
        fits.par_extend(
            range
                .into_par_iter()
                .map(|i| plane_normal(&sorted, i, &neighbours[i * k..(i + 1) * k])),
        );
        pause.point().await;
    }
    let fallbacks = fits.iter().filter(|f| f.is_none()).count();
    let mut in_grid: Vec<Vec3> = fits.iter().map(|f| f.map_or(Vec3::Z, |f| f.0)).collect();
    drop(fits);
    let pca_ms = ms(t);

    let t = web_time::Instant::now();
    orient(&sorted, &mut in_grid, &neighbours, k, opts.viewpoint);
    let mut normals = vec![Vec3::Z; n];
    for (at, &i) in grid.order.iter().enumerate() {
        normals[i as usize] = in_grid[at];
    }
    let orient_ms = ms(t);
    Estimated {
        normals,
        fallbacks,
        knn_ms,
        pca_ms,
        orient_ms,
    }
}

/// The unit normal of the plane through point `i` and its neighbours (the
/// covariance's smallest eigenvector), and that eigenvalue's share of the
/// spread; `None` when they do not span a plane.
fn plane_normal(points: &[Vec3], i: usize, nb: &[u32]) -> Option<(Vec3, f32)> {
    let count = 1 + nb.iter().filter(|&&j| j != u32::MAX).count();
    if count < 3 {
        return None;
    }
    let at = |j: u32| points[j as usize].as_dvec3();
    let mut mean = points[i].as_dvec3();
    for &j in nb.iter().filter(|&&j| j != u32::MAX) {
        mean += at(j);
    }
    mean /= count as f64;
    let mut c = [0.0f64; 6]; // xx xy xz yy yz zz
    let mut add = |p: DVec3| {
        let d = p - mean;
        c[0] += d.x * d.x;
        c[1] += d.x * d.y;
        c[2] += d.x * d.z;
        c[3] += d.y * d.y;
        c[4] += d.y * d.z;
        c[5] += d.z * d.z;
    };
    add(points[i].as_dvec3());
    for &j in nb.iter().filter(|&&j| j != u32::MAX) {
        add(at(j));
    }
    smallest_eigenvector(c)
}

/// The unit eigenvector of the smallest eigenvalue of a symmetric 3 x 3
/// matrix (xx xy xz yy yz zz), and that eigenvalue over the trace.
fn smallest_eigenvector(c: [f64; 6]) -> Option<(Vec3, f32)> {
    let [a, b, d, e, f, g] = c; // [[a b d] [b e f] [d f g]]
    let trace = a + e + g;
    if trace.is_nan() || trace <= 0.0 {
        return None;
    }
    // Scale to a trace of 3 for conditioning.
    let s = 3.0 / trace;
    let (a, b, d, e, f, g) = (a * s, b * s, d * s, e * s, f * s, g * s);
    let q = (a + e + g) / 3.0;
    let p1 = b * b + d * d + f * f;
    let p2 = (a - q).powi(2) + (e - q).powi(2) + (g - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if p < 1e-12 {
        // A multiple of the identity: no preferred plane.
        return None;
    }
    // B = (A - qI) / p; r = det(B) / 2; eigenvalues q + 2p cos(...).
    let (ba, bb, bd, be, bf, bg) = ((a - q) / p, b / p, d / p, (e - q) / p, f / p, (g - q) / p);
    let det = ba * (be * bg - bf * bf) - bb * (bb * bg - bf * bd) + bd * (bb * bf - be * bd);
    let r = (det / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    // The rows of A - smallest I span the plane normal to the eigenvector:
    // take the longest cross product of two of them.
    let r0 = DVec3::new(a - smallest, b, d);
    let r1 = DVec3::new(b, e - smallest, f);
    let r2 = DVec3::new(d, f, g - smallest);
    let candidates = [r0.cross(r1), r0.cross(r2), r1.cross(r2)];
    let best = candidates
        .iter()
        .copied()
        .max_by(|x, y| x.length_squared().total_cmp(&y.length_squared()))?;
    let len = best.length();
    if len.is_nan() || len <= 1e-12 {
        return None;
    }
    Some(((best / len).as_vec3(), (smallest / 3.0) as f32))
}

/// One thread's buffers for the neighbour search: a cell's candidates,
/// their coordinates (x, y and z apart, so that the distances are computed
/// in vectors) and one point's squared distances to them, one point's best
/// and the candidates as keys.
type Scratch = (Vec<u32>, [Vec<f32>; 4], Vec<(f32, u32)>, Vec<u64>);

/// A cell's work in the neighbour search: its slice of the output, its
/// number and its range of points.
type CellWork<'a> = (&'a mut [u32], (usize, &'a (usize, usize)));

/// The farthest ring of cells searched for neighbours.
const MAX_RING: u32 = 6;

/// A uniform grid over the points: cells of one size, the points sorted by
/// cell.
struct Grid {
    origin: Vec3,
    cell: f32,
    dims: [u32; 3],
    /// Point indices, cell after cell.
    order: Vec<u32>,
    /// Sorted (cell key, first position in `order`) of the occupied cells.
    cells: Vec<(u64, u32)>,
    /// Per row of cells (y, z), the first of its occupied cells in `cells`
    /// (entry z * dims[1] + y, and one more at the end), unless there are
    /// over four rows per occupied cell (then a row is found by a binary
    /// search of all cells).
    rows: Option<Vec<u32>>,
}

impl Grid {
    fn new(points: &[Vec3], k: usize) -> Grid {
        let (lo, hi) = points
            .par_iter()
            .fold(
                || (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                |(lo, hi), p| (lo.min(*p), hi.max(*p)),
            )
            .reduce(
                || (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                |a, b| (a.0.min(b.0), a.1.max(b.1)),
            );
        let extent = (hi - lo).max(Vec3::splat(1e-6));
        let n = points.len() as f32;
        // A first guess fills the box's volume evenly; scans are surfaces, so
        // measure how full the occupied cells are and resize once, as for a
        // surface (points per cell grow with the cell's area), to about k / 2
        // points per occupied cell.
        let mut cell = (extent.x * extent.y * extent.z / n * (k as f32 / 2.0)).cbrt();
        for _ in 0..2 {
            let occupied = Grid::occupied(points, lo, cell, extent).max(1) as f32;
            let per = n / occupied;
            cell *= ((k as f32 / 2.0) / per).sqrt().clamp(0.25, 4.0);
        }
        Grid::build(points, lo, cell, extent)
    }

    /// The cell size actually used for `cell`, and the grid's dimensions.
    fn dims(cell: f32, extent: Vec3) -> (f32, [u32; 3]) {
        let cell = cell.max(extent.max_element() / 1e6).max(f32::MIN_POSITIVE);
        let dims = (extent / cell).floor().as_uvec3() + 1;
        (cell, [dims.x, dims.y, dims.z])
    }

    /// How many cells of size `cell` hold points (for sizing the grid): one
    /// bit per cell set in parallel, or, for a grid of more than 2^28 cells,
    /// the distinct keys of a sort.
    fn occupied(points: &[Vec3], origin: Vec3, cell: f32, extent: Vec3) -> usize {
        use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
        let (cell, dims) = Grid::dims(cell, extent);
        let total = dims.iter().map(|&d| u64::from(d)).product::<u64>();
        let key_of = |p: &Vec3| key(cell_of(*p, origin, cell, dims), dims);
        if total <= 1 << 28 {
            let bits: Vec<AtomicU64> = bytemuck::zeroed_vec(total.div_ceil(64) as usize);
            points.par_iter().with_min_len(1 << 12).for_each(|p| {
                let k = key_of(p);
                let word = &bits[(k / 64) as usize];
                let bit = 1u64 << (k % 64);
                // Most points land in a cell already marked: a load first
                // spares the shared cache line a write.
                if word.load(Relaxed) & bit == 0 {
                    word.fetch_or(bit, Relaxed);
                }
            });
            bits.par_iter()
                .map(|w| w.load(Relaxed).count_ones() as usize)
                .sum()
        } else {
            let mut keys: Vec<u64> = points.par_iter().map(key_of).collect();
            keys.par_sort_unstable();
            1 + keys.windows(2).filter(|w| w[0] != w[1]).count()
        }
    }

    fn build(points: &[Vec3], origin: Vec3, cell: f32, extent: Vec3) -> Grid {
        let (cell, dims) = Grid::dims(cell, extent);
        let total = dims.iter().map(|&d| u64::from(d)).product::<u64>();
        let key_of = |p: &Vec3| key(cell_of(*p, origin, cell, dims), dims);
        // Points sorted by (cell key, index). When every key times the point
        // count fits 64 bits, each pair is one integer (a faster sort).
        let n = points.len() as u64;
        let keyed: Vec<(u64, u32)> = if total.checked_mul(n.max(1)).is_some() {
            let mut packed: Vec<u64> = points
                .par_iter()
                .enumerate()
                .map(|(i, p)| key_of(p) * n + i as u64)
                .collect();
            packed.par_sort_unstable();
            packed
                .par_iter()
                .map(|&x| (x / n, (x % n) as u32))
                .collect()
        } else {
            let mut keyed: Vec<(u64, u32)> = points
                .par_iter()
                .enumerate()
                .map(|(i, p)| (key_of(p), i as u32))
                .collect();
            keyed.par_sort_unstable();
            keyed
        };
        let order: Vec<u32> = keyed.iter().map(|k| k.1).collect();
        let mut cells = Vec::new();
        for (at, (k, _)) in keyed.iter().enumerate() {
            if cells.last().is_none_or(|c: &(u64, u32)| c.0 != *k) {
                cells.push((*k, at as u32));
            }
        }
        Grid {
            origin,
            cell,
            dims,
            order,
            rows: Grid::rows(&cells, dims),
            cells,
        }
    }

    /// The table of [`Grid::rows`]: one pass over the sorted cells.
    fn rows(cells: &[(u64, u32)], dims: [u32; 3]) -> Option<Vec<u32>> {
        let count = u64::from(dims[1]) * u64::from(dims[2]);
        if count > 4 * cells.len() as u64 + (1 << 16) {
            return None;
        }
        let dx = u64::from(dims[0]);
        let mut rows = vec![0u32; count as usize + 1];
        let mut at = 0usize;
        for (r, start) in rows.iter_mut().enumerate() {
            while at < cells.len() && cells[at].0 / dx < r as u64 {
                at += 1;
            }
            *start = at as u32;
        }
        Some(rows)
    }

    /// The positions (in the grid's order) of the points of cells x0..=x1 of
    /// row (y, z).
    fn row_points(&self, x0: u32, x1: u32, y: u32, z: u32) -> std::ops::Range<u32> {
        let (lo, hi) = (key([x0, y, z], self.dims), key([x1, y, z], self.dims));
        // The row's own cells (a few) from the table, else all of them.
        let (base, row) = match &self.rows {
            Some(rows) => {
                let r = (z * self.dims[1] + y) as usize;
                let (a, b) = (rows[r] as usize, rows[r + 1] as usize);
                (a, &self.cells[a..b])
            }
            None => (0, &self.cells[..]),
        };
        let a = base + row.partition_point(|e| e.0 < lo);
        let b = a + self.cells[a..base + row.len()].partition_point(|e| e.0 <= hi);
        let at = |c: usize| self.cells.get(c).map_or(self.order.len() as u32, |e| e.1);
        at(a)..at(b)
    }

    /// The k nearest other points of every point of `sorted` (the points in
    /// the grid's order), as positions in that order (`u32::MAX` where fewer
    /// are found; nearest first, ties by position), within `radius` when
    /// given.
    ///
    /// Cell by cell (in parallel): the points of the 27 cells around a cell
    /// are the first candidates of each of its points; a point whose k-th
    /// candidate is farther than the nearest face of that 3 x 3 x 3 block
    /// (or that has fewer than k) searches the next rings of cells on its own.
    async fn knn_sorted(
        &self,
        sorted: &[Vec3],
        k: usize,
        radius: Option<f32>,
        pause: &Pause,
    ) -> Vec<u32> {
        let n = sorted.len();
        let limit = radius.map_or(f32::INFINITY, |r| r * r);
        let mut out = vec![u32::MAX; n * k];
        let bounds: Vec<(usize, usize)> = (0..self.cells.len())
            .map(|c| {
                let start = self.cells[c].1 as usize;
                let end = self.cells.get(c + 1).map_or(n, |e| e.1 as usize);
                (start, end)
            })
            .collect();
        // Hand each cell its slice of the output.
        let mut slices: Vec<&mut [u32]> = Vec::with_capacity(bounds.len());
        let mut rest: &mut [u32] = &mut out;
        for &(start, end) in &bounds {
            let (a, b) = rest.split_at_mut((end - start) * k);
            slices.push(a);
            rest = b;
        }
        // In steps, whole cells of about `pause.chunk()` points at a time.
        let (mut group, mut points) = (Vec::new(), 0);
        for cell in slices.into_iter().zip(bounds.iter().enumerate()) {
            points += cell.1.1.1 - cell.1.1.0;
            group.push(cell);
            if points >= pause.chunk() {
                self.knn_cells(sorted, k, limit, std::mem::take(&mut group));
                points = 0;
                pause.point().await;
            }
        }
        self.knn_cells(sorted, k, limit, group);
        out
    }

    /// [`Grid::knn_sorted`] for a group of cells, each with its slice of
    /// the output and its range of points.
    fn knn_cells(&self, sorted: &[Vec3], k: usize, limit: f32, group: Vec<CellWork<'_>>) {
        group.into_par_iter().for_each_init(
            || (Vec::new(), Default::default(), Vec::new(), Vec::new()),
            |(candidates, near, best, keyed): &mut Scratch, (out, (cell, &(start, end)))| {
                let c = self.unkey(self.cells[cell].0);
                candidates.clear();
                for ring in 0..=1 {
                    self.visit_ring(c, ring, |j| candidates.push(j));
                }
                // Their positions side by side, for the distance loop.
                let [xs, ys, zs, dist] = near;
                for (axis, v) in [&mut *xs, &mut *ys, &mut *zs].into_iter().enumerate() {
                    v.clear();
                    v.extend(candidates.iter().map(|&j| sorted[j as usize][axis]));
                }
                dist.resize(candidates.len(), 0.0);
                // The block's faces, in world units.
                let lo = self.origin
                    + Vec3::new(c[0] as f32 - 1.0, c[1] as f32 - 1.0, c[2] as f32 - 1.0)
                        * self.cell;
                let hi = lo + Vec3::splat(3.0 * self.cell);
                let mut previous = f32::INFINITY;
                for (slot, i) in out.chunks_exact_mut(k).zip(start as u32..end as u32) {
                    let p = sorted[i as usize];
                    // The k smallest of the candidates' distances (a
                    // selection, not an insertion per candidate), each
                    // candidate one integer: the squared distance's bits
                    // above its position (a distance is never negative,
                    // so its bits order like its value), nearest first
                    // and ties by position, in integer compares.
                    //
                    // The previous point of the cell is close by, so
                    // twice its k-th squared distance is a bound that
                    // most candidates fail: the selection runs over the
                    // few within it, and over all when fewer than k are.
                    // Either way the result is the exact k nearest.
                    // The same sum, term for term, as `distance_squared`.
                    for (((d, x), y), z) in dist.iter_mut().zip(&*xs).zip(&*ys).zip(&*zs) {
                        let (dx, dy, dz) = (x - p.x, y - p.y, z - p.z);
                        *d = dx * dx + dy * dy + dz * dz;
                    }
                    // Without a branch per candidate (whether one is
                    // within the bound is a coin toss): each is written,
                    // and the end moves on only past those kept.
                    let select = |keyed: &mut Vec<u64>, bound: f32| {
                        keyed.resize(candidates.len() + 1, 0);
                        let mut kept = 0;
                        for (&j, &d) in candidates.iter().zip(dist.iter()) {
                            keyed[kept] = (u64::from(d.to_bits()) << 32) | u64::from(j);
                            kept += usize::from(j != i && d <= limit && d <= bound);
                        }
                        keyed.truncate(kept);
                    };
                    select(keyed, 2.0 * previous);
                    if keyed.len() < k && previous.is_finite() {
                        select(keyed, f32::INFINITY);
                    }
                    if keyed.len() > k {
                        keyed.select_nth_unstable(k - 1);
                        keyed.truncate(k);
                    }
                    keyed.sort_unstable();
                    best.clear();
                    best.extend(
                        keyed
                            .iter()
                            .map(|&e| (f32::from_bits((e >> 32) as u32), e as u32)),
                    );
                    let gap = (p - lo).min(hi - p).min_element().max(0.0);
                    let settled = best.len() == k && best[k - 1].0 <= gap * gap;

                    if !settled && gap * gap < limit {
                        for ring in 2..=MAX_RING {
                            self.visit_ring(c, ring, |j| {
                                consider(
                                    best,
                                    k,
                                    j,
                                    i,
                                    sorted[j as usize].distance_squared(p),
                                    limit,
                                );
                            });
                            let gap = gap + (ring - 1) as f32 * self.cell;
                            if (best.len() == k && best[k - 1].0 <= gap * gap) || gap * gap >= limit
                            {
                                break;
                            }
                        }
                    }
                    previous = if best.len() == k {
                        best[k - 1].0
                    } else {
                        f32::INFINITY
                    };
                    for (s, b) in slot.iter_mut().zip(best.iter()) {
                        *s = b.1;
                    }
                }
            },
        );
    }

    /// A cell's coordinates from its key.
    fn unkey(&self, key: u64) -> [u32; 3] {
        let [dx, dy, _] = self.dims.map(u64::from);
        [
            (key % dx) as u32,
            ((key / dx) % dy) as u32,
            (key / dx / dy) as u32,
        ]
    }

    /// Calls `f` with every point in the cells at Chebyshev distance `ring`
    /// from cell `c`.
    fn visit_ring(&self, c: [u32; 3], ring: u32, mut f: impl FnMut(u32)) {
        let r = i64::from(ring);
        let [cx, cy, cz] = c.map(i64::from);
        let [dx, dy, dz] = self.dims.map(i64::from);
        for z in (cz - r).max(0)..=(cz + r).min(dz - 1) {
            for y in (cy - r).max(0)..=(cy + r).min(dy - 1) {
                // A row of cells has consecutive keys, so their points are
                // one run of the order: a whole row on the ring's faces, its
                // two ends inside.
                let run =
                    |x0: i64, x1: i64| self.row_points(x0 as u32, x1 as u32, y as u32, z as u32);
                if (z - cz).abs() == r || (y - cy).abs() == r {
                    run((cx - r).max(0), (cx + r).min(dx - 1)).for_each(&mut f);
                } else {
                    if cx - r >= 0 {
                        run(cx - r, cx - r).for_each(&mut f);
                    }
                    if r > 0 && cx + r < dx {
                        run(cx + r, cx + r).for_each(&mut f);
                    }
                }
            }
        }
    }
}

/// Offers point `j` at squared distance `d` to point `i`'s sorted best `k`.
#[inline]
fn consider(best: &mut Vec<(f32, u32)>, k: usize, j: u32, i: u32, d: f32, limit: f32) {
    if j == i || d > limit {
        return;
    }
    let e = (d, j);
    if best.len() == k {
        let last = best[k - 1];
        if e.0 > last.0 || (e.0 == last.0 && e.1 >= last.1) {
            return;
        }
        best.pop();
    }
    let at = best.partition_point(|b| b.0 < e.0 || (b.0 == e.0 && b.1 < e.1));
    best.insert(at, e);
}

fn cell_of(p: Vec3, origin: Vec3, cell: f32, dims: [u32; 3]) -> [u32; 3] {
    let c = ((p - origin) / cell).floor();
    [
        (c.x.max(0.0) as u32).min(dims[0] - 1),
        (c.y.max(0.0) as u32).min(dims[1] - 1),
        (c.z.max(0.0) as u32).min(dims[2] - 1),
    ]
}

fn key(c: [u32; 3], dims: [u32; 3]) -> u64 {
    (u64::from(c[2]) * u64::from(dims[1]) + u64::from(c[1])) * u64::from(dims[0]) + u64::from(c[0])
}

/// Orients the normals consistently: from a seed per connected part of the
/// (symmetrised) neighbour graph, along a minimum spanning tree of
/// 1 - |n_i . n_j| (built with a bucketed queue, so near-ties may pick
/// another edge of the same weight), each normal flipped to agree with the
/// one it was reached from. Then each part's sign: most normals away from
/// the centroid, or towards the viewpoint.
///
/// The graph is each point's k nearest (`knn`, `u32::MAX` for none) plus
/// the reverse of every edge that is not mutual, found in parallel and
/// sorted, so a point reaches everyone who lists it.
///
/// A big cloud is cut into up to [`REGIONS`] ranges of the grid's order
/// (slabs of cells), by its size alone, so the result does not depend on
/// the thread count. Each range is propagated on its own core, over the
/// edges inside it, into pieces. Then the pieces are joined across the
/// edges between them: each pair of pieces votes with the sum of n_i . n_j
/// over its edges (positive: they agree), and the pairs are joined by the
/// strongest vote first (Kruskal with a parity bit), the second piece
/// flipped where the vote is negative.
fn orient(points: &[Vec3], normals: &mut [Vec3], knn: &[u32], k: usize, viewpoint: Option<Vec3>) {
    let n = points.len();
    let (rev_offsets, rev) = reverse_edges(knn, k);
    let centroid = points
        .par_iter()
        .fold(|| DVec3::ZERO, |a, p| a + p.as_dvec3())
        .reduce(|| DVec3::ZERO, |a, b| a + b)
        / n as f64;
    let centroid = centroid.as_vec3();
    let graph = Graph {
        points,
        knn,
        k,
        rev: &rev,
        rev_offsets: &rev_offsets,
        centroid,
        viewpoint,
    };
    // Each point's piece: the position of the seed it was reached from.
    let mut part = vec![u32::MAX; n];
    // (Pieces are named by a point's position, shifted by one in the join.)
    let regions = if n < 1 << 31 {
        (n / REGION_POINTS).clamp(1, REGIONS)
    } else {
        1
    };
    let bound = |r: usize| r * n / regions;
    let lengths: Vec<usize> = (0..regions).map(|r| bound(r + 1) - bound(r)).collect();
    crate::crease::split_lengths(normals, lengths.iter().copied())
        .into_par_iter()
        .zip(crate::crease::split_lengths(
            &mut part,
            lengths.iter().copied(),
        ))
        .enumerate()
        .for_each(|(r, (normals, part))| graph.propagate(bound(r), normals, part));
    if regions > 1 {
        join_pieces(normals, &mut part, knn, k);
    }
    // Each part's global sign by vote.
    let mut votes = vec![0i64; n];
    for i in 0..n {
        let want = match viewpoint {
            Some(v) => v - points[i],
            None => points[i] - centroid,
        };
        votes[part[i] as usize] += if normals[i].dot(want) >= 0.0 { 1 } else { -1 };
    }
    normals
        .par_iter_mut()
        .zip(part.par_iter())
        .for_each(|(nm, &p)| {
            if votes[p as usize] < 0 {
                *nm = -*nm;
            }
        });
}

/// At most this many ranges are oriented side by side ...
const REGIONS: usize = 8;
/// ... each of at least this many points.
const REGION_POINTS: usize = 8192;

/// The symmetrised neighbour graph, and what decides a seed's sign.
struct Graph<'a> {
    points: &'a [Vec3],
    knn: &'a [u32],
    k: usize,
    rev: &'a [u32],
    rev_offsets: &'a [u32],
    centroid: Vec3,
    viewpoint: Option<Vec3>,
}

impl Graph<'_> {
    /// Propagates the normals of points `lo..lo + normals.len()` over the
    /// edges between them (lazy Prim with a bucketed queue), from seeds
    /// farthest from the centroid first: the farthest of all, then the
    /// farthest of those not reached yet. A seed's normal is turned away
    /// from the centroid (or towards the viewpoint). `part` gets each
    /// point's seed.
    fn propagate(&self, lo: usize, normals: &mut [Vec3], part: &mut [u32]) {
        const BUCKETS: usize = 1024;
        let m = normals.len();
        let points = &self.points[lo..lo + m];
        let (knn, k) = (self.knn, self.k);
        let inside = |j: u32| (j as usize).wrapping_sub(lo) < m;
        let mut buckets: Vec<Vec<(u32, u32)>> = vec![Vec::new(); BUCKETS];
        let mut done = vec![false; m];
        // The lightest edge offered to each point so far (lazy Prim: a point
        // is queued again only through a lighter edge), and 0 once it is
        // reached. Entries are local positions.
        let mut best = vec![BUCKETS as u16; m];
        let away = |i: usize| points[i].distance_squared(self.centroid);
        let farthest = |ids: &mut Vec<u32>| {
            ids.sort_unstable_by(|&a, &b| {
                away(b as usize)
                    .total_cmp(&away(a as usize))
                    .then(a.cmp(&b))
            });
        };
        let first = (0..m as u32)
            .max_by(|&a, &b| {
                away(a as usize)
                    .total_cmp(&away(b as usize))
                    .then(b.cmp(&a))
            })
            .unwrap_or(0);
        let mut seeds = vec![first];
        let mut rest_sorted = false;
        let mut at = 0;
        loop {
            let Some(&seed) = seeds.get(at) else {
                if rest_sorted {
                    break;
                }
                // Whatever the first part did not reach, farthest first.
                seeds = (0..m as u32).filter(|&i| !done[i as usize]).collect();
                farthest(&mut seeds);
                rest_sorted = true;
                at = 0;
                continue;
            };
            at += 1;
            let seed = seed as usize;
            if done[seed] {
                continue;
            }
            let want = match self.viewpoint {
                Some(v) => v - points[seed],
                None => points[seed] - self.centroid,
            };
            if normals[seed].dot(want) < 0.0 {
                normals[seed] = -normals[seed];
            }
            let piece = (lo + seed) as u32;
            let mut lowest = 0;
            let queue = |buckets: &mut Vec<Vec<(u32, u32)>>,
                         best: &mut [u16],
                         lowest: &mut usize,
                         from: usize,
                         normals: &[Vec3]| {
                let nf = normals[from];
                let g = lo + from;
                let forward = knn[g * k..(g + 1) * k]
                    .iter()
                    .take_while(|&&j| j != u32::MAX);
                let backward =
                    &self.rev[self.rev_offsets[g] as usize..self.rev_offsets[g + 1] as usize];
                for &j in forward.chain(backward) {
                    if !inside(j) {
                        continue;
                    }
                    let j = j - lo as u32;
                    // A point reached (its best is 0) or already offered in
                    // the lightest bucket can get no lighter edge.
                    let was = best[j as usize];
                    if was == 0 {
                        continue;
                    }
                    let w = 1.0 - nf.dot(normals[j as usize]).abs();
                    let b = (w.clamp(0.0, 1.0) * (BUCKETS - 1) as f32) as u16;
                    if b < was {
                        best[j as usize] = b;
                        buckets[usize::from(b)].push((j, from as u32));
                        *lowest = (*lowest).min(usize::from(b));
                    }
                }
            };
            done[seed] = true;
            best[seed] = 0;
            part[seed] = piece;
            queue(&mut buckets, &mut best, &mut lowest, seed, normals);
            while lowest < BUCKETS {
                let Some((j, from)) = buckets[lowest].pop() else {
                    lowest += 1;
                    continue;
                };
                let j = j as usize;
                if done[j] {
                    continue;
                }
                if normals[j].dot(normals[from as usize]) < 0.0 {
                    normals[j] = -normals[j];
                }
                done[j] = true;
                best[j] = 0;
                part[j] = piece;
                queue(&mut buckets, &mut best, &mut lowest, j, normals);
            }
        }
    }
}

/// Joins the pieces of the regions across the edges between them (see
/// [`orient`]); `part` then names each point's joined part (the seed of its
/// root piece) and every normal agrees with its part's root piece.
fn join_pieces(normals: &mut [Vec3], part: &mut [u32], knn: &[u32], k: usize) {
    // Every edge between two pieces, as (smaller piece, larger piece, i, j)
    // in one order whatever the thread count, so the sums below are too.
    let mut between: Vec<(u64, u64)> = knn
        .par_chunks(k)
        .enumerate()
        .flat_map_iter(|(i, nb)| {
            let part = &*part;
            nb.iter()
                .take_while(|&&j| j != u32::MAX)
                .filter(move |&&j| part[j as usize] != part[i])
                .map(move |&j| {
                    let (a, b) = (part[i], part[j as usize]);
                    let pair = (u64::from(a.min(b)) << 32) | u64::from(a.max(b));
                    (pair, ((i as u64) << 32) | u64::from(j))
                })
        })
        .collect();
    between.par_sort_unstable();
    // Per pair of pieces: the vote, summed in that order.
    let mut votes: Vec<(u32, u32, f64)> = Vec::new();
    for &(pair, ij) in &between {
        let (i, j) = ((ij >> 32) as usize, (ij & 0xffff_ffff) as usize);
        let d = f64::from(normals[i].dot(normals[j]));
        let (a, b) = ((pair >> 32) as u32, pair as u32);
        match votes.last_mut() {
            Some(v) if v.0 == a && v.1 == b => v.2 += d,
            _ => votes.push((a, b, d)),
        }
    }
    drop(between);
    votes.sort_by(|x, y| {
        y.2.abs()
            .total_cmp(&x.2.abs())
            .then((x.0, x.1).cmp(&(y.0, y.1)))
    });
    // Union-find over the pieces (named by their seeds) with a parity bit:
    // link[p] = parent << 1 | (p flipped relative to its parent).
    let n = normals.len();
    let mut link: Vec<u32> = Vec::new();
    link.resize(n, u32::MAX);
    for &p in part.iter() {
        link[p as usize] = p << 1;
    }
    fn find(link: &[u32], mut x: u32) -> (u32, u32) {
        let mut parity = 0;
        while link[x as usize] >> 1 != x {
            parity ^= link[x as usize] & 1;
            x = link[x as usize] >> 1;
        }
        (x, parity)
    }
    for &(a, b, vote) in &votes {
        let ((ra, pa), (rb, pb)) = (find(&link, a), find(&link, b));
        if ra != rb {
            // b's normals flip relative to a's when they disagree.
            let rel = u32::from(vote < 0.0);
            let (root, child) = if ra < rb { (ra, rb) } else { (rb, ra) };
            link[child as usize] = (root << 1) | (pa ^ pb ^ rel);
        }
    }
    normals
        .par_iter_mut()
        .zip(part.par_iter_mut())
        .for_each(|(nm, p)| {
            let (root, parity) = find(&link, *p);
            if parity == 1 {
                *nm = -*nm;
            }
            *p = root;
        });
}

/// The edges i -> j of the k-nearest graph whose reverse is not in it (j
/// does not list i), as lists per j: offsets (n + 1) and the i's, sorted.
fn reverse_edges(knn: &[u32], k: usize) -> (Vec<u32>, Vec<u32>) {
    let n = knn.len() / k;
    // A whole list at once (u32::MAX never equals an index): the compiler
    // compares it in vectors.
    let lists = |j: usize, i: u32| {
        knn[j * k..(j + 1) * k]
            .iter()
            .fold(false, |f, &x| f | (x == i))
    };
    // (j, i) in the order of i, then a counting sort by j (which keeps
    // each j's i's in order).
    let pairs: Vec<(u32, u32)> = knn
        .par_chunks(k)
        .enumerate()
        .flat_map_iter(|(i, nb)| {
            nb.iter()
                .take_while(|&&j| j != u32::MAX)
                .filter(move |&&j| !lists(j as usize, i as u32))
                .map(move |&j| (j, i as u32))
        })
        .collect();
    let mut offsets = vec![0u32; n + 1];
    for &(j, _) in &pairs {
        offsets[j as usize + 1] += 1;
    }
    for j in 0..n {
        offsets[j + 1] += offsets[j];
    }
    let mut at = offsets.clone();
    let mut rev = vec![0u32; pairs.len()];
    for &(j, i) in &pairs {
        rev[at[j as usize] as usize] = i;
        at[j as usize] += 1;
    }
    (offsets, rev)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform numbers in [0, 1) from a fixed xorshift seeded by `x`.
    fn uniform(mut x: u64) -> impl FnMut() -> f32 {
        move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    /// Points spread through a unit cube (a fixed xorshift), some sharing
    /// cells and positions.
    fn scattered(n: usize) -> Vec<Vec3> {
        let mut next = uniform(0x9e37_79b9_7f4a_7c15);
        let mut p: Vec<Vec3> = (0..n).map(|_| Vec3::new(next(), next(), next())).collect();
        p[n - 1] = p[0];
        p
    }

    #[test]
    fn the_grid_counts_and_sorts_its_cells_exactly() {
        let points = scattered(3000);
        let extent = Vec3::ONE;
        // Cells of 0.1 (a bitmap of 1331 cells) and of 1e-3 (over 2^28
        // cells: the sort), and the finest grid (1e6 a side, whose keys
        // times the point count overflow 64 bits: pairs are sorted).
        for cell in [0.1, 1e-3, 1e-7] {
            let (c, dims) = Grid::dims(cell, extent);
            let keys: Vec<u64> = points
                .iter()
                .map(|p| key(cell_of(*p, Vec3::ZERO, c, dims), dims))
                .collect();
            let distinct: std::collections::BTreeSet<u64> = keys.iter().copied().collect();
            assert_eq!(
                Grid::occupied(&points, Vec3::ZERO, cell, extent),
                distinct.len()
            );
            let grid = Grid::build(&points, Vec3::ZERO, cell, extent);
            let mut want: Vec<u32> = (0..points.len() as u32).collect();
            want.sort_by_key(|&i| (keys[i as usize], i));
            assert_eq!(grid.order, want, "cell {cell}");
            assert_eq!(grid.cells.len(), distinct.len());
            // Rows found from the table and by the binary search agree.
            assert_eq!(grid.rows.is_some(), cell == 0.1);
            let mut searched = Grid::build(&points, Vec3::ZERO, cell, extent);
            searched.rows = None;
            let [dx, dy, dz] = grid.dims;
            for z in 0..dz.min(12) {
                for y in 0..dy.min(12) {
                    for (x0, x1) in [(0, dx - 1), (1, 3.min(dx - 1)), (dx / 2, dx / 2)] {
                        assert_eq!(
                            grid.row_points(x0, x1, y, z),
                            searched.row_points(x0, x1, y, z)
                        );
                    }
                }
            }
        }
    }

    /// Estimation in steps, a few hundred points a chunk, gives the normals
    /// of one in one go, bit for bit.
    #[test]
    fn estimation_in_steps_gives_the_same_normals() {
        let points = scattered(5000);
        let opts = EstimateOptions::default();
        let whole = estimate_normals(&points, &opts);
        let pause = Pause::every(std::time::Duration::ZERO).with_chunk(300);
        let stepped = crate::steps::finish(estimate_normals_stepped(&points, &opts, &pause));
        assert_eq!(whole.normals, stepped.normals);
        assert_eq!(whole.fallbacks, stepped.fallbacks);
        // The search and the fits each stop once a chunk, at least.
        assert!(pause.stops() >= 2 * 5000 / 300, "{} stops", pause.stops());
    }

    #[test]
    fn the_smallest_eigenvector_of_known_matrices() {
        // diag(3, 1, 0.1): the smallest is z.
        let (v, share) = smallest_eigenvector([3.0, 0.0, 0.0, 1.0, 0.0, 0.1]).unwrap();
        assert!((v.abs() - Vec3::Z).length() < 1e-6, "{v}");
        assert!((share - 0.1 / 4.1).abs() < 1e-6);
        // A plane's scatter rotated: points in the plane x + y = 0 have
        // covariance with the smallest axis (1, 1, 0)/sqrt 2.
        let u = DVec3::new(1.0, -1.0, 0.0).normalize();
        let w = DVec3::Z;
        let mut c = [0.0; 6];
        for (s, t) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 2.0), (0.0, -2.0), (0.5, 0.5)] {
            let p = u * s + w * t;
            c[0] += p.x * p.x;
            c[1] += p.x * p.y;
            c[2] += p.x * p.z;
            c[3] += p.y * p.y;
            c[4] += p.y * p.z;
            c[5] += p.z * p.z;
        }
        let (v, share) = smallest_eigenvector(c).unwrap();
        let want = Vec3::new(1.0, 1.0, 0.0).normalize();
        assert!(v.dot(want).abs() > 1.0 - 1e-6, "{v}");
        assert!(share.abs() < 1e-9);
        // No plane: the identity, or nothing.
        assert!(smallest_eigenvector([1.0, 0.0, 0.0, 1.0, 0.0, 1.0]).is_none());
        assert!(smallest_eigenvector([0.0; 6]).is_none());
    }

    /// The grid's neighbours of every point in the points' numbering.
    fn knn_of(pts: &[Vec3], k: usize, radius: Option<f32>) -> (Grid, Vec<u32>) {
        let grid = Grid::new(pts, k);
        let sorted: Vec<Vec3> = grid.order.iter().map(|&i| pts[i as usize]).collect();
        let in_grid = crate::steps::finish(grid.knn_sorted(
            &sorted,
            k,
            radius,
            &crate::steps::Pause::never(),
        ));
        let mut got = vec![u32::MAX; pts.len() * k];
        for (at, &i) in grid.order.iter().enumerate() {
            for (s, &j) in got[i as usize * k..][..k]
                .iter_mut()
                .zip(&in_grid[at * k..][..k])
            {
                *s = if j == u32::MAX {
                    j
                } else {
                    grid.order[j as usize]
                };
            }
        }
        (grid, got)
    }

    #[test]
    fn knn_matches_brute_force() {
        // A noisy grid with duplicates and an outlier.
        let mut pts: Vec<Vec3> = (0..900)
            .map(|i| {
                let (x, y) = ((i % 30) as f32, (i / 30) as f32);
                Vec3::new(x * 0.1, y * 0.1, ((i * 7919) % 13) as f32 * 0.003)
            })
            .collect();
        pts.push(pts[17]);
        // An outlier far out: it keeps what the nearby rings hold (nothing),
        // and is nobody's neighbour.
        pts.push(Vec3::new(40.0, 40.0, 40.0));
        let outlier = pts.len() - 1;
        for k in [3, 8, 16] {
            let (_, got) = knn_of(&pts, k, None);
            assert!(got[outlier * k..].iter().all(|&j| j == u32::MAX));
            for i in 0..outlier {
                let mut all: Vec<(f32, u32)> = (0..outlier as u32)
                    .filter(|&j| j as usize != i)
                    .map(|j| (pts[j as usize].distance_squared(pts[i]), j))
                    .collect();
                all.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                // The same distances (ties may be broken by another order).
                let want: Vec<f32> = all[..k].iter().map(|a| a.0).collect();
                let ours: Vec<f32> = got[i * k..(i + 1) * k]
                    .iter()
                    .map(|&j| pts[j as usize].distance_squared(pts[i]))
                    .collect();
                assert_eq!(ours, want, "point {i}, k {k}");
            }
        }
    }

    #[test]
    fn knn_matches_brute_force_where_the_density_is_uneven() {
        // A dense patch (2,500 points in a 0.25 square) beside a sparse one
        // (400 in a 2 x 2 square), both in z = 0 with a little relief: the
        // grid's cells suit the dense patch, so a sparse point's k nearest
        // lie several rings of cells out. Each must still be the exact k
        // nearest (distances compared, as ties may fall either way), with
        // and without a radius. A search that stops a ring early is caught
        // here; one that stops a ring late only costs time.
        let mut next = uniform(0x2545_f491_4f6c_dd1d);
        let mut pts: Vec<Vec3> = (0..2500)
            .map(|_| Vec3::new(next() * 0.25, next() * 0.25, next() * 0.01))
            .collect();
        pts.extend((0..400).map(|_| Vec3::new(0.3 + next() * 2.0, next() * 2.0, next() * 0.01)));
        let k = 12;
        for radius in [None, Some(0.4f32)] {
            let (grid, got) = knn_of(&pts, k, radius);
            let limit = radius.map_or(f32::INFINITY, |r| r * r);
            // How far out the search had to go: the points checked whose
            // k-th neighbour lies past 2 and past 4 cells.
            let (mut past2, mut past4) = (0, 0);
            for i in 0..pts.len() {
                let mut all: Vec<f32> = (0..pts.len())
                    .filter(|&j| j != i)
                    .map(|j| pts[j].distance_squared(pts[i]))
                    .filter(|&d| d <= limit)
                    .collect();
                all.sort_unstable_by(f32::total_cmp);
                all.truncate(k);
                let far = all.last().map_or(0.0, |d| d.sqrt() / grid.cell);
                // Beyond the last ring searched nothing is promised.
                if far > (MAX_RING - 1) as f32 {
                    continue;
                }
                past2 += usize::from(far > 2.0);
                past4 += usize::from(far > 4.0);
                let ours: Vec<f32> = got[i * k..(i + 1) * k]
                    .iter()
                    .take_while(|&&j| j != u32::MAX)
                    .map(|&j| pts[j as usize].distance_squared(pts[i]))
                    .collect();
                assert_eq!(ours, all, "point {i}, radius {radius:?}");
            }
            if radius.is_none() {
                assert!(
                    past2 >= 150 && past4 >= 100,
                    "{past2} {past4}: not uneven enough"
                );
            }
        }
    }

    /// Two tight clusters far apart and a point between them that lists
    /// three of the first cluster while nobody lists it. Only the reverse
    /// of its edges lets the first cluster's part reach it; on its own its
    /// vote would keep its flipped normal.
    #[test]
    fn a_point_nobody_lists_is_reached_through_the_reverse_edges() {
        let mut points = Vec::new();
        for c in [-10.0f32, 10.0] {
            for (dx, dy) in [(0.0, 0.0), (0.1, 0.0), (0.0, 0.1), (0.1, 0.1)] {
                points.push(Vec3::new(c + dx, dy, 0.0));
            }
        }
        points.push(Vec3::new(0.0, 0.0, -1.0));
        let mut knn = Vec::new();
        for i in 0..8u32 {
            let base = i / 4 * 4;
            knn.extend((base..base + 4).filter(|&j| j != i));
        }
        knn.extend([0, 1, 2]);
        let (offsets, rev) = reverse_edges(&knn, 3);
        assert_eq!(
            rev,
            [8, 8, 8],
            "the reverse of 8's three edges, nothing else"
        );
        assert_eq!(offsets[..4], [0, 1, 2, 3]);
        assert!(offsets[4..].iter().all(|&o| o == 3));
        let mut normals = vec![Vec3::Z; 9];
        normals[8] = -Vec3::Z;
        orient(&points, &mut normals, &knn, 3, None);
        assert!(normals.iter().all(|&n| n == Vec3::Z), "{normals:?}");
    }
}
