//! The mesh view: usual property names mapped onto mesh buffers.

mod common;

use meshlight_ply::{Faces, ReadOptions, read_mesh};

fn mesh(text: &str) -> meshlight_ply::PlyMesh {
    read_mesh(text.as_bytes(), &ReadOptions::new().with_strict(true))
        .expect("mesh")
        .1
}

#[test]
fn triangle_strips_with_restarts_keep_the_winding() {
    let m = mesh(
        "ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\nproperty float z\n\
         element tristrips 1\nproperty list int int vertex_indices\nend_header\n\
         0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 2 0\n1 2 0\n\
         9 0 1 2 3 -1 3 2 4 5\n",
    );
    // Strip 0 1 2 3 gives (0,1,2) and, flipped, (2,1,3); strip 3 2 4 5 gives (3,2,4) and (4,2,5).
    assert_eq!(
        m.strip_triangles,
        vec![[0, 1, 2], [2, 1, 3], [3, 2, 4], [4, 2, 5]]
    );
    assert_eq!(m.triangle_count(), 4);
    assert!(m.faces.is_empty());
}

#[test]
fn strip_stitches_with_repeated_indices_are_dropped() {
    let m = mesh(
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
         element tristrips 1\nproperty list int int vertex_indices\nend_header\n\
         0 0 0\n1 0 0\n0 1 0\n1 1 0\n6 0 1 2 2 3 3\n",
    );
    assert_eq!(m.strip_triangles, vec![[0, 1, 2]]);
}

#[test]
fn corpus_strip_files_give_triangles() {
    let dir = common::corpus_dir();
    for file in ["tinyply/elephant.ply", "loaders_gl/bunny_tristrips.ply"] {
        let bytes = std::fs::read(dir.join(file)).expect("corpus strip file");
        let (_, m, _) = read_mesh(&bytes, &ReadOptions::new()).expect("strips");
        let n = m.positions.len();
        assert!(
            m.strip_triangles.len() > n,
            "{file}: {} triangles for {n} vertices",
            m.strip_triangles.len()
        );
        assert!(
            m.strip_triangles
                .iter()
                .flatten()
                .all(|&i| (i as usize) < n)
        );
    }
}

#[test]
fn colours_uvs_normals_and_face_colours() {
    let m = mesh(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\n\
         property float nx\nproperty float ny\nproperty float nz\n\
         property float diffuse_red\nproperty float diffuse_green\nproperty float diffuse_blue\n\
         property float texture_s\nproperty float texture_t\n\
         element face 1\nproperty list uchar uint vertex_index\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n\
         end_header\n\
         0.5 0 0 0 0 1 1 0.5 0 0.25 0.75\n1 0 0 0 0 1 0 0 0 1 0\n0 1 0 0 0 1 0 0 1 0 1\n\
         3 0 1 2 10 20 30 40\n",
    );
    assert_eq!(m.positions[0], [0.5, 0.0, 0.0]);
    assert_eq!(m.normals.as_ref().expect("normals")[2], [0.0, 0.0, 1.0]);
    assert_eq!(m.colors.as_ref().expect("colors")[0], [255, 128, 0, 255]);
    assert_eq!(m.uvs.as_ref().expect("uvs")[0], [0.25, 0.75]);
    assert_eq!(
        m.face_colors.as_ref().expect("face colours")[0],
        [10, 20, 30, 40]
    );
    assert_eq!(
        m.faces,
        Faces::Triangles {
            indices: vec![0, 1, 2]
        }
    );
}

#[test]
fn polygons_stay_polygons_in_csr() {
    let m = mesh(
        "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n\
         element face 2\nproperty list uchar int vertex_indices\nend_header\n\
         0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 2 0\n4 0 1 2 3\n5 0 1 4 2 3\n",
    );
    let Faces::Polygons { offsets, indices } = &m.faces else {
        panic!("polygons")
    };
    assert_eq!(offsets, &[0, 4, 9]);
    assert_eq!(indices, &[0, 1, 2, 3, 0, 1, 4, 2, 3]);
    assert_eq!(m.faces.fan_triangle_count(), 5);
    assert_eq!(
        m.faces.size_histogram().into_iter().collect::<Vec<_>>(),
        [(4, 1), (5, 1)]
    );
    assert_eq!(m.bounds(), Some(([0.0, 0.0, 0.0], [2.0, 2.0, 0.0])));
}

#[test]
fn bounds_skip_non_finite_positions() {
    let m = mesh(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n\
         1 2 3\nnan 0 0\n-1 inf 5\n",
    );
    assert_eq!(m.bounds(), Some(([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])));
}
