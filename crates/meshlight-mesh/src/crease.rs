//! Vertex normals with a crease angle: sharp edges stay sharp.
//!
//! Around each vertex, two faces that share an edge through it are joined when
//! their normals differ by at most the crease angle. Each group of joined faces
//! (a "fan") gets its own copy of the vertex and its own weighted normal, so a
//! cube at 30 degrees keeps its six flat faces while a finely tessellated sphere
//! stays smooth. 0 degrees splits every edge that is not flat (flat shading);
//! 180 degrees joins every pair of faces that share an edge (fully smooth).
//! This is the lecture's "exclude averaging normals that meet at a sharp edge".

use std::sync::atomic::{AtomicU32, Ordering};

use glam::Vec3;
use rayon::prelude::*;

use crate::faces::FaceList;
use crate::normals::{
    FALLBACK_NORMAL, NormalWeighting, corner_weight, face_normals, triangle_normal,
};

/// The result of splitting vertices along creases.
#[derive(Debug, Clone, PartialEq)]
pub struct Creased {
    /// New indices, in the same face layout as the input (same offsets).
    pub indices: Vec<u32>,
    /// One unit normal per new vertex.
    pub normals: Vec<Vec3>,
    /// For each new vertex, the input vertex it copies (gather positions and attributes with it).
    pub source_vertex: Vec<u32>,
    /// New vertices with no face of non-zero area: they got [`FALLBACK_NORMAL`].
    pub fallbacks: usize,
}

/// Vertex → incident corners (corner `c` is entry `c` of the index buffer), in CSR form.
struct Adjacency {
    offsets: Vec<u32>,
    /// Filled by relaxed stores in parallel; read with relaxed loads.
    corners: Vec<AtomicU32>,
}

/// A zeroed vector of atomics, initialised on all threads.
fn atomic_zeros(n: usize) -> Vec<AtomicU32> {
    (0..n).into_par_iter().map(|_| AtomicU32::new(0)).collect()
}

/// Builds the vertex → corner map: a parallel counting sort. Each thread counts
/// the corners of its own range of the index buffer, the counts give every
/// (vertex, thread) pair its slots, and each thread writes its corners there, so
/// the corners of each vertex stay in index-buffer order (deterministic).
fn adjacency(indices: &[u32], n: usize) -> Adjacency {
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
    let mut counts: Vec<Vec<u32>> = ranges
        .par_iter()
        .map(|&(a, b)| {
            let mut c = vec![0u32; n];
            for &v in &indices[a..b] {
                c[v as usize] += 1;
            }
            c
        })
        .collect();
    // offsets[v] = corners of all vertices before v; then each part's slot for v
    // starts after the earlier parts' corners of v. `counts` becomes those starts.
    let mut offsets = vec![0u32; n + 1];
    {
        let mut acc = 0u32;
        for v in 0..n {
            offsets[v] = acc;
            for c in counts.iter_mut() {
                let here = c[v];
                c[v] = acc;
                acc += here;
            }
        }
        offsets[n] = acc;
    }
    let corners = atomic_zeros(indices.len());
    // Every slot is written by exactly one part, so the relaxed stores never race.
    counts
        .par_iter_mut()
        .zip(ranges.par_iter())
        .for_each(|(next, &(a, b))| {
            for (c, &v) in indices[a..b].iter().enumerate() {
                let slot = &mut next[v as usize];
                corners[*slot as usize].store((a + c) as u32, Ordering::Relaxed);
                *slot += 1;
            }
        });
    Adjacency { offsets, corners }
}

/// Expands CSR offsets into run labels: entry `offsets[i]..offsets[i+1]` of the
/// result is `i`. Filled in parallel over disjoint windows.
fn expand_runs(offsets: &[u32]) -> Vec<u32> {
    const RUNS: usize = 1 << 12;
    let runs = offsets.len().saturating_sub(1);
    let mut out = vec![0u32; offsets.last().copied().unwrap_or(0) as usize];
    let mut windows = Vec::with_capacity(runs.div_ceil(RUNS));
    let mut rest: &mut [u32] = &mut out;
    for r0 in (0..runs).step_by(RUNS) {
        let r1 = (r0 + RUNS).min(runs);
        let (mine, tail) = rest.split_at_mut((offsets[r1] - offsets[r0]) as usize);
        windows.push((r0, r1, mine));
        rest = tail;
    }
    windows.into_par_iter().for_each(|(r0, r1, w)| {
        let base = offsets[r0] as usize;
        for r in r0..r1 {
            w[offsets[r] as usize - base..offsets[r + 1] as usize - base].fill(r as u32);
        }
    });
    out
}

