//! Vertex normals with a crease angle: sharp edges stay sharp.
//!
//! Around each vertex, two faces that share an edge through it are joined when
//! their normals differ by at most the crease angle. Each group of joined faces
//! (a "fan") gets its own copy of the vertex and its own weighted normal, so a
//! cube at 30 degrees keeps its six flat faces while a finely tessellated sphere
//! stays smooth. 0 degrees splits every edge that is not flat (flat shading);
//! 180 degrees joins every pair of faces that share an edge (fully smooth).
//! This is the lecture's "exclude averaging normals that meet at a sharp edge".
//!
//! Most vertices are never split, so they are found first and cheaply: a
//! vertex whose faces all lie within half the angle of its summed normal has
//! faces that are pairwise within the angle, and keeps one normal. Only the
//! other vertices (the candidates) are grouped face by face. A closed fan (the
//! usual manifold vertex) is split at the edges that break it; any other
//! vertex is grouped by union-find over its faces' shared edges. One
//! consequence: a non-manifold vertex (two fans touching at a point) whose
//! faces are all close to its normal keeps one normal, where the grouping by
//! shared edges would give each fan its own.

use std::sync::atomic::{AtomicU8, AtomicU32, AtomicU64, AtomicUsize, Ordering};

use glam::Vec3;
use rayon::prelude::*;

use crate::faces::FaceList;
use crate::normals::{
    FALLBACK_NORMAL, NormalWeighting, corner_weight, face_normal, face_normals, summed_normals,
    triangle_normal,
};

/// The result of splitting vertices along creases.
///
/// Input vertices keep their ids (each keeps the normal of its first group of
/// faces, in corner order); a vertex split into `g` groups gets `g - 1` new
/// vertices, numbered from the input's vertex count on, in vertex order. Only
/// the corners of those other groups change: they are listed, so a caller can
/// patch its own index buffer in place instead of copying it.
#[derive(Debug, Clone, PartialEq)]
pub struct Creased {
    /// One unit normal per vertex of the split mesh: the input vertices, then the new ones.
    pub normals: Vec<Vec3>,
    /// For each new vertex (in id order, from the input's vertex count on): the input vertex it copies.
    pub new_vertex_sources: Vec<u32>,
    /// (corner, new vertex) for every corner that moved to a new vertex, by corner.
    pub moved_corners: Vec<(u32, u32)>,
    /// Vertices with no face of non-zero area: they got [`FALLBACK_NORMAL`].
    pub fallbacks: usize,
}

impl Creased {
    /// Number of input vertices.
    #[must_use]
    pub fn input_vertices(&self) -> usize {
        self.normals.len() - self.new_vertex_sources.len()
    }

    /// Rewrites the input's index buffer into the split mesh's.
    pub fn apply(&self, indices: &mut [u32]) {
        for &(corner, v) in &self.moved_corners {
            indices[corner as usize] = v;
        }
    }

    /// The split mesh's index buffer, from the input's.
    #[must_use]
    pub fn indices(&self, input: &[u32]) -> Vec<u32> {
        let mut out = input.to_vec();
        self.apply(&mut out);
        out
    }

    /// For every vertex of the split mesh, the input vertex it copies.
    #[must_use]
    pub fn source_vertex(&self) -> Vec<u32> {
        let n = self.input_vertices() as u32;
        (0..n)
            .chain(self.new_vertex_sources.iter().copied())
            .collect()
    }
}

/// Candidate vertex → incident corners (corner `c` is entry `c` of the index
/// buffer), in CSR form over the candidates; each slot an atomic `S`.
pub(crate) struct Adjacency<S = AtomicU32> {
    pub(crate) offsets: Vec<u32>,
    /// Filled by relaxed stores in parallel; read with relaxed loads.
    pub(crate) corners: Vec<S>,
}

impl<S> Adjacency<S> {
    /// Candidate `k`'s entries.
    #[inline]
    pub(crate) fn of(&self, k: usize) -> &[S] {
        &self.corners[self.offsets[k] as usize..self.offsets[k + 1] as usize]
    }
}

/// An adjacency slot: an atomic that threads fill side by side, each slot
/// by exactly one of them.
pub(crate) trait Slot: bytemuck::Zeroable + Send + Sync {
    type Value: Copy + Send + Sync;
    fn put(&self, v: Self::Value);
}

impl Slot for AtomicU32 {
    type Value = u32;
    #[inline]
    fn put(&self, v: u32) {
        self.store(v, Ordering::Relaxed);
    }
}

impl Slot for AtomicU64 {
    type Value = u64;
    #[inline]
    fn put(&self, v: u64) {
        self.store(v, Ordering::Relaxed);
    }
}

/// A zeroed vector of atomics.
fn atomic_zeros<S: Slot>(n: usize) -> Vec<S> {
    // Zeroed by the allocator (fresh pages come zeroed from the system, so
    // nothing is written until the fill touches them).
    bytemuck::zeroed_vec(n)
}

/// Marks a vertex that is not a candidate, in the candidate numbers.
const NOT_CANDIDATE: u32 = u32::MAX;

