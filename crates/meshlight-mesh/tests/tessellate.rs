//! Tessellation: area, winding, vertex use, degenerate faces, and the corpus.

mod common;

use glam::Vec3;
use meshlight_mesh::{
    PolyMesh, TessellationReport, TriMesh, VertexAttributes, newell, tessellate, triangle_normal,
};
use proptest::prelude::*;

fn poly(positions: Vec<Vec3>, faces: &[&[u32]]) -> PolyMesh {
    let mut off = vec![0u32];
    let mut idx = Vec::new();
    for f in faces {
        idx.extend_from_slice(f);
        off.push(idx.len() as u32);
    }
    PolyMesh::from_buffers(positions, off, idx, VertexAttributes::default()).expect("mesh")
}

fn area_vector(t: &TriMesh) -> Vec3 {
    t.triangles()
        .iter()
        .map(|tri| {
            triangle_normal(
                t.positions[tri[0] as usize],
                t.positions[tri[1] as usize],
                t.positions[tri[2] as usize],
            )
        })
        .sum()
}

#[test]
fn triangles_pass_through_without_a_copy() {
    let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::ONE];
    let mesh = PolyMesh::from_triangles(p, vec![0, 1, 2, 1, 3, 2], VertexAttributes::default())
        .expect("mesh");
    let ptr = mesh.face_indices().as_ptr();
    let (tri, report) = tessellate(mesh);
    assert_eq!(
        tri.indices.as_ptr(),
        ptr,
        "the index buffer is moved, not copied"
    );
    assert_eq!(tri.source_face, None);
    assert_eq!(
        report,
        TessellationReport {
            faces: 2,
            triangles: 2,
            passed_through: 2,
            ..Default::default()
        }
    );
}

#[test]
fn convex_polygons_become_fans() {
    let hex: Vec<Vec3> = (0..6)
        .map(|k| {
            let t = k as f32 / 6.0 * std::f32::consts::TAU;
            Vec3::new(t.cos(), t.sin(), 0.0)
        })
        .collect();
    let (tri, report) = tessellate(poly(hex.clone(), &[&[0, 1, 2, 3, 4, 5]]));
    assert_eq!(tri.triangle_count(), 4);
    assert_eq!(report.fans, 1);
    assert_eq!(tri.source_face.as_deref(), Some(&[0, 0, 0, 0][..]));
    assert!((area_vector(&tri) - newell(hex)).length() < 1e-5);
}

#[test]
fn concave_and_non_planar_quads() {
    // An arrowhead: vertex 2 is reflex.
    let arrow = vec![
        Vec3::ZERO,
        Vec3::new(2.0, 1.0, 0.0),
        Vec3::new(0.5, 1.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    ];
    let (tri, _) = tessellate(poly(arrow.clone(), &[&[0, 1, 2, 3]]));
    assert_eq!(tri.triangle_count(), 2);
    for t in tri.triangles() {
        let n = triangle_normal(
            arrow[t[0] as usize],
            arrow[t[1] as usize],
            arrow[t[2] as usize],
        );
        assert!(n.z > 0.0, "no inverted triangle: {t:?}");
    }
    assert!(
        (area_vector(&tri) - newell(arrow.iter().copied())).length() < 1e-5,
        "no triangle outside the polygon"
    );
    // A non-planar quad: both triangles face the Newell normal's side.
    let bent = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.7), Vec3::Y];
    let (tri, _) = tessellate(poly(bent.clone(), &[&[0, 1, 2, 3]]));
    let nw = newell(bent.iter().copied());
    assert!(tri.triangles().iter().all(|t| {
        triangle_normal(
            bent[t[0] as usize],
            bent[t[1] as usize],
            bent[t[2] as usize],
        )
        .dot(nw)
            > 0.0
    }));
}

#[test]
fn non_convex_polygons_are_ear_clipped_with_their_winding() {
    // A "U" shape, counter-clockwise, in a tilted plane far from the origin.
    let flat = [
        (0., 0.),
        (3., 0.),
        (3., 3.),
        (2., 3.),
        (2., 1.),
        (1., 1.),
        (1., 3.),
        (0., 3.),
    ];
    let (u, v) = (Vec3::new(1.0, 0.0, 1.0).normalize(), Vec3::Y);
    let pts: Vec<Vec3> = flat
        .iter()
        .map(|&(x, y)| Vec3::splat(1000.0) + u * x + v * y)
        .collect();
    let ring: Vec<u32> = (0..8).collect();
    let (tri, report) = tessellate(poly(pts.clone(), &[&ring]));
    assert_eq!(report.ear_clipped, 1);
    assert_eq!(tri.triangle_count(), 6);
    let nw = newell(pts.iter().copied());
    for t in tri.triangles() {
        assert!(
            triangle_normal(pts[t[0] as usize], pts[t[1] as usize], pts[t[2] as usize]).dot(nw)
                > 0.0
        );
    }
    assert!(
        (area_vector(&tri).length() * 0.5 - 7.0).abs() < 1e-2,
        "area 7 of the U is kept"
    );
}

