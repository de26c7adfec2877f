//! Whether a mesh is a closed surface seen from outside: every edge shared by
//! exactly two faces that run it in opposite directions, and the faces of
//! every connected piece pointing outwards (positive signed volume). From
//! outside such a mesh no back face can be seen (a ray meets a front face
//! first), so a renderer may skip them without changing the image. One piece
//! wound the other way (a mirrored part, common in exported scenes) shows its
//! back faces from outside, whatever the total volume says.

use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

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
    /// Connected pieces (faces joined through shared vertices); counted only
    /// when `closed`, else 0.
    pub pieces: usize,
    /// Pieces whose own signed volume is not positive (facing inwards, or
    /// flat); counted only when `closed`.
    pub inward_pieces: usize,
}

impl Closure {
    /// Closed and pointing outwards: back faces are never visible from outside.
    #[must_use]
    pub fn back_faces_hidden(&self) -> bool {
        self.closed && self.volume > 0.0 && self.pieces > 0 && self.inward_pieces == 0
    }
}

/// Checks the faces' edges (each polygon's, cyclically) and sums the signed
/// volume (fans from each polygon's first corner), in total and, for a closed
/// mesh, per connected piece. All cores; one sort of the edges, beside one
/// union-find pass over the faces.
/// Faces of fewer than three corners are left out: they bound nothing.
#[must_use]
pub fn closure(positions: &[Vec3], faces: FaceList<'_>) -> Closure {
    match crate::faces::Solid::of(faces) {
        Some(solid) => closure_of(positions, solid.faces()),
        None => closure_of(positions, faces),
    }
}

/// [`closure`] of faces that all have three corners or more.
fn closure_of(positions: &[Vec3], faces: FaceList<'_>) -> Closure {
    let closed = edges_closed(positions.len(), faces);
    let volume = || {
        (0..faces.len())
            .into_par_iter()
            .with_min_len(1 << 14)
            .map(|f| face_volume(positions, faces.face(f)))
            .sum::<f64>()
            / 6.0
    };
    if !closed {
        return Closure {
            closed,
            volume: volume(),
            pieces: 0,
            inward_pieces: 0,
        };
    }
    // The pieces (one pass on one core) beside the total volume.
    let (volume, piece) = rayon::join(volume, || pieces(positions.len(), faces));
    let (pieces, inward_pieces) = if piece.count <= 1 {
        (piece.count, usize::from(piece.count == 1 && volume <= 0.0))
    } else {
        // Each piece's own volume (vertices are numbered by piece).
        let mut sums = vec![0.0f64; piece.count];
        for f in 0..faces.len() {
            let face = faces.face(f);
            if let Some(&first) = face.first() {
                sums[piece.of[first as usize] as usize] += face_volume(positions, face);
            }
        }
        (piece.count, sums.iter().filter(|&&v| v <= 0.0).count())
    };
    Closure {
        closed,
        volume,
        pieces,
        inward_pieces,
    }
}

/// Six times the signed volume of the cone from the origin over `face`.
#[inline]
pub(crate) fn face_volume(positions: &[Vec3], face: &[u32]) -> f64 {
    let Some(&first) = face.first() else {
        return 0.0;
    };
    let p0 = positions[first as usize].as_dvec3();
    let mut v = 0.0;
    for k in 1..face.len().saturating_sub(1) {
        let p1 = positions[face[k] as usize].as_dvec3();
        let p2 = positions[face[k + 1] as usize].as_dvec3();
        v += p0.dot(p1.cross(p2));
    }
    v
}

/// The connected pieces: each vertex's piece number (0, 1, ... in order of
/// their smallest vertex; vertices in no face get pieces of their own, which
/// are not counted), and how many pieces have faces.
pub(crate) struct Pieces {
    pub(crate) of: Vec<u32>,
    pub(crate) count: usize,
}

pub(crate) fn pieces(n: usize, faces: FaceList<'_>) -> Pieces {
    pieces_with(n, faces, |_| {})
}

