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

/// `read_mesh_with_rest` gives the same mesh as `read_mesh`, and exactly what
/// it did not take: the second uv pair, unknown vertex and face properties
/// (scalars and lists), and whole other elements; strips are taken whole.
#[test]
fn the_rest_is_what_the_mesh_view_does_not_take() {
    use meshlight_ply::{PropertyData, read_mesh_with_rest};
    let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nproperty float nx\nproperty float ny\nproperty float nz\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nproperty float u\n\
         property float v\nproperty float s\nproperty float t\nproperty float quality\n\
         element face 1\nproperty list uchar int vertex_indices\nproperty list uchar float texcoord\n\
         property int tag\nelement tristrips 1\nproperty list int int vertex_indices\n\
         element camera 2\nproperty float f\nend_header\n\
         0 0 0 0 0 1 1 2 3 0.1 0.2 0.3 0.4 5\n1 0 0 0 0 1 4 5 6 0.5 0.6 0.7 0.8 6\n\
         0 1 0 0 0 1 7 8 9 0.9 1.0 1.1 1.2 7\n\
         3 0 1 2 6 0 0 1 0 0 1 42\n3 0 1 2\n2.5\n3.5\n";
    let opts = ReadOptions::new().with_strict(true);
    let (_, plain, _) = read_mesh(text.as_bytes(), &opts).expect("mesh");
    let (_, m, rest, _) = read_mesh_with_rest(text.as_bytes(), &opts).expect("mesh");
    assert_eq!(m, plain);
    assert_eq!(
        m.uvs.as_deref(),
        Some(&[[0.1, 0.2], [0.5, 0.6], [0.9, 1.0]][..])
    );
    let names = |e: Option<&meshlight_ply::ElementData>| -> Vec<String> {
        e.map(|e| e.def.properties.iter().map(|p| p.name.clone()).collect())
            .unwrap_or_default()
    };
    assert_eq!(names(rest.vertex.as_ref()), ["s", "t", "quality"]);
    assert_eq!(names(rest.face.as_ref()), ["texcoord", "tag"]);
    let others: Vec<&str> = rest.others.iter().map(|e| e.def.name.as_str()).collect();
    assert_eq!(others, ["camera"], "strips are taken whole");
    assert_eq!(names(rest.others.first()), ["f"]);
    match rest.vertex.as_ref().and_then(|e| e.property("quality")) {
        Some(PropertyData::Scalar(c)) => assert_eq!(c.to_f32_vec(), [5.0, 6.0, 7.0]),
        other => panic!("{other:?}"),
    }
    // Rows picked, repeated and reordered, for scalars and lists alike.
    let face = rest.face.as_ref().expect("face");
    match face
        .property("texcoord")
        .expect("texcoord")
        .gather([0, 0].into_iter())
    {
        PropertyData::List(l) => {
            assert_eq!(l.rows, 2);
            assert_eq!(
                l.values.to_f32_vec(),
                [0.0, 0.0, 1.0, 0.0, 0.0, 1.0].repeat(2)
            );
        }
        other => panic!("{other:?}"),
    }
    let quality = rest
        .vertex
        .as_ref()
        .and_then(|e| e.property("quality"))
        .expect("q");
    match quality.gather([2, 0, 2].into_iter()) {
        PropertyData::Scalar(c) => assert_eq!(c.to_f32_vec(), [7.0, 5.0, 7.0]),
        other => panic!("{other:?}"),
    }
}