/// Builds the candidate → corner map: a parallel counting sort. `key(v)` is the
/// candidate number of vertex `v` (or [`NOT_CANDIDATE`]), and `m` the number of
/// candidates (every vertex is its own candidate for the whole vertex → corner map). Each thread counts the corners of its own range of the index
/// buffer, the counts give every (candidate, thread) pair its slots, and each
/// thread writes its corners there, so the corners of each candidate stay in
/// index-buffer order (deterministic). Each slot holds `value(corner)` (the
/// corner itself for the crease; [`closure`](crate::closure) stores the
/// vertices the corner's edges run to and come from).
pub(crate) fn adjacency<S: Slot>(
    indices: &[u32],
    key: impl Fn(u32) -> u32 + Sync,
    m: usize,
    value: impl Fn(usize) -> S::Value + Sync,
) -> Adjacency<S> {
    let parts = rayon::current_num_threads()
        .clamp(1, 16)
        .min(indices.len().div_ceil(1 << 16).max(1));
    let per = indices.len().div_ceil(parts).max(1);
    let ranges: Vec<(usize, usize)> = (0..parts)
        .map(|k| {
            (
                (k * per).min(indices.len()),
                ((k + 1) * per).min(indices.len()),
            )
        })
        .collect();
    // Each part's counts, candidate k at entry k + 1 (entry 0 stays 0): the
    // scan turns them into the part's first slot for each candidate, the
    // fill moves those on past its corners, and then the last part's are
    // the offsets (k + 1: where candidate k's corners end), with no array
    // of their own.
    let mut counts: Vec<Vec<u32>> = ranges
        .par_iter()
        .map(|&(a, b)| {
            let mut c = vec![0u32; m + 1];
            for &v in &indices[a..b] {
                let k = key(v);
                if k != NOT_CANDIDATE {
                    c[k as usize + 1] += 1;
                }
            }
            c
        })
        .collect();
    // A scan in parallel: block totals first, then each block on its own.
    const BLOCK: usize = 1 << 14;
    let blocks = m.div_ceil(BLOCK);
    let block_totals: Vec<u32> = (0..blocks)
        .into_par_iter()
        .map(|b| {
            let r = 1 + b * BLOCK..1 + ((b + 1) * BLOCK).min(m);
            counts
                .iter()
                .map(|c| c[r.clone()].iter().sum::<u32>())
                .sum()
        })
        .collect();
    let mut block_starts = Vec::with_capacity(blocks);
    let mut total = 0u32;
    for &t in &block_totals {
        block_starts.push(total);
        total += t;
    }
    // Each block's slice of every part's counts.
    let mut per_block: Vec<Vec<&mut [u32]>> = (0..blocks).map(|_| Vec::new()).collect();
    for c in counts.iter_mut() {
        for (b, chunk) in c[1..].chunks_mut(BLOCK).enumerate() {
            per_block[b].push(chunk);
        }
    }
    per_block
        .into_par_iter()
        .zip(block_starts.into_par_iter())
        .for_each(|(mut parts_here, mut acc)| {
            for i in 0..parts_here.first().map_or(0, |c| c.len()) {
                for c in parts_here.iter_mut() {
                    let here = c[i];
                    c[i] = acc;
                    acc += here;
                }
            }
        });
    let corners: Vec<S> = atomic_zeros(total as usize);
    // Every slot is written by exactly one part, so the relaxed stores never race.
    counts
        .par_iter_mut()
        .zip(ranges.par_iter())
        .for_each(|(next, &(a, b))| {
            for (c, &v) in indices[a..b].iter().enumerate() {
                let k = key(v);
                if k == NOT_CANDIDATE {
                    continue;
                }
                let slot = &mut next[k as usize + 1];
                corners[*slot as usize].put(value(a + c));
                *slot += 1;
            }
        });
    let offsets = counts.pop().unwrap_or_else(|| vec![0; m + 1]);
    Adjacency { offsets, corners }
}

/// Cuts `slice` into consecutive pieces of the given lengths (which must not
/// add up to more than its length), so that threads can fill them side by side.
pub(crate) fn split_lengths<T>(
    mut slice: &mut [T],
    lengths: impl IntoIterator<Item = usize>,
) -> Vec<&mut [T]> {
    let mut pieces = Vec::new();
    for len in lengths {
        let (piece, rest) = std::mem::take(&mut slice).split_at_mut(len);
        pieces.push(piece);
        slice = rest;
    }
    pieces
}

/// Expands CSR offsets into run labels: entry `offsets[i]..offsets[i+1]` of the
/// result is `i`. Filled in parallel over disjoint windows.
fn expand_runs(offsets: &[u32]) -> Vec<u32> {
    const RUNS: usize = 1 << 12;
    let runs = offsets.len().saturating_sub(1);
    let mut out = vec![0u32; offsets.last().copied().unwrap_or(0) as usize];
    let starts: Vec<usize> = (0..runs).step_by(RUNS).collect();
    let end = |r0: usize| (r0 + RUNS).min(runs);
    let windows = split_lengths(
        &mut out,
        starts
            .iter()
            .map(|&r0| (offsets[end(r0)] - offsets[r0]) as usize),
    );
    starts.par_iter().zip(windows).for_each(|(&r0, w)| {
        let r1 = end(r0);
        let base = offsets[r0] as usize;
        for r in r0..r1 {
            w[offsets[r] as usize - base..offsets[r + 1] as usize - base].fill(r as u32);
        }
    });
    out
}

/// The face of every corner (for polygons; triangles use `c / 3`).
pub(crate) fn corner_faces(faces: FaceList<'_>) -> Option<Vec<u32>> {
    faces.offsets().map(expand_runs)
}

/// The two neighbours of corner `c` (its face's previous and next vertex).
#[inline]
pub(crate) fn neighbours(faces: FaceList<'_>, face: usize, c: usize) -> (u32, u32) {
    let r = faces.range(face);
    let idx = faces.indices();
    let k = c - r.start;
    let m = r.len();
    // No division: this runs once per corner in every edge pass.
    let prev = if k == 0 { m - 1 } else { k - 1 };
    let next = if k + 1 == m { 0 } else { k + 1 };
    (idx[r.start + prev], idx[r.start + next])
}

/// Whether a face normal of squared length `lf` counts as one of a face with
/// area in the crease decisions (a normal whose square is not a normal `f32`
/// does not).
#[inline]
fn has_area(lf: f32) -> bool {
    (f32::MIN_POSITIVE..=f32::MAX).contains(&lf)
}

/// Relative margin of the fast tests below: far above their rounding (a few
/// units in the last place), so that a fast answer is always the exact one.
const MARGIN: f32 = 1e-5;

/// Products this small or big are left to the exact tests (no underflow or
/// overflow can spoil the margin).
const FAST_RANGE: std::ops::RangeInclusive<f32> = 1e-30..=1e30;

/// How close unnormalised face normal `nf` (squared length `lf`, with
/// [`has_area`]) lies to the unit vector `s`: the squared cosine of the angle
/// between them when that is under 90 degrees, else -1 (and -1 for a zero
/// `s`). The face lies within the angle whose cosine is `cos >= 0` of `s`
/// exactly when this is at least `cos * cos`. [`crease_normals`] (through
/// [`within`]) and [`CreaseSetup`] both decide with it, so they pick the same
/// vertices.
#[inline]
fn closeness(nf: Vec3, lf: f32, s: Vec3) -> f32 {
    let d = nf.dot(s);
    if d > 0.0 { (d / lf) * d } else { -1.0 }
}

/// `closeness(nf, lf, s) >= close`, without a division unless the two are
/// within rounding of each other.
#[inline]
fn within(nf: Vec3, lf: f32, s: Vec3, close: f32) -> bool {
    let d = nf.dot(s);
    if d <= 0.0 {
        return -1.0 >= close;
    }
    let (p, r) = (d * d, close * lf);
    if FAST_RANGE.contains(&p) && FAST_RANGE.contains(&r) {
        if p > r * (1.0 + MARGIN) {
            return true;
        }
        if p < r * (1.0 - MARGIN) {
            return false;
        }
    }
    closeness(nf, lf, s) >= close
}

