//! Vertex normals with a crease angle: sharp edges stay sharp.
//!
//! Around each vertex, two triangles that share an edge through it are joined
//! when their normals differ by at most the crease angle. Each group of joined
//! triangles (a "fan") gets its own copy of the vertex and its own weighted normal,
//! so a cube at 30 degrees keeps its six flat faces while a finely tessellated
//! sphere stays smooth. 0 degrees splits every edge that is not flat (flat
//! shading, with coplanar triangles of one polygon still shared); 180 degrees
//! joins everything (fully smooth).

use std::sync::atomic::{AtomicU32, Ordering};

use glam::Vec3;
use rayon::prelude::*;

use crate::normals::{FALLBACK_NORMAL, NormalWeighting, corner_weight, triangle_normal};
use crate::poly::VertexAttributes;
use crate::tri::TriMesh;

/// A triangle mesh whose vertices were split along creases, with one normal per vertex.
#[derive(Debug, Clone, PartialEq)]
pub struct CreasedMesh {
    /// The mesh: positions and attributes duplicated where vertices were split.
    pub mesh: TriMesh,
    /// One unit normal per vertex of `mesh`.
    pub normals: Vec<Vec3>,
    /// For each vertex of `mesh`, the vertex of the input it is a copy of.
    pub source_vertex: Vec<u32>,
    /// Vertices that had no face of non-zero area and got [`FALLBACK_NORMAL`].
    pub fallbacks: usize,
}

/// Vertex → incident corners (corner `c` is index `c` of the index buffer), in CSR form.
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
    let counts: Vec<Vec<u32>> = (0..parts)
        .into_par_iter()
        .map(|k| {
            let (lo, hi) = (k * per, ((k + 1) * per).min(n));
            let mut c = vec![0u32; hi.saturating_sub(lo)];
            for &v in indices {
                let v = v as usize;
                if v >= lo && v < hi {
                    c[v - lo] += 1;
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
    // Split `corners` into the disjoint windows of each vertex range.
    let mut windows = Vec::with_capacity(parts);
    let mut rest: &mut [u32] = &mut corners;
    for k in 0..parts {
        let (lo, hi) = ((k * per).min(n), ((k + 1) * per).min(n));
        let len = (offsets[hi] - offsets[lo]) as usize;
        let (mine, tail) = rest.split_at_mut(len);
        windows.push((lo, hi, mine));
        rest = tail;
    }
    windows.into_par_iter().for_each(|(lo, hi, window)| {
        let base = offsets[lo];
        let mut next: Vec<u32> = offsets[lo..hi].iter().map(|&o| o - base).collect();
        for (c, &v) in indices.iter().enumerate() {
            let v = v as usize;
            if v >= lo && v < hi {
                let slot = &mut next[v - lo];
                window[*slot as usize] = c as u32;
                *slot += 1;
            }
        }
    });
    Adjacency { offsets, corners }
}

/// Vertex normals with vertices split where faces meet at more than `crease_degrees`.
#[must_use]
#[allow(clippy::needless_range_loop)] // i and j are union-find slots as well as positions in `cs`
pub fn crease_normals(
    mesh: &TriMesh,
    weighting: NormalWeighting,
    crease_degrees: f32,
) -> CreasedMesh {
    let n = mesh.positions.len();
    let p = &mesh.positions;
    let idx = &mesh.indices;
    let tri_normals: Vec<Vec3> = mesh
        .triangles()
        .par_iter()
        .map(|t| triangle_normal(p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]))
        .collect();
    let unit: Vec<Vec3> = tri_normals
        .par_iter()
        .map(|v| v.normalize_or_zero())
        .collect();
    let cos_crease = crease_degrees.clamp(0.0, 180.0).to_radians().cos();
    // Coplanar triangles (of one polygon) stay joined even at 0 degrees.
    let cos_crease = cos_crease.min(1.0 - 1e-6);
    let adj = adjacency(idx, n);

    // Per vertex: its groups, and each corner's group (each corner belongs to one
    // vertex, so the relaxed stores never race).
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
            let mut sums: Vec<Vec3> = Vec::new();
            let mut label: Vec<u32> = Vec::new();
            for v in lo..hi {
                let cs = &adj.corners[adj.offsets[v] as usize..adj.offsets[v + 1] as usize];
                parent.clear();
                parent.extend(0..cs.len());
                for i in 0..cs.len() {
                    let ti = cs[i] as usize / 3;
                    for j in i + 1..cs.len() {
                        let tj = cs[j] as usize / 3;
                        if !shares_edge(idx, ti, tj, v as u32) {
                            continue;
                        }
                        let (ui, uj) = (unit[ti], unit[tj]);
                        let flat_enough =
                            ui == Vec3::ZERO || uj == Vec3::ZERO || ui.dot(uj) >= cos_crease;
                        if flat_enough {
                            union(&mut parent, i, j);
                        }
                    }
                }
                // Label the groups 0, 1, ... in corner order and sum their normals.
                label.clear();
                label.resize(cs.len(), u32::MAX);
                sums.clear();
                for i in 0..cs.len() {
                    let r = find(&mut parent, i);
                    if label[r] == u32::MAX {
                        label[r] = sums.len() as u32;
                        sums.push(Vec3::ZERO);
                    }
                    let g = label[r];
                    let c = cs[i] as usize;
                    let t = c / 3;
                    let corners = [
                        p[idx[3 * t] as usize],
                        p[idx[3 * t + 1] as usize],
                        p[idx[3 * t + 2] as usize],
                    ];
                    sums[g as usize] += corner_weight(weighting, corners, tri_normals[t], c % 3);
                    corner_group[c].store(g, Ordering::Relaxed);
                }
                if cs.is_empty() {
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
    let mut normals = Vec::new();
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
    let gather = |src: &[Vec3]| -> Vec<Vec3> {
        source_vertex.par_iter().map(|&v| src[v as usize]).collect()
    };
    let attributes = VertexAttributes {
        normals: None,
        colors: mesh
            .attributes
            .colors
            .as_ref()
            .map(|c| source_vertex.par_iter().map(|&v| c[v as usize]).collect()),
        uvs: mesh
            .attributes
            .uvs
            .as_ref()
            .map(|c| source_vertex.par_iter().map(|&v| c[v as usize]).collect()),
    };
    let out = TriMesh {
        positions: gather(&mesh.positions),
        indices,
        source_face: mesh.source_face.clone(),
        attributes,
    };
    CreasedMesh {
        mesh: out,
        normals,
        source_vertex,
        fallbacks,
    }
}

/// Whether triangles `a` and `b` share an edge through vertex `v`.
#[inline]
fn shares_edge(idx: &[u32], a: usize, b: usize, v: u32) -> bool {
    let ta = &idx[3 * a..3 * a + 3];
    let tb = &idx[3 * b..3 * b + 3];
    ta.iter().any(|&x| x != v && tb.contains(&x))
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
        // The smaller root wins, so labels follow corner order.
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi] = lo;
    }
}
