//! `PolyMesh::face_colors_to_vertices`: a face colour drawn through vertex
//! colours, exactly, with the normals and texture coordinates carried over.

use glam::Vec3;
use meshlight_mesh::{PolyMesh, VertexAttributes};

/// Two quads side by side sharing the edge 1-4: 0 1 4 3 and 1 2 5 4.
fn strip(colours: Option<Vec<[u8; 4]>>) -> PolyMesh {
    let positions = vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(2.0, 1.0, 0.0),
    ];
    let attributes = VertexAttributes {
        normals: Some((0..6).map(|i| Vec3::new(i as f32, 0.0, 1.0)).collect()),
        colors: None,
        uvs: Some((0..6).map(|i| glam::Vec2::new(i as f32, 0.5)).collect()),
    };
    let mut m = PolyMesh::from_buffers(
        positions,
        vec![0, 4, 8],
        vec![0, 1, 4, 3, 1, 2, 5, 4],
        attributes,
    )
    .expect("mesh");
    m.face_colors = colours;
    m
}

const RED: [u8; 4] = [255, 0, 0, 255];
const BLUE: [u8; 4] = [0, 0, 255, 255];

#[test]
fn a_colour_border_splits_its_vertices_once() {
    let m = strip(Some(vec![RED, BLUE])).face_colors_to_vertices();
    // The two shared vertices (1 and 4) get a copy each for the second colour.
    assert_eq!(m.positions().len(), 8);
    let colours = m.attributes.colors.as_ref().expect("vertex colours");
    let idx = m.face_indices();
    for (face, colour) in [(0..4, RED), (4..8, BLUE)] {
        for k in face {
            assert_eq!(colours[idx[k] as usize], colour, "corner {k}");
        }
    }
    // The copies carry their source's position, normal and uv.
    for k in 4..8 {
        let v = idx[k] as usize;
        let src = [1usize, 2, 5, 4][k - 4];
        assert_eq!(m.positions()[v], m.positions()[src]);
        assert_eq!(m.attributes.normals.as_ref().unwrap()[v].x, src as f32);
        assert_eq!(m.attributes.uvs.as_ref().unwrap()[v].x, src as f32);
    }
    assert!(m.face_colors.is_none(), "taken into the vertices");
}

#[test]
fn one_colour_adds_no_vertex_and_vertex_colours_win() {
    let m = strip(Some(vec![RED, RED])).face_colors_to_vertices();
    assert_eq!(m.positions().len(), 6);
    assert!(
        m.attributes
            .colors
            .as_ref()
            .unwrap()
            .iter()
            .all(|&c| c == RED)
    );
    let mut with_vertex = strip(Some(vec![RED, BLUE]));
    with_vertex.attributes.colors = Some(vec![[1, 2, 3, 255]; 6]);
    let m = with_vertex.face_colors_to_vertices();
    assert_eq!(m.positions().len(), 6);
    assert_eq!(m.attributes.colors.as_ref().unwrap()[0], [1, 2, 3, 255]);
    assert_eq!(
        strip(None).face_colors_to_vertices().attributes.colors,
        None
    );
}