/// The vertices that might be split: those with a face (of non-zero area) more
/// than half the crease angle away from the vertex's summed normal. Every other
/// vertex keeps one normal, because its faces are pairwise within the whole
/// angle (angles on the sphere obey the triangle inequality). Returns them
/// sorted, and every vertex's number in that list ([`NOT_CANDIDATE`] if none).
fn candidates(
    positions: &[Vec3],
    faces: FaceList<'_>,
    sums: &[Vec3],
    cos_half: f32,
) -> (Vec<u32>, Vec<u32>) {
    let close = cos_half * cos_half;
    let flags: Vec<AtomicU8> = bytemuck::zeroed_vec(sums.len());
    const FACES: usize = 1 << 14;
    let mark = |f: usize| {
        let face = faces.face(f);
        let nf = face_normal(positions, face);
        let lf = nf.length_squared();
        if !has_area(lf) {
            return;
        }
        for &v in face {
            let flag = &flags[v as usize];
            if flag.load(Ordering::Relaxed) == 0 && !within(nf, lf, sums[v as usize], close) {
                flag.store(1, Ordering::Relaxed);
            }
        }
    };
    match faces.offsets() {
        None => faces.indices().par_chunks(3 * FACES).for_each(|chunk| {
            for t in chunk.chunks_exact(3) {
                let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
                let nf = triangle_normal(positions[a], positions[b], positions[c]);
                let lf = nf.length_squared();
                if !has_area(lf) {
                    continue;
                }
                for v in [a, b, c] {
                    // A vertex already marked needs no test.
                    if flags[v].load(Ordering::Relaxed) == 0 && !within(nf, lf, sums[v], close) {
                        flags[v].store(1, Ordering::Relaxed);
                    }
                }
            }
        }),
        Some(_) => (0..faces.len())
            .into_par_iter()
            .with_min_len(FACES)
            .for_each(mark),
    }
    // Number the flagged vertices in order, in parallel: per block a count, then
    // each block writes its own ids and its own part of the list.
    const VERTS: usize = 1 << 16;
    let counts: Vec<usize> = flags
        .par_chunks(VERTS)
        .map(|b| b.iter().filter(|f| f.load(Ordering::Relaxed) != 0).count())
        .collect();
    let mut cands = vec![0u32; counts.iter().sum()];
    // Each block's first candidate number.
    let firsts: Vec<usize> = counts
        .iter()
        .scan(0, |acc, &c| {
            let first = *acc;
            *acc += c;
            Some(first)
        })
        .collect();
    let pieces = split_lengths(&mut cands, counts.iter().copied());
    let mut ids = vec![0u32; sums.len()];
    ids.par_chunks_mut(VERTS)
        .zip(flags.par_chunks(VERTS))
        .zip(firsts.into_par_iter().zip(pieces))
        .enumerate()
        .for_each(|(b, ((ids, flags), (first, list)))| {
            let mut k = 0;
            for (i, (id, f)) in ids.iter_mut().zip(flags).enumerate() {
                *id = if f.load(Ordering::Relaxed) != 0 {
                    list[k] = (b * VERTS + i) as u32;
                    k += 1;
                    (first + k - 1) as u32
                } else {
                    NOT_CANDIDATE
                };
            }
        });
    (cands, ids)
}

/// The candidates' corners ([`adjacency`] with `cand_id` as the key and the
/// corner as the value). When the candidates are few (a smooth scan's
/// handful), one pass over the corners gathers theirs, in corner order, and
/// a counting sort of that short list makes the map: the parallel sort
/// reads every corner's key twice, to count and to fill.
fn candidate_corners(indices: &[u32], cand_id: &[u32], m: usize) -> Adjacency {
    if m.saturating_mul(FEW_CANDIDATES) >= cand_id.len() {
        return adjacency::<AtomicU32>(indices, |v| cand_id[v as usize], m, |c| c as u32);
    }
    let found: Vec<(u32, u32)> = indices
        .iter()
        .enumerate()
        .filter_map(|(c, &v)| {
            let k = cand_id[v as usize];
            (k != NOT_CANDIDATE).then_some((k, c as u32))
        })
        .collect();
    let mut at = Cursors::new(m, found.iter().map(|&(k, _)| k));
    let corners: Vec<AtomicU32> = atomic_zeros(found.len());
    for &(k, c) in &found {
        corners[at.next(k)].put(c);
    }
    Adjacency {
        offsets: at.offsets(),
        corners,
    }
}

/// A counting sort's cursors on one core, for keys `0..m`: made from every
/// key in the order the entries will be put, then [`Cursors::next`] gives
/// a key's next slot, and once every entry is put [`Cursors::offsets`] are
/// the map's offsets (key k's entries at `offsets[k]..offsets[k + 1]`).
pub(crate) struct Cursors(Vec<u32>);

impl Cursors {
    #[inline]
    pub(crate) fn new(m: usize, keys: impl IntoIterator<Item = u32>) -> Cursors {
        // Key k's count at k + 2; the running sum then leaves k's first slot
        // at k + 1, which `next` moves on past its entries to k's end: k +
        // 1's start, so the entries end as the offsets.
        let mut at = vec![0u32; m + 2];
        for k in keys {
            at[k as usize + 2] += 1;
        }
        for i in 1..at.len() {
            at[i] += at[i - 1];
        }
        Cursors(at)
    }

    /// Key `k`'s next slot.
    #[inline(always)]
    pub(crate) fn next(&mut self, k: u32) -> usize {
        let slot = &mut self.0[k as usize + 1];
        let here = *slot;
        *slot = here + 1;
        here as usize
    }

    /// The offsets, every entry put.
    pub(crate) fn offsets(mut self) -> Vec<u32> {
        self.0.pop();
        self.0
    }
}

/// [`candidate_corners`] gathers the corners in one pass below one
/// candidate in this many vertices.
const FEW_CANDIDATES: usize = 16;

/// The cosines of the crease angle and of its half, for an angle in degrees.
/// Faces of one plane stay joined even at 0 degrees.
fn crease_cosines(crease_degrees: f32) -> (f32, f32) {
    let cos_crease = crease_degrees
        .clamp(0.0, 180.0)
        .to_radians()
        .cos()
        .min(1.0 - 1e-6);
    (cos_crease, (cos_crease.acos() * 0.5).cos())
}

/// Every vertex's weighted sum of face normals, as a direction (zero where the
/// sum has none), in a vector with room for half as many vertices again.
fn unit_sums(positions: &[Vec3], faces: FaceList<'_>, weighting: NormalWeighting) -> Vec<Vec3> {
    let n = positions.len();
    // Room for the split vertices' normals after the sums (untouched memory
    // costs nothing): half as many again is plenty on real meshes; a mesh that
    // needs more moves them once.
    let mut sums = summed_normals(positions, faces, weighting, n + n / 2);
    // The sums' directions, once: they are every unsplit vertex's normal, and
    // the candidate test needs no lengths then. A sum without a direction stays
    // zero (its vertex gets the fallback normal unless it is split).
    sums.par_chunks_mut(1 << 15).for_each(|chunk| {
        for s in chunk {
            *s = s.try_normalize().unwrap_or(Vec3::ZERO);
        }
    });
    sums
}

/// Nothing splits: the smooth normals, on the same vertices.
fn unsplit(sums: Vec<Vec3>) -> Creased {
    let fallbacks = AtomicUsize::new(0);
    let normals = sums
        .into_par_iter()
        .map(|s| {
            if s == Vec3::ZERO {
                fallbacks.fetch_add(1, Ordering::Relaxed);
                FALLBACK_NORMAL
            } else {
                s
            }
        })
        .collect();
    Creased {
        normals,
        new_vertex_sources: Vec::new(),
        moved_corners: Vec::new(),
        fallbacks: fallbacks.into_inner(),
    }
}

