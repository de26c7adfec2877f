//! Polygon → triangle tessellation.
//!
//! - Triangles pass through untouched (the index buffer is moved, not copied),
//!   unless some are degenerate.
//! - A polygon is projected onto the plane of its Newell normal. If it is convex
//!   there, it becomes a fan; otherwise it is ear-clipped (earcut), and every ear
//!   is oriented like the polygon, so the winding is kept.
//! - Degenerate faces (fewer than 3 distinct vertices, zero area) are dropped and
//!   counted in the [`TessellationReport`], never passed on.

use glam::{DVec2, DVec3, Vec3};
use rayon::prelude::*;

use crate::normals::newell;
use crate::poly::PolyMesh;
use crate::tri::TriMesh;

/// What tessellation did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TessellationReport {
    /// Faces in the polygon mesh.
    pub faces: usize,
    /// Triangles out.
    pub triangles: usize,
    /// Faces that were already triangles.
    pub passed_through: usize,
    /// Polygons split as fans (convex in their plane).
    pub fans: usize,
    /// Polygons ear-clipped (not convex in their plane).
    pub ear_clipped: usize,
    /// Faces dropped for having fewer than 3 distinct vertices (after removing repeats).
    pub dropped_too_few_vertices: usize,
    /// Faces dropped for having zero area.
    pub dropped_zero_area: usize,
    /// Zero-area triangles dropped from inside otherwise valid polygons.
    pub dropped_slivers: usize,
}

impl TessellationReport {
    /// All dropped faces.
    #[must_use]
    pub fn dropped_faces(&self) -> usize {
        self.dropped_too_few_vertices + self.dropped_zero_area
    }

    fn add(mut self, o: TessellationReport) -> TessellationReport {
        self.faces += o.faces;
        self.triangles += o.triangles;
        self.passed_through += o.passed_through;
        self.fans += o.fans;
        self.ear_clipped += o.ear_clipped;
        self.dropped_too_few_vertices += o.dropped_too_few_vertices;
        self.dropped_zero_area += o.dropped_zero_area;
        self.dropped_slivers += o.dropped_slivers;
        self
    }
}

/// Whether a triangle of these corners has zero area (relative to its size).
#[inline]
fn degenerate_triangle(a: Vec3, b: Vec3, c: Vec3) -> bool {
    let (ab, ac) = (b - a, c - a);
    let n = ab.cross(ac);
    // |n|² = |ab|² |ac|² sin²θ: a scale-free test on the angle at a (false for NaN).
    let bound = ab.length_squared() * ac.length_squared() * 1e-14;
    n.length_squared().partial_cmp(&bound) != Some(std::cmp::Ordering::Greater)
}

/// Whether a normal of squared length `n2` shows area, for a shape whose largest
/// squared extent is `scale` (false for NaN).
#[inline]
fn has_area(n2: f32, scale: f32) -> bool {
    n2 > scale * scale * 1e-14
}

/// Faces per parallel task.
const FACES_PER_TASK: usize = 1 << 14;

/// Tessellates a polygon mesh into triangles.
#[must_use]
pub fn tessellate(mesh: PolyMesh) -> (TriMesh, TessellationReport) {
    if mesh.is_all_triangles() {
        return pass_through(mesh);
    }
    if let Some((indices, source, report)) = all_quads(&mesh) {
        return (with_triangles(mesh, indices, source), report);
    }
    let list = mesh.faces();
    let faces = mesh.face_count();
    let positions = mesh.positions();
    let parts: Vec<(Vec<u32>, Vec<u32>, TessellationReport)> = (0..faces.div_ceil(FACES_PER_TASK))
        .into_par_iter()
        .map(|task| {
            let start = task * FACES_PER_TASK;
            let end = (start + FACES_PER_TASK).min(faces);
            let guess = list.range_of(start..end).len() * 2;
            let mut out = Vec::with_capacity(guess);
            let mut src = Vec::with_capacity(guess / 3);
            let mut report = TessellationReport::default();
            let mut scratch = Scratch::default();
            for f in start..end {
                let before = out.len();
                tessellate_face(positions, mesh.face(f), &mut out, &mut report, &mut scratch);
                src.extend(std::iter::repeat_n(f as u32, (out.len() - before) / 3));
            }
            report.faces = end - start;
            (out, src, report)
        })
        .collect();
    let total: usize = parts.iter().map(|p| p.0.len()).sum();
    let mut indices = Vec::with_capacity(total);
    let mut source = Vec::with_capacity(total / 3);
    let mut report = TessellationReport::default();
    for (i, s, r) in parts {
        indices.extend_from_slice(&i);
        source.extend_from_slice(&s);
        report = report.add(r);
    }
    report.triangles = indices.len() / 3;
    (with_triangles(mesh, indices, source), report)
}