#[test]
fn degenerate_faces_are_dropped_and_counted() {
    let p = vec![
        Vec3::ZERO,
        Vec3::X,
        Vec3::Y,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::ONE,
    ];
    let faces: &[&[u32]] = &[
        &[0, 1, 2],       // fine
        &[0, 0, 1],       // two distinct vertices
        &[0, 1, 3],       // collinear: zero area
        &[0, 1, 1, 2],    // a triangle written as a quad: kept as 0 1 2
        &[4, 4, 4, 4],    // one vertex
        &[0, 1, 3, 1, 0], // zero area
    ];
    let (tri, report) = tessellate(poly(p, faces));
    assert_eq!(tri.triangle_count(), 2);
    assert_eq!(report.dropped_too_few_vertices, 2);
    assert_eq!(report.dropped_zero_area, 2);
    assert_eq!(report.dropped_faces(), 4);
    assert_eq!(tri.source_face.as_deref(), Some(&[0, 3][..]));
    assert!(tri.indices.iter().all(|&i| i < 5));
    // Degenerate triangles in an all-triangle mesh are dropped too.
    let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(2.0, 0.0, 0.0)];
    let mesh = PolyMesh::from_triangles(
        p,
        vec![0, 1, 2, 0, 1, 3, 2, 2, 1],
        VertexAttributes::default(),
    )
    .expect("mesh");
    let (tri, report) = tessellate(mesh);
    assert_eq!(tri.indices, [0, 1, 2]);
    assert_eq!(
        (report.dropped_zero_area, report.dropped_too_few_vertices),
        (1, 1)
    );
    assert_eq!(tri.source_face.as_deref(), Some(&[0][..]));
}

proptest! {
    /// A simple planar polygon (star-shaped around its centre, so never self-
    /// intersecting) in a random plane: tessellating keeps its area and winding (every
    /// triangle faces the polygon's own Newell normal)
    /// and uses only its own vertices.
    #[test]
    fn tessellation_keeps_area_winding_and_vertices(
        radii in prop::collection::vec(0.2f32..3.0, 3..24),
        jitter in prop::collection::vec(0.0f32..0.9, 24),
        axis in (-1.0f32..1.0, -1.0f32..1.0, 0.1f32..1.0),
        offset in (-50.0f32..50.0, -50.0f32..50.0, -50.0f32..50.0),
        extra in 0usize..5,
    ) {
        let n = radii.len();
        let normal = Vec3::new(axis.0, axis.1, axis.2).normalize();
        let u = normal.any_orthonormal_vector();
        let v = normal.cross(u);
        let centre = Vec3::new(offset.0, offset.1, offset.2);
        // Unused vertices before the polygon, so indices are not 0..n.
        let mut pts: Vec<Vec3> = (0..extra).map(|k| Vec3::splat(k as f32 * 100.0)).collect();
        for k in 0..n {
            let t = (k as f32 + jitter[k]) / n as f32 * std::f32::consts::TAU;
            pts.push(centre + (u * t.cos() + v * t.sin()) * radii[k]);
        }
        let ring: Vec<u32> = (extra as u32..(extra + n) as u32).collect();
        let polygon_area = newell(ring.iter().map(|&i| pts[i as usize]));
        let (tri, report) = tessellate(poly(pts.clone(), &[&ring]));
        prop_assert_eq!(report.dropped_faces(), 0);
        prop_assert_eq!(tri.triangle_count() + report.dropped_slivers, n - 2);
        prop_assert!(tri.indices.iter().all(|i| ring.contains(i)));
        let sum = area_vector(&tri);
        prop_assert!((sum - polygon_area).length() <= 1e-3 * polygon_area.length().max(1.0),
            "area {} vs {}", sum, polygon_area);
        for t in tri.triangles() {
            let tn = triangle_normal(pts[t[0] as usize], pts[t[1] as usize], pts[t[2] as usize]);
            prop_assert!(tn.dot(polygon_area) > 0.0, "inverted triangle {:?}", t);
        }
    }
}

#[test]
fn corpus_quads_and_ngons_tessellate_without_dropped_or_inverted_faces() {
    let dir = common::corpus_dir();
    let manifest =
        std::fs::read_to_string(dir.join("MANIFEST.tsv")).expect("corpus manifest (see .ci/run)");
    let mut checked = 0;
    for line in manifest.lines().skip(1) {
        let cols: Vec<&str> = line.split('\t').collect();
        let (file, features) = (cols[0], cols[7]);
        if !(features.contains("quads") || features.contains("ngons"))
            || file.starts_with("malformed/")
        {
            continue;
        }
        let bytes = std::fs::read(dir.join(file)).expect("file");
        let Ok((_, ply, _)) = meshlight_ply::read_mesh(&bytes, &meshlight_ply::ReadOptions::new())
        else {
            continue;
        };
        let mesh = PolyMesh::from_ply(ply).unwrap_or_else(|e| panic!("{file}: {e}"));
        let face_normals: Vec<Vec3> = (0..mesh.face_count())
            .map(|f| newell(mesh.face(f).iter().map(|&i| mesh.positions()[i as usize])))
            .collect();
        let repeated = features.contains("repeated-index");
        let faces = mesh.face_count();
        let (tri, report) = tessellate(mesh);
        if !repeated {
            assert_eq!(report.dropped_faces(), 0, "{file}: {report:?}");
        }
        for (t, idx) in tri.triangles().iter().enumerate() {
            let n = triangle_normal(
                tri.positions[idx[0] as usize],
                tri.positions[idx[1] as usize],
                tri.positions[idx[2] as usize],
            );
            let f = tri.source_of(t);
            assert!(
                n.dot(face_normals[f]) > 0.0,
                "{file}: triangle {t} of face {f} is inverted"
            );
        }
        assert!(
            tri.triangle_count() >= faces - report.dropped_faces(),
            "{file}"
        );
        checked += 1;
    }
    assert!(checked >= 15, "only {checked} quad/n-gon corpus files");
}