/// [`pieces`], handing each face to `visit` in order on the way (a sum
/// over the faces rides along with the union-find's own pass over them).
pub(crate) fn pieces_with(n: usize, faces: FaceList<'_>, mut visit: impl FnMut(&[u32])) -> Pieces {
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            let up = p[p[x as usize] as usize];
            p[x as usize] = up;
            x = up;
        }
        x
    }
    // Union by the smaller root, with path halving: one pass, in the faces'
    // order (stored meshes keep neighbours close, so this stays in cache).
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let mut used = vec![false; n];
    // The first corner's root is kept across the face: after a join it is
    // the smaller of the two roots, the new root (every piece's root ends
    // as its smallest vertex, whatever the order of the joins).
    let mut join = |face: &[u32]| {
        visit(face);
        let Some(&first) = face.first() else { return };
        used[first as usize] = true;
        let mut a = find(&mut parent, first);
        for &v in &face[1..] {
            used[v as usize] = true;
            let b = find(&mut parent, v);
            if a != b {
                let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                parent[hi as usize] = lo;
                a = lo;
            }
        }
    };
    match faces.offsets() {
        None => faces.indices().chunks_exact(3).for_each(&mut join),
        Some(_) => (0..faces.len()).for_each(|f| join(faces.face(f))),
    }
    number_pieces(parent, |v| used[v])
}

/// A union-find's links as [`Pieces`]: every link points to a smaller
/// vertex (each root its piece's smallest), so one pass in order turns each
/// link into the root, and a second numbers the roots and labels every
/// vertex with its root's number. Only roots that `counted` says have faces
/// are counted; a vertex in no face gets the number before it.
pub(crate) fn number_pieces(mut parent: Vec<u32>, counted: impl Fn(usize) -> bool) -> Pieces {
    let n = parent.len();
    for v in 0..n {
        parent[v] = parent[parent[v] as usize];
    }
    let mut count = 0;
    for v in 0..n {
        let r = parent[v] as usize;
        parent[v] = if r == v {
            if counted(v) {
                count += 1;
            }
            (count.max(1) - 1) as u32
        } else {
            parent[r]
        };
    }
    Pieces { of: parent, count }
}

/// [`pieces`] from the vertex -> edge map ([`out_edges`]): each piece by a
/// search from its smallest vertex along the edges out (a face is a cycle
/// of them, so a piece's vertices are all reached from any of its own),
/// the pieces numbered in that order and a vertex with no face labelled as
/// [`pieces`] labels it; the same numbers as [`pieces`]. One visit per
/// edge where the union-find took a find per corner (a small mesh, whose
/// map is built anyway, on one core).
pub(crate) fn pieces_from_out(out: &OutEdges) -> Pieces {
    let n = out.offsets.len() - 1;
    const NONE: u32 = u32::MAX;
    let mut of = vec![NONE; n];
    let mut todo: Vec<u32> = Vec::new();
    let mut count = 0u32;
    for v in 0..n {
        if of[v] != NONE {
            continue;
        }
        if out.of(v).is_empty() {
            of[v] = count.max(1) - 1;
            continue;
        }
        of[v] = count;
        todo.push(v as u32);
        while let Some(x) = todo.pop() {
            for e in out.of(x as usize) {
                let b = e.load(Relaxed) as u32 as usize;
                if of[b] == NONE {
                    of[b] = count;
                    todo.push(b as u32);
                }
            }
        }
        count += 1;
    }
    Pieces {
        of,
        count: count as usize,
    }
}

/// The edge pass ([`out_counts`] at every vertex, as `up + down - 2 *
/// reversed`) on one core, for a small mesh: each vertex stamps the
/// vertices its edges come from and run to in two arrays indexed by
/// vertex, so an edge's reverse and a repeated edge are one look-up each,
/// where the lanes compared every edge with every other. `None` as
/// [`out_counts`] gives it.
pub(crate) fn open_counts_serial(out: &OutEdges) -> Option<Vec<i32>> {
    let n = out.offsets.len() - 1;
    let mut to = vec![u32::MAX; n];
    let mut from = vec![u32::MAX; n];
    let mut counts = Vec::with_capacity(n);
    for a in 0..n {
        let row = out.of(a);
        let a32 = a as u32;
        for e in row {
            from[(e.load(Relaxed) >> 32) as usize] = a32;
        }
        let (mut bad, mut open) = (false, 0i32);
        for e in row {
            let b = e.load(Relaxed) as u32;
            bad |= (b == a32) | (to[b as usize] == a32);
            to[b as usize] = a32;
            // Up with its reverse: -1; up without, or down: +1.
            open += 1 - 2 * i32::from((b > a32) & (from[b as usize] == a32));
        }
        if bad {
            return None;
        }
        counts.push(open);
    }
    Some(counts)
}