/// The triangle mesh of `mesh`'s vertices with new triangles and their source faces.
fn with_triangles(mesh: PolyMesh, indices: Vec<u32>, source: Vec<u32>) -> TriMesh {
    let (positions, _, _, attributes) = mesh.into_parts();
    TriMesh {
        positions,
        indices,
        source_face: Some(source),
        attributes,
    }
}

/// The fast path for meshes of quads only: every quad becomes two triangles,
/// written straight into their final place in parallel. `None` when the faces
/// are not all quads, or some quad is degenerate (the general path then counts
/// and drops it exactly).
fn all_quads(mesh: &PolyMesh) -> Option<(Vec<u32>, Vec<u32>, TessellationReport)> {
    let faces = mesh.face_count();
    let quads = mesh.face_indices();
    let uniform = |o: &[u32]| o.par_iter().enumerate().all(|(i, &o)| o as usize == 4 * i);
    if quads.len() != 4 * faces || !mesh.face_offsets().is_some_and(uniform) {
        return None;
    }
    let positions = mesh.positions();
    let mut indices = vec![0u32; 6 * faces];
    let source: Vec<u32> = (0..2 * faces as u32)
        .into_par_iter()
        .map(|t| t / 2)
        .collect();
    let ok = indices
        .par_chunks_mut(6 * FACES_PER_TASK)
        .zip(quads.par_chunks(4 * FACES_PER_TASK))
        .all(|(out, q)| {
            for (o, q) in out.chunks_exact_mut(6).zip(q.chunks_exact(4)) {
                let Some(t) = split_quad(positions, [q[0], q[1], q[2], q[3]]) else {
                    return false;
                };
                o.copy_from_slice(&t);
            }
            true
        });
    let report = TessellationReport {
        faces,
        triangles: 2 * faces,
        fans: faces,
        ..TessellationReport::default()
    };
    ok.then_some((indices, source, report))
}

/// A clean quad's two triangles: convex → split from corner 0, one reflex corner r →
/// split from r. `None` for a repeated index, no area, or a sliver.
#[inline]
fn split_quad(positions: &[Vec3], q: [u32; 4]) -> Option<[u32; 6]> {
    if q[0] == q[1] || q[0] == q[2] || q[0] == q[3] || q[1] == q[2] || q[1] == q[3] || q[2] == q[3]
    {
        return None;
    }
    let p = q.map(|i| positions[i as usize]);
    // Newell's normal of a quad is the cross product of its diagonals.
    let normal = (p[2] - p[0]).cross(p[3] - p[1]);
    let scale = (p[1] - p[0])
        .length_squared()
        .max((p[2] - p[0]).length_squared())
        .max((p[3] - p[0]).length_squared());
    if !has_area(normal.length_squared(), scale) {
        return None;
    }
    let turn = |k: usize| {
        (p[(k + 1) % 4] - p[k])
            .cross(p[(k + 2) % 4] - p[(k + 1) % 4])
            .dot(normal)
    };
    let r = (0..4).find(|&k| turn(k) < 0.0).map_or(0, |k| (k + 1) % 4);
    let t = [
        q[r],
        q[(r + 1) % 4],
        q[(r + 2) % 4],
        q[r],
        q[(r + 2) % 4],
        q[(r + 3) % 4],
    ];
    let solid = |a: u32, b: u32, c: u32| {
        !degenerate_triangle(
            positions[a as usize],
            positions[b as usize],
            positions[c as usize],
        )
    };
    (solid(t[0], t[1], t[2]) && solid(t[3], t[4], t[5])).then_some(t)
}