/// The face of every corner (for polygons; triangles use `c / 3`).
fn corner_faces(faces: FaceList<'_>) -> Option<Vec<u32>> {
    faces.offsets().map(expand_runs)
}

/// The two neighbours of corner `c` (its face's previous and next vertex).
#[inline]
fn neighbours(faces: FaceList<'_>, face: usize, c: usize) -> (u32, u32) {
    let r = faces.range(face);
    let idx = faces.indices();
    let k = c - r.start;
    let m = r.len();
    (idx[r.start + (k + m - 1) % m], idx[r.start + (k + 1) % m])
}

/// Vertex normals with vertices split where faces meet at more than `crease_degrees`.
#[must_use]
pub fn crease_normals(
    positions: &[Vec3],
    faces: FaceList<'_>,
    weighting: NormalWeighting,
    crease_degrees: f32,
) -> Creased {
    let n = positions.len();
    let idx = faces.indices();
    let triangles = faces.offsets().is_none();
    // Polygon normals are computed once; triangle normals on the fly, where they
    // are needed (cheaper than writing and reading back a buffer of them).
    let fnormals = (!triangles).then(|| face_normals(positions, faces));
    let fnormal = |f: usize| match &fnormals {
        Some(ns) => ns[f],
        None => triangle_normal(
            positions[idx[3 * f] as usize],
            positions[idx[3 * f + 1] as usize],
            positions[idx[3 * f + 2] as usize],
        ),
    };
    // Faces of one plane stay joined even at 0 degrees.
    let cos_crease = crease_degrees
        .clamp(0.0, 180.0)
        .to_radians()
        .cos()
        .min(1.0 - 1e-6);
    // Whether two faces (normals and squared lengths) are joined: a face without
    // area joins anything; otherwise the angle is at most the crease, tested
    // without square roots: n_i.n_j >= cos * |n_i||n_j|, squared with the signs kept.
    let joined = move |ni: Vec3, li: f32, nj: Vec3, lj: f32| {
        if li == 0.0 || lj == 0.0 {
            return true;
        }
        let d = ni.dot(nj);
        let bound = cos_crease * cos_crease * li * lj;
        if cos_crease >= 0.0 {
            d >= 0.0 && d * d >= bound
        } else {
            d >= 0.0 || d * d <= bound
        }
    };

    let adj = adjacency(idx, n);
    let cface = corner_faces(faces);
    let face_of = |c: usize| cface.as_ref().map_or(c / 3, |f| f[c] as usize);

    // Each corner belongs to exactly one vertex, so these relaxed stores never race.

    let corner_group = atomic_zeros(idx.len());
    const CHUNK: usize = 1 << 13;

    let per_chunk: Vec<(Vec<u32>, Vec<Vec3>, usize)> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|k| {
            let (lo, hi) = (k * CHUNK, ((k + 1) * CHUNK).min(n));
            let mut groups_per_vertex = Vec::with_capacity(hi - lo);
            let mut normals = Vec::with_capacity(hi - lo);
            let mut fallbacks = 0;
            let mut parent: Vec<usize> = Vec::new();
            // Per corner of the vertex: face, previous and next vertex, face normal
            // and its squared length.
            let mut around: Vec<(usize, u32, u32, Vec3, f32)> = Vec::new();
            let mut sums: Vec<Vec3> = Vec::new();
            let mut label: Vec<u32> = Vec::new();
            let mut corners_here: Vec<u32> = Vec::new();
            let mut next: Vec<usize> = Vec::new();
            let mut broken: Vec<bool> = Vec::new();
            for v in lo..hi {
                let slots = &adj.corners[adj.offsets[v] as usize..adj.offsets[v + 1] as usize];
                corners_here.clear();
                corners_here.extend(slots.iter().map(|c| c.load(Ordering::Relaxed)));
                let cs = &corners_here[..];
                around.clear();
                if triangles {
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
                let corner_sum = |i: usize, c: u32| -> Vec3 {
                    let (f, fnorm) = (around[i].0, around[i].3);
                    match weighting {
                        NormalWeighting::Area => fnorm,
                        NormalWeighting::Uniform => around[i].3.normalize_or_zero(),
                        _ => {
                            let k = c as usize - faces.range(f).start;
                            corner_weight(weighting, positions, faces.face(f), fnorm, k)
                        }
                    }
                };
                let fan = closed_fan(&around, joined, &mut next, &mut broken);
                if matches!(fan, Some(0 | 1)) {
                    // A closed fan broken at most once is one group: the vertex is
                    // not split. Sum in corner order, as below.: the vertex is not split. Sum in corner order, as below.
                    let mut sum = Vec3::ZERO;
                    for (i, &c) in cs.iter().enumerate() {
                        sum += corner_sum(i, c);
                    }
                    groups_per_vertex.push(1);
                    normals.push(sum.try_normalize().unwrap_or_else(|| {
                        fallbacks += 1;
                        FALLBACK_NORMAL
                    }));
                    continue;
                }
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
                label.clear();
                label.resize(cs.len(), u32::MAX);
                sums.clear();
                for (i, &c) in cs.iter().enumerate() {
                    let r = find(&mut parent, i);
                    if label[r] == u32::MAX {
                        label[r] = sums.len() as u32;
                        sums.push(Vec3::ZERO);
                    }
                    let g = label[r];
                    sums[g as usize] += corner_sum(i, c);
                    if g != 0 {
                        // Most corners are in group 0, which the buffer already holds.
                        corner_group[c as usize].store(g, Ordering::Relaxed);
                    }
                }
                if cs.is_empty() {
                    // An unused vertex stays, with the fallback normal.
                    sums.push(Vec3::ZERO);
                }
                groups_per_vertex.push(sums.len() as u32);
                for s in &sums {
                    normals.push(s.try_normalize().unwrap_or_else(|| {
                        fallbacks += 1;
                        FALLBACK_NORMAL
                    }));
                }
            }
            (groups_per_vertex, normals, fallbacks)
        })
        .collect();

    // New vertex ids: each input vertex's groups, in vertex order. A prefix over
    // the chunks, then each chunk's own prefix, in parallel.

    let mut chunk_first = Vec::with_capacity(per_chunk.len() + 1);
    let (mut total, mut normal_count) = (0u32, 0usize);
    for (groups, ns, _) in &per_chunk {
        chunk_first.push((total, normal_count));
        total += groups.iter().sum::<u32>();
        normal_count += ns.len();
    }
    let fallbacks = per_chunk.iter().map(|p| p.2).sum();
    let mut first_new = vec![0u32; n + 1];
    first_new[n] = total;
    let mut normals = vec![Vec3::ZERO; normal_count];
    {
        let mut firsts: &mut [u32] = &mut first_new[..n];
        let mut outs: &mut [Vec3] = &mut normals;
        let mut jobs = Vec::with_capacity(per_chunk.len());
        for ((groups, ns, _), &(start, _)) in per_chunk.iter().zip(&chunk_first) {
            let (f, ft) = firsts.split_at_mut(groups.len());
            let (o, ot) = outs.split_at_mut(ns.len());
            jobs.push((groups, ns, start, f, o));
            firsts = ft;
            outs = ot;
        }
        jobs.into_par_iter().for_each(|(groups, ns, start, f, o)| {
            let mut acc = start;
            for (slot, g) in f.iter_mut().zip(groups) {
                *slot = acc;
                acc += g;
            }
            o.copy_from_slice(ns);
        });
    }

    // Turn each corner's group into its new vertex, in place.
    corner_group
        .par_iter()
        .zip(idx.par_iter())
        .for_each(|(g, &v)| {
            g.store(
                first_new[v as usize] + g.load(Ordering::Relaxed),
                Ordering::Relaxed,
            );
        });
    let indices: Vec<u32> = corner_group
        .into_iter()
        .map(AtomicU32::into_inner)
        .collect();
    // Each input vertex's copies.

    let source_vertex = expand_runs(&first_new);

    Creased {
        indices,
        normals,
        source_vertex,
        fallbacks,
    }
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
    around: &[(usize, u32, u32, Vec3, f32)],
    joined: impl Fn(Vec3, f32, Vec3, f32) -> bool,
    next: &mut Vec<usize>,
    broken: &mut Vec<bool>,
) -> Option<usize> {
    let k = around.len();
    if k < 3 {
        return None;
    }
    for (i, &(_, a, _, _, _)) in around.iter().enumerate() {
        if around[..i].iter().any(|&(_, b, _, _, _)| b == a) {
            return None;
        }
    }
    next.clear();
    broken.clear();
    let mut breaks = 0;
    for &(_, _, b, ni, li) in around {
        let j = around.iter().position(|&(_, a, _, _, _)| a == b)?;
        next.push(j);
        let cut = !joined(ni, li, around[j].3, around[j].4);
        broken.push(cut);
        breaks += usize::from(cut);
    }
    // The orbit of face 0 must come back to it after exactly k steps.
    let mut cur = 0;
    for step in 1..=k {
        cur = next[cur];
        if cur == 0 {
            return (step == k).then_some(breaks);
        }
    }
    None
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