/// Each vertex's edges: for each of its corners, the vertex the corner's
/// edge runs to (the face's next corner, low half) and the one the edge
/// into it runs from (the previous corner, high half), by a parallel
/// counting sort (as for the crease), in index-buffer order. With both ends
/// at hand, whether an edge out has its reverse is a question about the
/// vertex's own slots (is its target one of the sources?), not a look-up in
/// another vertex's.
pub(crate) fn out_edges(n: usize, faces: FaceList<'_>) -> OutEdges {
    let idx = faces.indices();
    let pack = |prev: u32, next: u32| u64::from(prev) << 32 | u64::from(next);
    let Some(cface) = crate::crease::corner_faces(faces) else {
        // Triangles: the other corners are found from the corner alone (this
        // runs once per corner).
        let ends = |c: usize| match c % 3 {
            0 => pack(idx[c + 2], idx[c + 1]),
            1 => pack(idx[c - 1], idx[c + 1]),
            _ => pack(idx[c - 1], idx[c - 2]),
        };
        return crate::crease::adjacency(idx, |v| v, n, ends);
    };
    let ends = |c: usize| {
        let (prev, next) = crate::crease::neighbours(faces, cface[c] as usize, c);
        pack(prev, next)
    };
    crate::crease::adjacency(idx, |v| v, n, ends)
}

/// [`out_edges`] of triangles on this core: the same map (each vertex's
/// slots in index-buffer order), by a plain counting sort that takes a
/// triangle's three corners at once, with no parts and no per-corner look-up
/// of the corner's place in its face. For a small mesh (the batch's), whose
/// core has nothing else to do.
pub(crate) fn out_edges_serial(n: usize, idx: &[u32]) -> OutEdges {
    let pack = |prev: u32, next: u32| u64::from(prev) << 32 | u64::from(next);
    let mut at = crate::crease::Cursors::new(n, idx.iter().copied());
    let corners: Vec<AtomicU64> = bytemuck::zeroed_vec(idx.len());
    let mut put = |v: u32, value: u64| corners[at.next(v)].store(value, Relaxed);
    for t in idx.chunks_exact(3) {
        let (a, b, c) = (t[0], t[1], t[2]);
        put(a, pack(c, b));
        put(b, pack(a, c));
        put(c, pack(b, a));
    }
    crate::crease::Adjacency {
        offsets: at.offsets(),
        corners,
    }
}

/// [`out_edges`]' map.
pub(crate) type OutEdges = crate::crease::Adjacency<AtomicU64>;

/// Whether every edge is shared by two faces running it opposite ways. Each
/// vertex gets the vertices its edges run to and come from (a parallel
/// counting sort, as for the crease). The mesh is closed when no edge runs from a
/// vertex to itself, no vertex has two edges to the same vertex, every edge
/// a -> b with a < b has its edge b -> a, and there are as many edges
/// running down as up (so every downward edge is one of those): see
/// [`out_counts`].
fn edges_closed(n: usize, faces: FaceList<'_>) -> bool {
    if faces.indices().is_empty() {
        return false;
    }
    let out = out_edges(n, faces);
    // Every vertex without a loop or a repeated edge, every edge up with its
    // reverse, and as many edges up as down overall.
    let (good, balance) = (0..n)
        .into_par_iter()
        .with_min_len(1 << 12)
        .map(|a| match out_counts(&out, a) {
            Some(c) if c.reversed == c.up => (true, i64::from(c.up) - i64::from(c.down)),
            _ => (false, 0),
        })
        .reduce(|| (true, 0), |x, y| (x.0 && y.0, x.1 + y.1));
    good && balance == 0
}

/// What [`out_counts`] finds at a vertex.
pub(crate) struct OutCounts {
    /// Edges out to a greater vertex.
    pub(crate) up: i32,
    /// Of those, the ones whose reverse edge exists.
    pub(crate) reversed: i32,
    /// Edges out to a smaller vertex.
    pub(crate) down: i32,
}