/// Vertex normals with vertices split where faces meet at more than `crease_degrees`.
///
/// First every vertex gets its weighted sum of face normals, as in
/// [`vertex_normals`](crate::vertex_normals). A vertex whose faces all lie within
/// half the angle of that sum is never split (its faces are pairwise within the
/// angle) and takes the sum's direction; on a smooth scan that is nearly every
/// vertex. Only the others are grouped face by face, over the edges they share.
///
/// For many angles on one mesh (a slider), [`CreaseSetup`] does the part that
/// does not depend on the angle once; its results are the same as this one's.
#[must_use]
pub fn crease_normals(
    positions: &[Vec3],
    faces: FaceList<'_>,
    weighting: NormalWeighting,
    crease_degrees: f32,
) -> Creased {
    crate::steps::finish(crease_normals_stepped(
        positions,
        faces,
        weighting,
        crease_degrees,
        &crate::steps::Pause::never(),
    ))
}

/// [`crease_normals`] in steps that stop at `pause`'s points (between its
/// passes); the same normals.
pub async fn crease_normals_stepped(
    positions: &[Vec3],
    faces: FaceList<'_>,
    weighting: NormalWeighting,
    crease_degrees: f32,
    pause: &crate::steps::Pause,
) -> Creased {
    let (_, cos_half) = crease_cosines(crease_degrees);
    let sums = unit_sums(positions, faces, weighting);
    pause.point().await;
    let (cands, cand_id) = candidates(positions, faces, &sums, cos_half);
    if cands.is_empty() {
        return unsplit(sums);
    }
    pause.point().await;
    // Polygon normals are computed once; triangle normals on the fly.
    let fnormals = faces
        .offsets()
        .is_some()
        .then(|| face_normals(positions, faces));
    let adj = candidate_corners(faces.indices(), &cand_id, cands.len());
    pause.point().await;
    let cface = corner_faces(faces);
    pause.point().await;
    let fans = Fans {
        adj: &adj,
        fnormals: fnormals.as_deref(),
        cface: cface.as_deref(),
        closed: None,
    };
    group(
        positions,
        faces,
        weighting,
        crease_degrees,
        sums,
        &cands,
        |v| cand_id[v] != NOT_CANDIDATE,
        |cand, _| cand,
        fans,
        pause,
    )
    .await
}

/// What the grouping reads besides the mesh, none of it depending on the angle.
#[derive(Clone, Copy)]
struct Fans<'a> {
    /// The corners around each vertex that may be grouped.
    adj: &'a Adjacency,
    /// Polygons' face normals (triangles' are computed on the fly).
    fnormals: Option<&'a [Vec3]>,
    /// Polygons' face of each corner.
    cface: Option<&'a [u32]>,
    /// Closed fans' order and joints, aligned with `adj` (by vertex).
    closed: Option<&'a ClosedFans>,
}

impl Fans<'_> {
    /// Face `f`'s unnormalised normal: kept for polygons, computed for triangles.
    #[inline]
    fn face_normal(&self, positions: &[Vec3], idx: &[u32], f: usize) -> Vec3 {
        match self.fnormals {
            Some(ns) => ns[f],
            None => triangle_normal(
                positions[idx[3 * f] as usize],
                positions[idx[3 * f + 1] as usize],
                positions[idx[3 * f + 2] as usize],
            ),
        }
    }

    /// The face of corner `c`.
    #[inline]
    fn face_of(&self, c: usize) -> usize {
        self.cface.map_or(c / 3, |f| f[c] as usize)
    }
}

/// Per corner of a vertex: its face, the face's previous and next vertex, the
/// face normal and its squared length.
type Around = (usize, u32, u32, Vec3, f32);

/// Fills `around` for the corners `cs` of one vertex.
fn gather_around(
    faces: FaceList<'_>,
    cs: &[u32],
    fnormal: &impl Fn(usize) -> Vec3,
    face_of: &impl Fn(usize) -> usize,
    around: &mut Vec<Around>,
) {
    let idx = faces.indices();
    around.clear();
    if faces.offsets().is_none() {
        // (previous, next) corner of corner k in a triangle.
        const PN: [(usize, usize); 3] = [(2, 1), (0, 2), (1, 0)];
        around.extend(cs.iter().map(|&c| {
            let (f, k) = (c as usize / 3, c as usize % 3);
            let (pk, nk) = PN[k];
            let fnorm = fnormal(f);
            (
                f,
                idx[3 * f + pk],
                idx[3 * f + nk],
                fnorm,
                fnorm.length_squared(),
            )
        }));
    } else {
        around.extend(cs.iter().map(|&c| {
            let f = face_of(c as usize);
            let (a, b) = neighbours(faces, f, c as usize);
            let fnorm = fnormal(f);
            (f, a, b, fnorm, fnorm.length_squared())
        }));
    }
}

/// How well two faces (unnormalised normals and their squared lengths) are
/// joined, without square roots: the squared cosine of the angle between them,
/// negated when the angle is over 90 degrees; +inf when either has no area (a
/// face without area joins anything). They are joined at a crease whose
/// cosine is `c` exactly when this is at least [`joint_bound`]`(c)`.
/// [`crease_normals`] (through [`joined_at`]) and [`CreaseSetup`] both decide
/// with it.
#[inline]
fn joint(ni: Vec3, li: f32, nj: Vec3, lj: f32) -> f32 {
    if !has_area(li) || !has_area(lj) {
        return f32::INFINITY;
    }
    let d = ni.dot(nj);
    // One length at a time, so that big coordinates do not overflow.
    let q = (d / li) * (d / lj);
    if d >= 0.0 { q } else { -q }
}

/// The least [`joint`] of two faces joined at a crease of cosine `c`: the
/// squared cosine with the cosine's sign.
#[inline]
fn joint_bound(c: f32) -> f32 {
    c * c.abs()
}

/// Whether a stored [`joint`] breaks at `bound`: not `joint >= bound` (so
/// that a NaN breaks, as in [`joined_at`]).
#[inline]
fn is_break(joint: f32, bound: f32) -> bool {
    !matches!(
        joint.partial_cmp(&bound),
        Some(std::cmp::Ordering::Greater | std::cmp::Ordering::Equal)
    )
}

/// `joint(ni, li, nj, lj) >= bound` (`bound` = [`joint_bound`]`(c)`), without
/// a division unless the two are within rounding of each other.
#[inline]
fn joined_at(ni: Vec3, li: f32, nj: Vec3, lj: f32, c: f32, bound: f32) -> bool {
    if !has_area(li) || !has_area(lj) {
        return true;
    }
    let d = ni.dot(nj);
    if d > 0.0 && c > 0.0 {
        let (p, r) = (d * d, (c * c) * (li * lj));
        if FAST_RANGE.contains(&p) && FAST_RANGE.contains(&r) {
            if p > r * (1.0 + MARGIN) {
                return true;
            }
            if p < r * (1.0 - MARGIN) {
                return false;
            }
        }
    }
    joint(ni, li, nj, lj) >= bound
}

