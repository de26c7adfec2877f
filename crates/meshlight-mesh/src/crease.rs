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
use crate::normals::{FALLBACK_NORMAL, NormalWeighting, corner_weight, face_normals};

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
    corners: Vec<u32>,
}

/// Builds the vertex → corner map. Each thread owns a range of vertices and
/// scans every corner, keeping those of its own vertices: no atomics, and the
/// corners of each vertex stay in index-buffer order (so results are deterministic).
fn adjacency(indices: &[u32], n: usize) -> Adjacency {
    let parts = rayon::current_num_threads().clamp(1, 16);
    let per = n.div_ceil(parts).max(1);
    let bounds = |k: usize| ((k * per).min(n), ((k + 1) * per).min(n));
    let counts: Vec<Vec<u32>> = (0..parts)
        .into_par_iter()
        .map(|k| {
            let (lo, hi) = bounds(k);
            let mut c = vec![0u32; hi - lo];
            for &v in indices {
                if let Some(slot) = (v as usize).checked_sub(lo).and_then(|i| c.get_mut(i)) {
                    *slot += 1;
                }
            }
            c
        })
        .collect();
    let mut offsets = Vec::with_capacity(n + 1);
    let mut acc = 0u32;
    offsets.push(0);
    for c in counts.iter().flatten() {
        acc += c;
        offsets.push(acc);
    }
    let mut corners = vec![0u32; indices.len()];
    let mut windows = Vec::with_capacity(parts);
    let mut rest: &mut [u32] = &mut corners;
    for k in 0..parts {
        let (lo, hi) = bounds(k);
        let (mine, tail) = rest.split_at_mut((offsets[hi] - offsets[lo]) as usize);
        windows.push((lo, hi, mine));
        rest = tail;
    }
    windows.into_par_iter().for_each(|(lo, hi, window)| {
        let base = offsets[lo];
        let mut next: Vec<u32> = offsets[lo..hi].iter().map(|&o| o - base).collect();
        for (c, &v) in indices.iter().enumerate() {
            if let Some(slot) = (v as usize).checked_sub(lo).and_then(|i| next.get_mut(i)) {
                window[*slot as usize] = c as u32;
                *slot += 1;
            }
        }
    });
    Adjacency { offsets, corners }
}

/// The face of every corner (for polygons; triangles use `c / 3`).
fn corner_faces(faces: FaceList<'_>) -> Option<Vec<u32>> {
    const FACES: usize = 1 << 12;
    let offsets = faces.offsets()?;
    let mut out = vec![0u32; faces.indices().len()];
    // Disjoint windows of `out`, one per chunk of faces, filled in parallel.
    let mut windows = Vec::with_capacity(faces.len().div_ceil(FACES));
    let mut rest: &mut [u32] = &mut out;
    for f0 in (0..faces.len()).step_by(FACES) {
        let f1 = (f0 + FACES).min(faces.len());
        let (mine, tail) = rest.split_at_mut((offsets[f1] - offsets[f0]) as usize);
        windows.push((f0, f1, mine));
        rest = tail;
    }
    windows.into_par_iter().for_each(|(f0, f1, w)| {
        let base = offsets[f0] as usize;
        for f in f0..f1 {
            w[offsets[f] as usize - base..offsets[f + 1] as usize - base].fill(f as u32);
        }
    });
    Some(out)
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
    let fnormals = face_normals(positions, faces);
    let unit: Vec<Vec3> = fnormals.par_iter().map(|v| v.normalize_or_zero()).collect();
    // Faces of one plane stay joined even at 0 degrees.
    let cos_crease = crease_degrees
        .clamp(0.0, 180.0)
        .to_radians()
        .cos()
        .min(1.0 - 1e-6);
    let adj = adjacency(idx, n);
    let cface = corner_faces(faces);
    let face_of = |c: usize| cface.as_ref().map_or(c / 3, |f| f[c] as usize);

    // Each corner belongs to exactly one vertex, so these relaxed stores never race.
    let corner_group: Vec<AtomicU32> = (0..idx.len()).map(|_| AtomicU32::new(0)).collect();
    const CHUNK: usize = 1 << 13;
    let per_chunk: Vec<(Vec<u32>, Vec<Vec3>, usize)> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|k| {
            let (lo, hi) = (k * CHUNK, ((k + 1) * CHUNK).min(n));
            let mut groups_per_vertex = Vec::with_capacity(hi - lo);
            let mut normals = Vec::with_capacity(hi - lo);
            let mut fallbacks = 0;
            let mut parent: Vec<usize> = Vec::new();
            let mut around: Vec<(usize, u32, u32)> = Vec::new();
            let mut sums: Vec<Vec3> = Vec::new();
            let mut label: Vec<u32> = Vec::new();
            for v in lo..hi {
                let cs = &adj.corners[adj.offsets[v] as usize..adj.offsets[v + 1] as usize];
                around.clear();
                if triangles {
                    // (previous, next) corner of corner k in a triangle.
                    const PN: [(usize, usize); 3] = [(2, 1), (0, 2), (1, 0)];
                    around.extend(cs.iter().map(|&c| {
                        let (f, k) = (c as usize / 3, c as usize % 3);
                        let (pk, nk) = PN[k];
                        (f, idx[3 * f + pk], idx[3 * f + nk])
                    }));
                } else {
                    around.extend(cs.iter().map(|&c| {
                        let f = face_of(c as usize);
                        let (a, b) = neighbours(faces, f, c as usize);
                        (f, a, b)
                    }));
                }
                parent.clear();
                parent.extend(0..cs.len());
                for (i, &(fi, ai, bi)) in around.iter().enumerate() {
                    for (j, &(fj, aj, bj)) in around.iter().enumerate().skip(i + 1) {
                        // An edge v-w is shared when w is a neighbour of v in both faces.
                        let shared = ai == aj || ai == bj || bi == aj || bi == bj;
                        if !shared {
                            continue;
                        }
                        let (ui, uj) = (unit[fi], unit[fj]);
                        if ui == Vec3::ZERO || uj == Vec3::ZERO || ui.dot(uj) >= cos_crease {
                            union(&mut parent, i, j);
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
                    let f = around[i].0;
                    let k = c as usize - faces.range(f).start;
                    sums[g as usize] +=
                        corner_weight(weighting, positions, faces.face(f), fnormals[f], k);
                    corner_group[c as usize].store(g, Ordering::Relaxed);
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

    // New vertex ids: each input vertex's groups, in vertex order.
    let mut first_new = Vec::with_capacity(n + 1);
    let mut total = 0u32;
    let mut normals = Vec::with_capacity(n);
    let mut fallbacks = 0;
    for (groups, ns, f) in per_chunk {
        for g in groups {
            first_new.push(total);
            total += g;
        }
        normals.extend(ns);
        fallbacks += f;
    }
    first_new.push(total);
    let indices: Vec<u32> = corner_group
        .into_par_iter()
        .enumerate()
        .map(|(c, g)| first_new[idx[c] as usize] + g.into_inner())
        .collect();
    let source_vertex: Vec<u32> = (0..n as u32)
        .into_par_iter()
        .flat_map_iter(|v| {
            std::iter::repeat_n(
                v,
                (first_new[v as usize + 1] - first_new[v as usize]) as usize,
            )
        })
        .collect();
    Creased {
        indices,
        normals,
        source_vertex,
        fallbacks,
    }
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