/// Vertex `a`'s edges out (`out` from [`out_edges`]): `None` when one runs
/// from `a` to itself or two run to the same vertex. A mesh is closed when
/// no vertex gives `None`, every edge up has its reverse and there are as
/// many edges up as down (so every edge down is the reverse of one up); a
/// vertex with two edges to the same vertex makes that vertex's own count
/// `None`, so asking whether a reverse exists is enough. The reverse of
/// a -> b exists when some edge into `a` comes from b.
#[inline]
pub(crate) fn out_counts(out: &OutEdges, a: usize) -> Option<OutCounts> {
    let mine = out.of(a);
    let mut c = OutCounts {
        up: 0,
        reversed: 0,
        down: 0,
    };
    let a = a as u32;
    // Up to 8 edges (nearly every vertex): the targets and sources in padded
    // arrays (the padding, above every vertex, matches none), so that each
    // test compares with all of them at once; more test one by one. (Two
    // loops: one loop choosing its tests by the size took 11% more
    // instructions, 84.5M -> 94.1M on 10 bunny thumbnails.)
    const SMALL: usize = 8;
    if mine.len() <= SMALL {
        let mut from = [u32::MAX; SMALL];
        for (f, e) in from.iter_mut().zip(mine) {
            *f = (e.load(Relaxed) >> 32) as u32;
        }
        let has =
            |set: &[u32; SMALL], b: u32| set.iter().fold(0u32, |m, &x| m | u32::from(x == b)) != 0;
        let mut seen = [u32::MAX; SMALL];
        for (i, e) in mine.iter().enumerate() {
            let b = e.load(Relaxed) as u32;
            if b == a || has(&seen, b) {
                return None;
            }
            seen[i] = b;
            if b < a {
                c.down += 1;
            } else {
                c.up += 1;
                c.reversed += i32::from(has(&from, b));
            }
        }
        return Some(c);
    }
    for (i, e) in mine.iter().enumerate() {
        let b = e.load(Relaxed) as u32;
        if b == a || mine[..i].iter().any(|o| o.load(Relaxed) as u32 == b) {
            return None;
        }
        if b < a {
            c.down += 1;
            continue;
        }
        c.up += 1;
        if mine.iter().any(|o| (o.load(Relaxed) >> 32) as u32 == b) {
            c.reversed += 1;
        }
    }
    Some(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pick(seed: &mut u64, n: u64) -> u64 {
        *seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (*seed >> 33) % n
    }

    /// Random soups: closed and open grids (consistent), pieces touching at
    /// a vertex, unused vertices, and in every other trial random faces
    /// (repeated and reversed edges, loops), as triangles or as quads.
    fn soup(seed: &mut u64, trial: u32) -> (usize, Vec<u32>, Vec<u32>) {
        let n = 10 + pick(seed, 200) as usize;
        let quads = trial.is_multiple_of(3);
        let k = if quads { 4 } else { 3 };
        let mut idx = Vec::new();
        // Strips of faces over random rows of vertices, each consistent.
        for _ in 0..1 + pick(seed, 4) {
            let start = pick(seed, n as u64 - 8) as u32;
            let len = 2 + pick(seed, 5) as u32;
            for i in 0..len {
                let (a, b) = (start + i, start + i + 1);
                let (c, d) = ((a + 3) % n as u32, (b + 3) % n as u32);
                if quads {
                    idx.extend([a, b, d, c]);
                } else {
                    idx.extend([a, b, d, a, d, c]);
                }
            }
        }
        if trial % 2 == 1 {
            for _ in 0..pick(seed, 12) {
                for _ in 0..k {
                    idx.push(pick(seed, n as u64) as u32);
                }
            }
        }
        let offsets: Vec<u32> = (0..=idx.len() as u32 / k).map(|f| f * k).collect();
        (n, idx, offsets)
    }

    #[test]
    fn the_serial_edge_pass_and_the_search_agree_with_the_per_vertex_ones() {
        let mut seed = 7u64;
        let (mut repeated, mut split) = (0, 0);
        for trial in 0..3000 {
            let (n, idx, offsets) = soup(&mut seed, trial);
            let faces = if trial.is_multiple_of(3) {
                FaceList::polygons(&offsets, &idx)
            } else {
                FaceList::triangles(&idx)
            };
            let out = out_edges(n, faces);
            if !trial.is_multiple_of(3) {
                let serial = out_edges_serial(n, &idx);
                let values = |o: &OutEdges| -> Vec<u64> {
                    o.corners.iter().map(|c| c.load(Relaxed)).collect()
                };
                assert_eq!(serial.offsets, out.offsets, "trial {trial}");
                assert_eq!(values(&serial), values(&out), "trial {trial}");
            }
            let expected: Option<Vec<i32>> = (0..n)
                .map(|a| out_counts(&out, a).map(|c| c.up + c.down - 2 * c.reversed))
                .collect();
            repeated += usize::from(expected.is_none());
            assert_eq!(open_counts_serial(&out), expected, "trial {trial}");
            let (a, b) = (pieces(n, faces), pieces_from_out(&out));
            split += usize::from(a.count > 1);
            assert_eq!((a.count, &a.of), (b.count, &b.of), "trial {trial}");
        }
        // Both outcomes were seen many times.
        assert!(repeated > 300 && repeated < 2700, "{repeated}");
        assert!(split > 300, "{split}");
    }
}