/// For a [`CreaseSetup`]: which vertices' faces form one closed fan (see
/// [`closed_fan`]; fans of more than 255 faces are left to the general path),
/// and for each of their corners, aligned with the vertex → corner map, the
/// following face's place among the vertex's corners and the [`joint`] with it.
struct ClosedFans {
    closed: Vec<bool>,
    next: Vec<u8>,
    link: Vec<f32>,
}

/// Groups the faces around each candidate (`cands`, sorted; `is_cand(v)` says
/// whether `v` is one, and `slot(k, v)` is candidate `k` = vertex `v`'s entry
/// in `fans.adj`) and splits the candidates with more than one group. `sums`
/// are [`unit_sums`]; they become the unsplit vertices' normals in place.
#[allow(clippy::too_many_arguments)]
async fn group(
    positions: &[Vec3],
    faces: FaceList<'_>,
    weighting: NormalWeighting,
    crease_degrees: f32,
    mut sums: Vec<Vec3>,
    cands: &[u32],
    is_cand: impl Fn(usize) -> bool + Sync,
    slot_of: impl Fn(usize, u32) -> usize + Sync,
    fans: Fans<'_>,
    pause: &crate::steps::Pause,
) -> Creased {
    let n = positions.len();
    let idx = faces.indices();
    let (cos_crease, _) = crease_cosines(crease_degrees);
    // Whether two faces (normals and squared lengths) are joined (see `joint`).
    let bound = joint_bound(cos_crease);
    let joined =
        move |ni: Vec3, li: f32, nj: Vec3, lj: f32| joined_at(ni, li, nj, lj, cos_crease, bound);
    let fnormal = |f: usize| fans.face_normal(positions, idx, f);
    let adj = fans.adj;
    let face_of = |c: usize| fans.face_of(c);

    // The candidates are sorted, so each chunk of them owns a contiguous range of
    // vertices: chunk k owns cands[k * CHUNK] up to the next chunk's first
    // candidate (the first chunk from vertex 0, the last to the end). Each chunk
    // turns the sums of its range into normals in place (the non-candidates by
    // normalising, the candidates from their first group) and returns the normals
    // of its candidates' other groups, numbered locally, with the corners that move.
    const CHUNK: usize = 1 << 13;
    let chunks = cands.len().div_ceil(CHUNK);
    // Chunk k's vertices start here (chunk 0 at vertex 0).
    let starts: Vec<usize> = (0..chunks)
        .map(|k| if k == 0 { 0 } else { cands[k * CHUNK] as usize })
        .collect();
    let ends = starts.iter().skip(1).copied().chain([n]);
    let outs = split_lengths(&mut sums, starts.iter().zip(ends).map(|(&a, b)| b - a));
    // In steps, a few chunks at a time (the same groups, in the same order).
    let mut todo: Vec<(usize, (usize, &mut [Vec3]))> =
        starts.into_iter().zip(outs).enumerate().collect();
    let per_step = (pause.chunk() / CHUNK).max(1);
    let mut per_chunk: Vec<ChunkGroups> = Vec::with_capacity(chunks);
    while !todo.is_empty() {
        let rest = todo.split_off(per_step.min(todo.len()));
        per_chunk.par_extend(todo.into_par_iter().map(|(k, (start, out))| {
            let (mut fallbacks, mut fallbacks_here) = (0, 0);
            let mut unit = |s: Vec3| {
                s.try_normalize().unwrap_or_else(|| {
                    fallbacks += 1;
                    FALLBACK_NORMAL
                })
            };
            // A direction found above, or the fallback.
            let mut direction = |s: &mut Vec3| {
                if *s == Vec3::ZERO {
                    fallbacks_here += 1;
                    *s = FALLBACK_NORMAL;
                }
            };
            for (i, s) in out.iter_mut().enumerate() {
                if !is_cand(start + i) {
                    direction(s);
                }
            }
            let (lo, hi) = (k * CHUNK, ((k + 1) * CHUNK).min(cands.len()));
            let mut extra = ChunkGroups::default();
            let mut parent: Vec<usize> = Vec::new();
            // Per corner of the vertex: face, previous and next vertex, face normal
            // and its squared length.
            let mut around: Vec<Around> = Vec::new();
            let mut group_sums: Vec<Vec3> = Vec::new();
            let mut label: Vec<u32> = Vec::new();
            let mut next: Vec<usize> = Vec::new();
            let mut broken: Vec<bool> = Vec::new();
            let mut corners_here: Vec<u32> = Vec::new();
            for (cand, &v) in (lo..hi).zip(&cands[lo..hi]) {
                let a = slot_of(cand, v);
                let slots = adj.of(a);
                corners_here.clear();
                corners_here.extend(slots.iter().map(|c| c.load(Ordering::Relaxed)));
                let cs = &corners_here[..];
                let slot = v as usize - start;
                let fan = match fans.closed {
                    Some(cf) if cf.closed[v as usize] => {
                        // The fan's order and joints were found once: count the
                        // breaks, and gather the faces only when it splits.
                        let r = adj.offsets[a] as usize..adj.offsets[a + 1] as usize;
                        let links = &cf.link[r.clone()];
                        let breaks = links.iter().filter(|&&l| is_break(l, bound)).count();
                        if breaks <= 1 {
                            direction(&mut out[slot]);
                            continue;
                        }
                        gather_around(faces, cs, &fnormal, &face_of, &mut around);
                        next.clear();
                        next.extend(cf.next[r].iter().map(|&j| usize::from(j)));
                        broken.clear();
                        broken.extend(links.iter().map(|&l| is_break(l, bound)));
                        Some(breaks)
                    }
                    _ => {
                        gather_around(faces, cs, &fnormal, &face_of, &mut around);
                        closed_fan(&around, joined, &mut next, &mut broken)
                    }
                };
                if matches!(fan, Some(0 | 1)) {
                    // A closed fan broken at most once is one group: the vertex is
                    // not split, and its normal is its whole sum, as for the
                    // vertices that are not candidates.
                    direction(&mut out[slot]);
                    continue;
                }
                let corner_sum = |i: usize, c: u32| -> Vec3 {
                    let (f, fnorm) = (around[i].0, around[i].3);
                    match weighting {
                        NormalWeighting::Area => fnorm,
                        NormalWeighting::Uniform => fnorm.normalize_or_zero(),
                        _ => {
                            let k = c as usize - faces.range(f).start;
                            corner_weight(weighting, positions, faces.face(f), fnorm, k)
                        }
                    }
                };
                parent.clear();
                parent.extend(0..cs.len());
                if fan.is_some() {
                    // A closed fan's only shared edges are between faces that follow
                    // each other: its groups are the runs between the breaks.
                    for (i, (&j, &b)) in next.iter().zip(&broken).enumerate() {
                        if !b {
                            union(&mut parent, i, j);
                        }
                    }
                } else {
                    for (i, &(_, ai, bi, ni, li)) in around.iter().enumerate() {
                        for (j, &(_, aj, bj, nj, lj)) in around.iter().enumerate().skip(i + 1) {
                            // An edge v-w is shared when w is a neighbour of v in both faces.
                            let shared = ai == aj || ai == bj || bi == aj || bi == bj;
                            if !shared {
                                continue;
                            }
                            if joined(ni, li, nj, lj) {
                                union(&mut parent, i, j);
                            }
                        }
                    }
                }
                // Label the groups 0, 1, ... in corner order and sum their normals.
                // Group 0 keeps the vertex; group g > 0 becomes the chunk's extra
                // vertex `first_extra + g - 1`.
                let first_extra = extra.normals.len() as u32;
                label.clear();
                label.resize(cs.len(), u32::MAX);
                group_sums.clear();
                for (i, &c) in cs.iter().enumerate() {
                    let r = find(&mut parent, i);
                    if label[r] == u32::MAX {
                        label[r] = group_sums.len() as u32;
                        group_sums.push(Vec3::ZERO);
                    }
                    let g = label[r];
                    group_sums[g as usize] += corner_sum(i, c);
                    if g != 0 {
                        extra.moves.push((c, first_extra + g - 1));
                    }
                }
                // A candidate always has faces; an empty one keeps the fallback.
                out[slot] = unit(group_sums.first().copied().unwrap_or(Vec3::ZERO));
                for &s in group_sums.iter().skip(1) {
                    let u = unit(s);
                    extra.normals.push(u);
                    extra.sources.push(v);
                }
            }
            extra.fallbacks = fallbacks + fallbacks_here;
            extra
        }));
        todo = rest;
        pause.point().await;
    }
    // Numbering: every input vertex keeps its id for its first group; the other
    // groups of split vertices become new vertices n, n+1, ... in vertex order,
    // which is chunk order.
    let mut chunk_first = Vec::with_capacity(per_chunk.len());
    let mut total = n;
    for c in &per_chunk {
        chunk_first.push(total as u32);
        total += c.normals.len();
    }
    let fallbacks = per_chunk.iter().map(|c| c.fallbacks).sum();
    let mut normals = if sums.capacity() >= total {
        sums
    } else {
        // A fresh buffer filled in parallel: growing `sums` would copy it on one
        // thread (and split its huge pages).
        let mut grown = Vec::with_capacity(total);
        grown.par_extend(sums.par_iter().copied());
        grown
    };
    // The chunks' lists one after another, written side by side (at small
    // angles most corners move, and these lists are the output's bulk).
    let chunk_normals: Vec<&[Vec3]> = per_chunk.iter().map(|c| c.normals.as_slice()).collect();
    concat_into(&mut normals, &chunk_normals, |_, v| v);
    let chunk_sources: Vec<&[u32]> = per_chunk.iter().map(|c| c.sources.as_slice()).collect();
    let mut new_vertex_sources = Vec::new();
    concat_into(&mut new_vertex_sources, &chunk_sources, |_, v| v);
    // Corners in a split vertex's other groups move to the new vertices.
    let chunk_moves: Vec<&[(u32, u32)]> = per_chunk.iter().map(|c| c.moves.as_slice()).collect();
    let mut moves = Vec::new();
    concat_into(&mut moves, &chunk_moves, |k, (corner, e)| {
        (corner, chunk_first[k] + e)
    });
    Creased {
        normals,
        new_vertex_sources,
        moved_corners: moves,
        fallbacks,
    }
}

