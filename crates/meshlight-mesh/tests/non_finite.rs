//! Vertices with a NaN or infinite coordinate are left out of the mesh, with
//! the faces that use them; everything else keeps its order and attributes.

use glam::Vec3;
use meshlight_mesh::PolyMesh;
use meshlight_ply::{Faces, PlyMesh};

fn ply(positions: Vec<[f32; 3]>, faces: Faces) -> PlyMesh {
    let n = positions.len();
    PlyMesh {
        colors: Some((0..n).map(|i| [i as u8, 0, 0, 255]).collect()),
        normals: Some((0..n).map(|i| [0.0, 0.0, i as f32 + 1.0]).collect()),
        uvs: None,
        positions,
        faces,
        strip_triangles: Vec::new(),
        face_colors: None,
        textures: Default::default(),
    }
}

#[test]
fn non_finite_vertices_and_their_faces_are_dropped_and_counted() {
    let nan = f32::NAN;
    // 0 1 2 3 a quad, 4 NaN used by the triangle 1 4 2, 5 +inf unused, 6 a
    // last good vertex used by the triangle 2 3 6.
    let positions = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [nan, 0.0, 0.0],
        [0.0, f32::INFINITY, 0.0],
        [0.5, 2.0, 0.0],
    ];
    let faces = Faces::Polygons {
        offsets: vec![0, 4, 7, 10],
        indices: vec![0, 1, 2, 3, 1, 4, 2, 2, 3, 6],
    };
    let mut input = ply(positions, faces);
    input.face_colors = Some(vec![[1, 1, 1, 255], [2, 2, 2, 255], [3, 3, 3, 255]]);
    let (mesh, skipped) = PolyMesh::from_ply_skipping_non_finite(input).expect("mesh");
    assert_eq!((skipped.vertices, skipped.faces), (2, 1));
    assert_eq!(skipped.kept.as_deref(), Some(&[0, 1, 2, 3, 6][..]));
    assert_eq!(skipped.kept_faces.as_deref(), Some(&[0, 2][..]));
    assert_eq!(mesh.positions().len(), 5);
    assert_eq!(mesh.positions()[4], Vec3::new(0.5, 2.0, 0.0));
    assert_eq!(mesh.face_count(), 2);
    assert_eq!(mesh.face(0), &[0, 1, 2, 3]);
    // 2 3 6 renumbered: 6 is now 4.
    assert_eq!(mesh.face(1), &[2, 3, 4]);
    // Attributes follow their vertices, face colours their faces.
    let colors = mesh.attributes.colors.as_ref().unwrap();
    assert_eq!(
        colors.iter().map(|c| c[0]).collect::<Vec<_>>(),
        [0, 1, 2, 3, 6]
    );
    assert_eq!(
        mesh.attributes.normals.as_ref().unwrap()[4],
        Vec3::new(0.0, 0.0, 7.0)
    );
    assert_eq!(
        mesh.face_colors.as_deref(),
        Some(&[[1, 1, 1, 255], [3, 3, 3, 255]][..])
    );
}

#[test]
fn a_cloud_with_nan_rows_keeps_its_finite_points() {
    let nan = f32::NAN;
    let positions = vec![
        [nan, nan, nan],
        [1.0, 2.0, 3.0],
        [nan, 0.0, 0.0],
        [4.0, 5.0, 6.0],
    ];
    let input = ply(
        positions,
        Faces::Triangles {
            indices: Vec::new(),
        },
    );
    let (mesh, skipped) = PolyMesh::from_ply_skipping_non_finite(input).expect("cloud");
    assert_eq!((skipped.vertices, skipped.faces), (2, 0));
    assert_eq!(
        mesh.positions(),
        &[Vec3::new(1.0, 2.0, 3.0), Vec3::new(4.0, 5.0, 6.0)]
    );
    assert_eq!(mesh.face_count(), 0);
}

#[test]
fn all_finite_is_from_ply_unchanged() {
    let positions = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let faces = || Faces::Triangles {
        indices: vec![0, 1, 2],
    };
    let (mesh, skipped) =
        PolyMesh::from_ply_skipping_non_finite(ply(positions.clone(), faces())).unwrap();
    assert_eq!(skipped, meshlight_mesh::NonFinite::default());
    assert_eq!(mesh, PolyMesh::from_ply(ply(positions, faces())).unwrap());
    // The strict constructor still refuses a non-finite position.
    let bad = ply(
        vec![[f32::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        faces(),
    );
    assert!(matches!(
        PolyMesh::from_ply(bad),
        Err(meshlight_mesh::MeshError::NonFinitePosition { vertex: 0 })
    ));
}