fn pass_through(mesh: PolyMesh) -> (TriMesh, TessellationReport) {
    let faces = mesh.face_count();
    let positions = mesh.positions();
    let bad = |t: &[u32]| {
        let [a, b, c] = [t[0], t[1], t[2]];
        a == b
            || b == c
            || a == c
            || degenerate_triangle(
                positions[a as usize],
                positions[b as usize],
                positions[c as usize],
            )
    };
    let any_bad = mesh
        .face_indices()
        .par_chunks(3 * FACES_PER_TASK)
        .any(|c| c.chunks_exact(3).any(bad));
    let mut report = TessellationReport {
        faces,
        passed_through: faces,
        ..TessellationReport::default()
    };
    if any_bad {
        let mut indices = Vec::with_capacity(mesh.face_indices().len());
        let mut keep = Vec::with_capacity(faces);
        for f in 0..faces {
            let t = mesh.face(f);
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                report.dropped_too_few_vertices += 1;
            } else if bad(t) {
                report.dropped_zero_area += 1;
            } else {
                indices.extend_from_slice(t);
                keep.push(f as u32);
            }
        }
        report.passed_through = keep.len();
        report.triangles = keep.len();
        return (with_triangles(mesh, indices, keep), report);
    }
    let (positions, _, indices, attributes) = mesh.into_parts();
    report.triangles = faces;
    (
        TriMesh {
            positions,
            indices,
            source_face: None,
            attributes,
        },
        report,
    )
}

/// Reused buffers for one thread's polygons.
#[derive(Default)]
struct Scratch {
    ring: Vec<u32>,
    sorted: Vec<u32>,
    flat: Vec<[f64; 2]>,
    ears: Vec<u32>,
    earcut: earcut::Earcut<f64>,
}

/// Appends the triangles of one face to `out`.
fn tessellate_face(
    positions: &[Vec3],
    face: &[u32],
    out: &mut Vec<u32>,
    report: &mut TessellationReport,
    s: &mut Scratch,
) {
    // Drop repeated consecutive indices (cyclically): 0 1 1 2 is the triangle 0 1 2.
    s.ring.clear();
    for &i in face {
        if s.ring.last() != Some(&i) {
            s.ring.push(i);
        }
    }
    while s.ring.len() > 1 && s.ring.first() == s.ring.last() {
        s.ring.pop();
    }
    let n = s.ring.len();
    s.sorted.clear();
    s.sorted.extend_from_slice(&s.ring);
    s.sorted.sort_unstable();
    s.sorted.dedup();
    let distinct = s.sorted.len();
    if distinct < 3 {
        report.dropped_too_few_vertices += 1;
        return;
    }
    let ring = &s.ring;
    let p = |k: usize| positions[ring[k] as usize];
    if n == 3 {
        if degenerate_triangle(p(0), p(1), p(2)) {
            report.dropped_zero_area += 1;
        } else {
            out.extend_from_slice(ring);
            report.passed_through += 1;
        }
        return;
    }
    let normal = newell(ring.iter().map(|&i| positions[i as usize]));
    let scale = ring
        .iter()
        .map(|&i| (positions[i as usize] - p(0)).length_squared())
        .fold(0.0, f32::max);
    if !has_area(normal.length_squared(), scale) {
        report.dropped_zero_area += 1;
        return;
    }
    if distinct == n && n == 4 {
        // Quads: convex → fan from 0; one reflex corner r → fan from r.
        let r = reflex_corner(positions, ring, normal).unwrap_or(0);
        report.fans += 1;
        push_if_solid(
            positions,
            [ring[r], ring[(r + 1) % 4], ring[(r + 2) % 4]],
            out,
            report,
        );
        push_if_solid(
            positions,
            [ring[r], ring[(r + 2) % 4], ring[(r + 3) % 4]],
            out,
            report,
        );
    } else if distinct == n && convex(positions, ring, normal) {
        report.fans += 1;
        for k in 1..n - 1 {
            push_if_solid(positions, [ring[0], ring[k], ring[k + 1]], out, report);
        }
    } else {
        ear_clip(positions, normal, out, report, s);
    }
}