/// The part of [`crease_normals`] that does not depend on the angle, done once
/// for a mesh and a weighting, so that each new angle (a viewer's slider) costs
/// only the grouping of the vertices it may split.
///
/// It keeps every vertex's summed normal, the corners around every vertex, how
/// far each vertex's faces stray from its sum (which decides, for any angle,
/// whether the vertex may split), and for each vertex whose faces close a fan,
/// their order and how well each joins the next. A new angle then only counts
/// each candidate's breaks, and gathers faces only for the vertices that
/// split. It takes about 21 bytes per vertex and 9 per corner (270 MB for the
/// 7.2M-triangle scan). [`normals`](Self::normals) gives the same result as
/// [`crease_normals`] at every angle: both decide with the same scalars.
///
/// ```
/// use glam::Vec3;
/// use meshlight_mesh::{CreaseSetup, FaceList, NormalWeighting, crease_normals};
/// // Two triangles folded 90 degrees along the edge 0-1.
/// let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
/// let idx = [0, 1, 2, 1, 0, 3];
/// let faces = FaceList::triangles(&idx);
/// let setup = CreaseSetup::new(&p, faces, NormalWeighting::Area);
/// for degrees in [0.0, 45.0, 89.0, 91.0, 180.0] {
///     let c = setup.normals(&p, faces, degrees);
///     assert_eq!(c, crease_normals(&p, faces, NormalWeighting::Area, degrees));
///     // Below 90 degrees the edge's two vertices split.
///     assert_eq!(c.new_vertex_sources.len(), if degrees < 90.0 { 2 } else { 0 });
/// }
/// ```
pub struct CreaseSetup {
    weighting: NormalWeighting,
    corners: usize,
    /// [`unit_sums`].
    sums: Vec<Vec3>,
    /// Per vertex, the least [`closeness`] of its faces (of non-zero area) to
    /// its sum (+inf when it has none): it may split at the angles whose half
    /// has a squared cosine above this.
    least: Vec<f32>,
    /// Every vertex's corners.
    adj: Adjacency,
    /// Polygons' face normals.
    fnormals: Option<Vec<Vec3>>,
    /// Polygons' face of each corner.
    cface: Option<Vec<u32>>,
    /// Closed fans' order and joints.
    closed: ClosedFans,
}

impl CreaseSetup {
    /// Sums, spreads and corners for `weighting`, on all cores.
    #[must_use]
    pub fn new(positions: &[Vec3], faces: FaceList<'_>, weighting: NormalWeighting) -> Self {
        let n = positions.len();
        let idx = faces.indices();
        let sums = unit_sums(positions, faces, weighting);
        let fnormals = faces
            .offsets()
            .is_some()
            .then(|| face_normals(positions, faces));
        let cface = corner_faces(faces);
        let adj = adjacency::<AtomicU32>(idx, |v| v, n, |c| c as u32);
        let fans = Fans {
            adj: &adj,
            fnormals: fnormals.as_deref(),
            cface: cface.as_deref(),
            closed: None,
        };
        let fnormal = |f: usize| fans.face_normal(positions, idx, f);
        let face_of = |c: usize| fans.face_of(c);
        // One pass over every vertex's faces: the least closeness to its sum,
        // and whether they form a closed fan, with its order and joints. Each
        // block of vertices owns its run of corner slots.
        const VERTS: usize = 1 << 12;
        let mut least = vec![f32::INFINITY; n];
        let mut closed = vec![false; n];
        let slots = adj.corners.len();
        let (mut next, mut link) = (vec![0u8; slots], vec![0f32; slots]);
        let runs = || {
            (0..n.div_ceil(VERTS)).map(|b| {
                let (v0, v1) = (b * VERTS, ((b + 1) * VERTS).min(n));
                (adj.offsets[v1] - adj.offsets[v0]) as usize
            })
        };
        let next_runs = split_lengths(&mut next, runs());
        let link_runs = split_lengths(&mut link, runs());
        least
            .par_chunks_mut(VERTS)
            .zip(closed.par_chunks_mut(VERTS))
            .zip(next_runs.into_par_iter().zip(link_runs))
            .enumerate()
            .for_each(|(b, ((least, closed), (next_run, link_run)))| {
                let (mut around, mut order, mut cs) = (Vec::new(), Vec::new(), Vec::new());
                let base = adj.offsets[b * VERTS] as usize;
                for (i, (l, c)) in least.iter_mut().zip(closed.iter_mut()).enumerate() {
                    let v = b * VERTS + i;
                    let r = adj.offsets[v] as usize..adj.offsets[v + 1] as usize;
                    cs.clear();
                    cs.extend(
                        adj.corners[r.clone()]
                            .iter()
                            .map(|c| c.load(Ordering::Relaxed)),
                    );
                    gather_around(faces, &cs, &fnormal, &face_of, &mut around);
                    for &(_, _, _, nf, lf) in &around {
                        if has_area(lf) {
                            *l = l.min(closeness(nf, lf, sums[v]));
                        }
                    }
                    *c = around.len() <= 256 && fan_order(&around, &mut order);
                    if *c {
                        let r = r.start - base..r.end - base;
                        for ((k, &j), (nx, lk)) in order
                            .iter()
                            .enumerate()
                            .zip(next_run[r.clone()].iter_mut().zip(&mut link_run[r]))
                        {
                            *nx = j as u8;
                            let (a, z) = (around[k], around[j]);
                            *lk = joint(a.3, a.4, z.3, z.4);
                        }
                    }
                }
            });
        CreaseSetup {
            weighting,
            corners: idx.len(),
            sums,
            least,
            adj,
            fnormals,
            cface,
            closed: ClosedFans { closed, next, link },
        }
    }

    /// The weighting the sums were made with.
    #[must_use]
    pub fn weighting(&self) -> NormalWeighting {
        self.weighting
    }

    /// [`crease_normals`] at `crease_degrees`, for the mesh this was made from.
    ///
    /// # Panics
    /// When `positions` or `faces` are not the same size as that mesh's.
    #[must_use]
    pub fn normals(&self, positions: &[Vec3], faces: FaceList<'_>, crease_degrees: f32) -> Creased {
        crate::steps::finish(self.normals_stepped(
            positions,
            faces,
            crease_degrees,
            &crate::steps::Pause::never(),
        ))
    }

    /// [`CreaseSetup::normals`] in steps that stop at `pause`'s points (between
    /// chunks of the grouping); the same normals.
    ///
    /// # Panics
    /// As [`CreaseSetup::normals`].
    pub async fn normals_stepped(
        &self,
        positions: &[Vec3],
        faces: FaceList<'_>,
        crease_degrees: f32,
        pause: &crate::steps::Pause,
    ) -> Creased {
        assert!(
            positions.len() == self.sums.len() && faces.indices().len() == self.corners,
            "CreaseSetup::normals: not the mesh the setup was made from"
        );
        let n = positions.len();
        let (_, cos_half) = crease_cosines(crease_degrees);
        let close = cos_half * cos_half;
        let may_split = |v: usize| self.least[v] < close;
        let cands: Vec<u32> = (0..n as u32)
            .into_par_iter()
            .filter(|&v| may_split(v as usize))
            .collect();
        // A copy of the sums (with room for the new vertices) becomes the normals.
        let mut sums = Vec::with_capacity(n + n / 2);
        sums.par_extend(self.sums.par_iter().copied());
        if cands.is_empty() {
            return unsplit(sums);
        }
        let fans = Fans {
            adj: &self.adj,
            fnormals: self.fnormals.as_deref(),
            cface: self.cface.as_deref(),
            closed: Some(&self.closed),
        };
        group(
            positions,
            faces,
            self.weighting,
            crease_degrees,
            sums,
            &cands,
            may_split,
            |_, v| v as usize,
            fans,
            pause,
        )
        .await
    }
}

/// Appends the pieces to `out` one after another, each element through
/// `f(piece number, element)`, on all cores, written in place.
fn concat_into<T: Copy + Sync, U: Send>(
    out: &mut Vec<U>,
    pieces: &[&[T]],
    f: impl Fn(usize, T) -> U + Sync + Send,
) {
    let mut starts = Vec::with_capacity(pieces.len() + 1);
    let mut total = 0;
    for p in pieces {
        starts.push(total);
        total += p.len();
    }
    starts.push(total);
    // Each worker takes a run of consecutive positions: it finds its piece
    // once and then steps through the pieces.
    let items = (0..total).into_par_iter().with_min_len(1 << 14).map_init(
        || None,
        |at: &mut Option<usize>, i| {
            let mut k = at.unwrap_or_else(|| starts.partition_point(|&s| s <= i) - 1);
            while i >= starts[k + 1] {
                k += 1;
            }
            *at = Some(k);
            f(k, pieces[k][i - starts[k]])
        },
    );
    out.par_extend(items);
}

/// What one chunk of candidates adds beyond the input vertices.
#[derive(Default)]
struct ChunkGroups {
    /// The normals of its candidates' groups after the first, in order.
    normals: Vec<Vec3>,
    /// The input vertex of each of those groups.
    sources: Vec<u32>,
    /// (corner, index into `normals`) for every corner in such a group.
    moves: Vec<(u32, u32)>,
    /// Fallback normals given in the chunk's range (groups and plain vertices).
    fallbacks: usize,
}

/// When the faces around a vertex form one closed, consistently wound fan (each
/// face's next vertex is the following face's previous one, all the way round,
/// and no previous vertex repeats), returns how many pairs of faces that follow
/// each other are not `joined`. Then `next[i]` is the face after face `i`, and
/// `broken[i]` says whether `i` and `next[i]` are not joined. In such a fan, the
/// faces that follow each other share an edge and no other two faces do, so the
/// groups are the runs between the breaks (one group for zero or one break).
/// `None` for any other vertex.
fn closed_fan(
    around: &[Around],
    joined: impl Fn(Vec3, f32, Vec3, f32) -> bool,
    next: &mut Vec<usize>,
    broken: &mut Vec<bool>,
) -> Option<usize> {
    if !fan_order(around, next) {
        return None;
    }
    broken.clear();
    let mut breaks = 0;
    for (i, &j) in next.iter().enumerate() {
        let cut = !joined(around[i].3, around[i].4, around[j].3, around[j].4);
        broken.push(cut);
        breaks += usize::from(cut);
    }
    Some(breaks)
}