/// The corner of a quad that turns clockwise about the normal, if any.
fn reflex_corner(positions: &[Vec3], ring: &[u32], normal: Vec3) -> Option<usize> {
    let p = |k: usize| positions[ring[k % 4] as usize];
    (0..4)
        .find(|&k| (p(k + 1) - p(k)).cross(p(k + 2) - p(k + 1)).dot(normal) < 0.0)
        .map(|k| (k + 1) % 4)
}

fn push_if_solid(
    positions: &[Vec3],
    t: [u32; 3],
    out: &mut Vec<u32>,
    report: &mut TessellationReport,
) {
    let [a, b, c] = t.map(|i| positions[i as usize]);
    if degenerate_triangle(a, b, c) {
        report.dropped_slivers += 1;
    } else {
        out.extend_from_slice(&t);
    }
}

/// A basis (u, v) of the plane with normal `n`, with u × v = n, so a polygon
/// that turns counter-clockwise about n also does in (u, v).
fn plane_basis(n: DVec3) -> (DVec3, DVec3) {
    let n = n.normalize();
    let helper = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let u = helper.cross(n).normalize();
    let v = n.cross(u);
    (u, v)
}

/// Convex in the Newell plane: every turn goes the same way (counter-clockwise
/// about the normal) and the turns add up to one full circle (so no star).
fn convex(positions: &[Vec3], ring: &[u32], normal: Vec3) -> bool {
    let n = ring.len();
    let p = |k: usize| positions[ring[k % n] as usize].as_dvec3();
    let normal = normal.as_dvec3();
    let mut turning = 0.0;
    for k in 0..n {
        let e0 = p(k + 1) - p(k);
        let e1 = p(k + 2) - p(k + 1);
        let cross = e0.cross(e1).dot(normal);
        if cross < 0.0 {
            return false;
        }
        turning += cross.atan2(e0.dot(e1) * normal.length());
    }
    (turning - std::f64::consts::TAU).abs() < 1e-3
}

/// Projects the ring onto its plane and ear-clips it, keeping the polygon's winding.
fn ear_clip(
    positions: &[Vec3],
    normal: Vec3,
    out: &mut Vec<u32>,
    report: &mut TessellationReport,
    s: &mut Scratch,
) {
    let (u, v) = plane_basis(normal.as_dvec3());
    let origin = positions[s.ring[0] as usize].as_dvec3();
    s.flat.clear();
    s.flat.extend(s.ring.iter().map(|&i| {
        let d = positions[i as usize].as_dvec3() - origin;
        [d.dot(u), d.dot(v)]
    }));
    s.ears.clear();
    s.earcut
        .earcut(s.flat.iter().copied(), &[] as &[u32], &mut s.ears);
    report.ear_clipped += 1;
    for t in s.ears.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|k| DVec2::from(s.flat[k as usize]));
        // The ring turns counter-clockwise in (u, v); make every ear do the same.
        let ccw = (b - a).perp_dot(c - a) >= 0.0;
        let tri = if ccw {
            [t[0], t[1], t[2]]
        } else {
            [t[0], t[2], t[1]]
        };
        push_if_solid(positions, tri.map(|k| s.ring[k as usize]), out, report);
    }
}