/// The order part of [`closed_fan`], which does not depend on the angle:
/// whether the faces form one closed, consistently wound fan, with `next[i]`
/// the face after face `i`.
fn fan_order(around: &[Around], next: &mut Vec<usize>) -> bool {
    let k = around.len();
    if k < 3 {
        return false;
    }
    for (i, &(_, a, _, _, _)) in around.iter().enumerate() {
        if around[..i].iter().any(|&(_, b, _, _, _)| b == a) {
            return false;
        }
    }
    next.clear();
    for &(_, _, b, _, _) in around {
        let Some(j) = around.iter().position(|&(_, a, _, _, _)| a == b) else {
            return false;
        };
        next.push(j);
    }
    // The orbit of face 0 must come back to it after exactly k steps.
    let mut cur = 0;
    for step in 1..=k {
        cur = next[cur];
        if cur == 0 {
            return step == k;
        }
    }
    false
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

fn union(parent: &mut [usize], a: usize, b: usize) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi] = lo;
    }
}

#[cfg(test)]
mod concat_tests {
    use super::concat_into;

    #[test]
    fn concat_into_keeps_order_across_empty_pieces_and_splits() {
        let (a, b, c): (Vec<u32>, Vec<u32>, Vec<u32>) = (vec![1, 2], vec![3], vec![4, 5, 6]);
        let pieces: Vec<&[u32]> = vec![&a, &[], &b, &[], &[], &c];
        let mut out = vec![7u32];
        concat_into(&mut out, &pieces, |k, v| k as u32 * 100 + v);
        assert_eq!(out, [7, 1, 2, 203, 504, 505, 506]);
        // Many pieces of uneven lengths, enough for several parallel runs.
        let long: Vec<Vec<u32>> = (0..300u32)
            .map(|k| (0..(k * 37) % 1000).map(|i| k * 1000 + i).collect())
            .collect();
        let pieces: Vec<&[u32]> = long.iter().map(Vec::as_slice).collect();
        let mut out = Vec::new();
        concat_into(&mut out, &pieces, |k, v| (k as u32, v));
        let want: Vec<(u32, u32)> = long
            .iter()
            .enumerate()
            .flat_map(|(k, p)| p.iter().map(move |&v| (k as u32, v)))
            .collect();
        assert_eq!(out, want);
    }
}

#[cfg(test)]
mod predicate_tests {
    use glam::{Quat, Vec3};

    use super::{closeness, crease_cosines, joined_at, joint, joint_bound, within};

    /// A small deterministic generator in [0, 1).
    fn rng(seed: &mut u64) -> f32 {
        *seed ^= *seed << 13;
        *seed ^= *seed >> 7;
        *seed ^= *seed << 17;
        (*seed >> 40) as f32 / (1u64 << 24) as f32
    }

    /// The fast tests answer exactly as the exact scalars, also for faces
    /// within rounding of the angle, at every scale and on both sides of 90.
    #[test]
    fn fast_tests_agree_with_the_exact_scalars() {
        let mut seed = 0x9e37_79b9_7f4a_7c15;
        let mut near = 0;
        for degrees in [
            0.0f32, 1.0, 10.0, 30.0, 45.0, 60.0, 89.0, 90.0, 91.0, 135.0, 179.0, 180.0,
        ] {
            let (c, c_half) = crease_cosines(degrees);
            let (bound, close) = (joint_bound(c), c_half * c_half);
            for _ in 0..20_000 {
                let axis = Vec3::new(rng(&mut seed), rng(&mut seed), rng(&mut seed)) - 0.5;
                let Some(axis) = axis.try_normalize() else {
                    continue;
                };
                let u = Vec3::new(rng(&mut seed), rng(&mut seed), rng(&mut seed)) - 0.5;
                // An angle at the crease (or its half) give or take a few ulps.
                let wobble = (rng(&mut seed) - 0.5) * 4e-6;
                let half = rng(&mut seed) < 0.5;
                let angle = if half { degrees * 0.5 } else { degrees }.to_radians() + wobble;
                let scale = 10f32.powf(rng(&mut seed) * 16.0 - 8.0);
                let ni = u * scale;
                let nj = Quat::from_axis_angle(axis, angle) * u * scale * (0.5 + rng(&mut seed));
                let (li, lj) = (ni.length_squared(), nj.length_squared());
                assert_eq!(
                    joined_at(ni, li, nj, lj, c, bound),
                    joint(ni, li, nj, lj) >= bound,
                    "{degrees}: {ni} {nj}"
                );
                if let Some(s) = nj.try_normalize()
                    && super::has_area(li)
                {
                    let exact = closeness(ni, li, s) >= close;
                    assert_eq!(within(ni, li, s, close), exact, "{degrees}: {ni} {s}");
                    near += usize::from((closeness(ni, li, s) - close).abs() < 1e-5);
                }
            }
        }
        assert!(near > 100, "only {near} cases near the bound");
    }

    /// Faces without area join anything; opposite faces join only at 180.
    #[test]
    fn joints_of_degenerate_and_opposite_faces() {
        let (c, _) = crease_cosines(0.0);
        assert!(joined_at(Vec3::ZERO, 0.0, Vec3::X, 1.0, c, joint_bound(c)));
        let (c, _) = crease_cosines(179.0);
        assert!(!joined_at(Vec3::X, 1.0, -Vec3::X, 1.0, c, joint_bound(c)));
        let (c, _) = crease_cosines(180.0);
        assert!(joined_at(Vec3::X, 1.0, -Vec3::X, 1.0, c, joint_bound(c)));
    }
}

#[cfg(test)]
mod candidate_corner_tests {
    use super::*;

    /// Gathered in one pass or by the parallel sort, the candidates' corners
    /// are the same map: random index buffers, with few candidates (the
    /// one pass) and with many (the parallel sort), and none.
    #[test]
    fn the_one_pass_map_is_the_parallel_sorts() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = |n: u64| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed % n
        };
        let mut one_pass = 0;
        for trial in 0..400 {
            let n = 50 + next(2000) as usize;
            let idx: Vec<u32> = (0..3 * next(4000)).map(|_| next(n as u64) as u32).collect();
            let every = [2, 5, 40, 200, 100_000][trial % 5];
            let mut m = 0;
            let cand_id: Vec<u32> = (0..n)
                .map(|_| {
                    if next(every) == 0 {
                        m += 1;
                        m - 1
                    } else {
                        NOT_CANDIDATE
                    }
                })
                .collect();
            one_pass += usize::from((m as usize) * FEW_CANDIDATES < n);
            let a = candidate_corners(&idx, &cand_id, m as usize);
            let b = adjacency::<AtomicU32>(&idx, |v| cand_id[v as usize], m as usize, |c| c as u32);
            let values = |x: &Adjacency| -> Vec<u32> {
                x.corners
                    .iter()
                    .map(|c| c.load(Ordering::Relaxed))
                    .collect()
            };
            assert_eq!(a.offsets, b.offsets, "trial {trial}");
            assert_eq!(values(&a), values(&b), "trial {trial}");
        }
        assert!(one_pass > 100 && one_pass < 300, "{one_pass}");
    }
}
